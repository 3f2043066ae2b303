//! Expansion of the model-description template `modelDescription/modelDescription.xml` for a
//! number of Galerkin modes N (the Model Exchange state size, fixed by FMI 2.0 in the XML).
//! Shared by build.rs (which checks the result and generates the Rust table) and by
//! `cargo xtask fmu --modes N` (which ships the result), so both see the same text.
//!
//! Markers in the template:
//! - `@MODES`: the N of this build (start value of the parameter N);
//! - `@GUIDN`: N as two hex digits, the end of the GUID (each N has its own model description);
//! - `dependencies="@q"`: the indices of q[1..N] (outputs that depend on the shape only);
//! - `<!-- @STATES -->` (in ModelVariables, last): q[i], p[i], der(q[i]), der(p[i]);
//! - `<!-- @DERIVATIVES -->` (in ModelStructure, after Outputs): the Derivatives element;
//! - `<!-- @INITIAL_STATES -->` (in InitialUnknowns, last): the states and derivatives.
//!
//! Value references: q[i] = 1000 + i, p[i] = 2000 + i, der(q[i]) = 3000 + i, der(p[i]) = 4000 + i
//! (i = 1..N).

/// Value reference of q[1] (q[i] is this plus i - 1); p, der(q), der(p) follow at +1000 each.
pub const Q_VR_FIRST: u32 = 1001;
pub const P_VR_FIRST: u32 = 2001;
pub const DER_Q_VR_FIRST: u32 = 3001;
pub const DER_P_VR_FIRST: u32 = 4001;
/// Default N of a build (MAGPIPE_MODES unset).
pub const DEFAULT_MODES: usize = 3;
/// Largest N a build accepts (the core's MAX_MODES is larger; state tables stay readable).
pub const MAX_BUILD_MODES: usize = 32;

/// The model description for `modes` states q (and as many p).
pub fn expand(template: &str, modes: usize) -> Result<String, String> {
    if !(1..=MAX_BUILD_MODES).contains(&modes) {
        return Err(format!("N = {modes} modes: must be in [1, {MAX_BUILD_MODES}]"));
    }
    for marker in ["<!-- @STATES -->", "<!-- @DERIVATIVES -->", "<!-- @INITIAL_STATES -->"] {
        if template.matches(marker).count() != 1 {
            return Err(format!("the template must contain {marker} exactly once"));
        }
    }
    let at = template.find("<!-- @STATES -->").unwrap_or(0);
    // Index of the first generated variable: one past the variables before the marker.
    let first = template[..at].matches("<ScalarVariable").count() + 1;
    let n = modes;
    let q_index = |i: usize| first + i;
    let p_index = |i: usize| first + n + i;
    let dq_index = |i: usize| first + 2 * n + i;
    let dp_index = |i: usize| first + 3 * n + i;
    let join = |f: &dyn Fn(usize) -> usize, range: std::ops::Range<usize>| range.map(|i| f(i).to_string()).collect::<Vec<_>>().join(" ");
    let mut vars = String::new();
    let mut push = |index: usize, name: String, vr: u32, desc: String, real: String| {
        vars.push_str(&format!(
            "<!-- {index} -->\n    <ScalarVariable name=\"{name}\" valueReference=\"{vr}\" causality=\"local\" variability=\"continuous\" initial=\"calculated\"\n      description=\"{desc}\">\n      {real}\n    </ScalarVariable>\n    "
        ));
    };
    for i in 0..n {
        push(
            q_index(i),
            format!("q[{}]", i + 1),
            Q_VR_FIRST + i as u32,
            format!(
                "Galerkin coordinate {} of the angle theta (continuous state; set by initialisation, then by fmi2SetContinuousStates)",
                i + 1
            ),
            "<Real unit=\"1\"/>".into(),
        );
    }
    for i in 0..n {
        push(
            p_index(i),
            format!("p[{}]", i + 1),
            P_VR_FIRST + i as u32,
            format!("Generalised velocity p[{0}] = dq[{0}]/dtau (continuous state; dimensionless time tau = t / T0)", i + 1),
            "<Real unit=\"1\"/>".into(),
        );
    }
    for i in 0..n {
        push(
            dq_index(i),
            format!("der(q[{}])", i + 1),
            DER_Q_VR_FIRST + i as u32,
            format!("dq[{0}]/dt = p[{0}] / T0", i + 1),
            format!("<Real unit=\"1/s\" derivative=\"{}\"/>", q_index(i)),
        );
    }
    for i in 0..n {
        push(
            dp_index(i),
            format!("der(p[{}])", i + 1),
            DER_P_VR_FIRST + i as u32,
            format!("dp[{}]/dt = a / T0, a = -M(q)^-1 N(q, p; v, P, alpha) the generalised acceleration", i + 1),
            format!("<Real unit=\"1/s\" derivative=\"{}\"/>", p_index(i)),
        );
    }
    let states_and_inputs = format!("{} {} 1 2 3", join(&q_index, 0..n), join(&p_index, 0..n));
    let mut derivatives = String::from("<Derivatives>\n");
    for i in 0..n {
        derivatives.push_str(&format!("      <Unknown index=\"{}\" dependencies=\"{}\"/>\n", dq_index(i), p_index(i)));
    }
    for i in 0..n {
        derivatives.push_str(&format!("      <Unknown index=\"{}\" dependencies=\"{states_and_inputs}\"/>\n", dp_index(i)));
    }
    derivatives.push_str("    </Derivatives>");
    let mut initial = String::new();
    for i in first..first + 4 * n {
        initial.push_str(&format!("<Unknown index=\"{i}\"/>\n      "));
    }
    Ok(template
        .replace("@GUIDN", &format!("{n:02x}"))
        .replace("@MODES", &n.to_string())
        .replace("dependencies=\"@q\"", &format!("dependencies=\"{}\"", join(&q_index, 0..n)))
        .replace("<!-- @STATES -->", vars.trim_end())
        .replace("<!-- @DERIVATIVES -->", &derivatives)
        .replace("<!-- @INITIAL_STATES -->", initial.trim_end()))
}

/// N of this build from the MAGPIPE_MODES environment variable (default 3).
pub fn modes_from_env(value: Option<&str>) -> Result<usize, String> {
    match value {
        None | Some("") => Ok(DEFAULT_MODES),
        Some(s) => s.trim().parse::<usize>().map_err(|e| format!("MAGPIPE_MODES = {s:?}: {e}")),
    }
}
