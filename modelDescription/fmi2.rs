//! The FMI 2.0 model description, emitted from the variable list (`variables.rs`) into the frame
//! `fmi2.xml` for a number of Galerkin modes N (the Model Exchange state size, which FMI 2.0
//! fixes in the XML). Shared by build.rs (which checks the result and emits the Rust side) and by
//! `cargo xtask fmu --modes N` (which ships it), so both see the same text.
//!
//! Markers in the frame: `@GUIDN` (the GUID's last part), `<!-- @MODEL_VARIABLES -->`,
//! `<!-- @MODEL_STRUCTURE -->`. The GUID is a hash of the emitted text (with the marker in
//! place) and N, so any change of the variables or the frame gives a new GUID, and FMU states
//! of another description are refused.

use super::variables::{
    Causality, Dependencies, Kind, Variable, Variant, DER_P_VR_FIRST, DER_Q_VR_FIRST, MAX_BUILD_MODES, P_VR_FIRST, Q_VR_FIRST, VARIABLES,
};

/// The frame of the FMI 2.0 model description.
pub const FRAME: &str = include_str!("fmi2.xml");

/// The units MagPipePhysical declares beside those of the frame.
const PHYSICAL_UNITS: &str = r#"    <Unit name="m/s">
      <BaseUnit m="1" s="-1"/>
    </Unit>
    <Unit name="m/s2">
      <BaseUnit m="1" s="-2"/>
    </Unit>
    <Unit name="Pa">
      <BaseUnit kg="1" m="-1" s="-2"/>
      <DisplayUnit name="MPa" factor="1e-06"/>
    </Unit>
    <Unit name="kg/m3">
      <BaseUnit kg="1" m="-3"/>
    </Unit>
    <Unit name="m/(s.T)">
      <BaseUnit kg="-1" m="1" s="1" A="1"/>
    </Unit>
    <Unit name="m/(s.rad)">
      <BaseUnit m="1" s="-1" rad="-1"/>
    </Unit>
"#;

/// `text` with each `(from, to)` replaced, each `from` found exactly once.
pub fn replace_once(text: &str, edits: &[(&str, String)]) -> Result<String, String> {
    let mut out = text.to_string();
    for (from, to) in edits {
        if out.matches(from).count() != 1 {
            return Err(format!("the frame must contain {from:?} exactly once"));
        }
        out = out.replace(from, to);
    }
    Ok(out)
}

/// MagPipePhysical's frame from MagPipe's (FMI 2.0 or 3.0): the model's name and description,
/// the `identifier`'s first groups (`from`, `to`) and the modelIdentifier of ModelExchange and
/// CoSimulation (`MagPipe...` to `MagPipePhysical...`).
pub fn physical_frame(frame: &str, identifier: (&str, &str), model_identifier: &str) -> Result<String, String> {
    let tail = "Galerkin discretised; time in seconds, t = T0 tau\"";
    let physical_identifier = model_identifier.replace("MagPipe", "MagPipePhysical");
    let text = replace_once(
        frame,
        &[
            ("modelName=\"MagPipe\"", "modelName=\"MagPipePhysical\"".into()),
            (tail, tail.replace("discretised;", "discretised, in the units of a physical pipe (its properties as parameters, the groups calculated by the paper's eq. 20, 35, 36, the flow speed in m/s);")),
            (identifier.0, identifier.1.into()),
        ],
    )?;
    let from = format!("modelIdentifier=\"{model_identifier}\"");
    if text.matches(&from).count() != 2 {
        return Err(format!("the frame must contain {from} twice (ModelExchange and CoSimulation)"));
    }
    Ok(text.replace(&from, &format!("modelIdentifier=\"{physical_identifier}\"")))
}

/// The FMI 2.0 frame of a variant.
pub fn frame(variant: Variant) -> Result<String, String> {
    match variant {
        Variant::Regular => Ok(FRAME.to_string()),
        // The same frame with the units of the pipe's properties.
        Variant::Physical => replace_once(
            &physical_frame(FRAME, ("guid=\"{4b1e7c63-8e5f-4c9b-", "guid=\"{4b1e7c63-8e5f-5a1c-"), Variant::Regular.model_identifier())?,
            &[("  </UnitDefinitions>", format!("{PHYSICAL_UNITS}  </UnitDefinitions>"))],
        ),
    }
}

/// One scalar of the emitted description: its index (1-based), name and the list row.
pub struct Scalar {
    pub index: usize,
    pub name: String,
    pub vr: u32,
    pub description: String,
    pub variable: Variable,
}

/// The scalars of [`VARIABLES`] in ModelVariables order (arrays expanded).
pub fn scalars() -> Vec<Scalar> {
    scalars_of(VARIABLES)
}

/// The scalars of a variable list in ModelVariables order (arrays expanded).
pub fn scalars_of(variables: &[Variable]) -> Vec<Scalar> {
    let mut out = Vec::new();
    for &v in variables {
        for k in 0..v.count {
            let (name, description) = if v.count == 1 {
                (v.name.to_string(), v.description.to_string())
            } else {
                let (index, last) = (v.first_index + k, v.first_index + v.count - 1);
                let d = v.description.replace("{k}", &index.to_string()).replace("{last}", &last.to_string());
                (format!("{}[{index}]", v.name), d)
            };
            out.push(Scalar { index: out.len() + 1, name, vr: v.vr + k as u32, description, variable: v });
        }
    }
    out
}

/// `&`, `<`, `>`, `"` escaped for an attribute value.
pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

fn type_element(v: &Variable, modes: usize) -> String {
    let mut attrs = String::new();
    if let Some(s) = v.start {
        let s = if s == "@MODES" { modes.to_string() } else { s.to_string() };
        attrs.push_str(&format!(" start=\"{s}\""));
    }
    let tag = match v.kind {
        Kind::Real { unit, display_unit, quantity } => {
            if let Some(q) = quantity {
                attrs.push_str(&format!(" quantity=\"{q}\""));
            }
            attrs.push_str(&format!(" unit=\"{unit}\""));
            if let Some(d) = display_unit {
                attrs.push_str(&format!(" displayUnit=\"{d}\""));
            }
            "Real"
        }
        Kind::Integer => "Integer",
        Kind::Boolean => "Boolean",
        Kind::Enumeration { declared_type } => {
            attrs = format!(" declaredType=\"{declared_type}\"{attrs}");
            "Enumeration"
        }
    };
    for (name, value) in [("min", v.min), ("max", v.max)] {
        if let Some(x) = value {
            attrs.push_str(&format!(" {name}=\"{x}\""));
        }
    }
    format!("<{tag}{attrs}/>")
}

fn scalar_variable(index: usize, name: &str, vr: u32, attributes: &str, description: &str, element: &str) -> String {
    format!(
        "    <!-- {index} -->\n    <ScalarVariable name=\"{}\" valueReference=\"{vr}\" {attributes}\n      description=\"{}\">\n      {element}\n    </ScalarVariable>\n",
        escape(name),
        escape(description)
    )
}

/// FNV-1a, 64 bit (the GUID's hash).
pub fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

/// MagPipe's model description for `modes` states q (and as many p).
pub fn model_description(modes: usize) -> Result<String, String> {
    model_description_of(Variant::Regular, modes)
}

/// The model description of `variant` for `modes` states q (and as many p).
pub fn model_description_of(variant: Variant, modes: usize) -> Result<String, String> {
    if !(1..=MAX_BUILD_MODES).contains(&modes) {
        return Err(format!("N = {modes} modes: must be in [1, {MAX_BUILD_MODES}]"));
    }
    let frame = frame(variant)?;
    for marker in ["@GUIDN", "<!-- @MODEL_VARIABLES -->", "<!-- @MODEL_STRUCTURE -->"] {
        if frame.matches(marker).count() != 1 {
            return Err(format!("the frame fmi2.xml must contain {marker} exactly once"));
        }
    }
    let n = modes;
    let scalars = scalars_of(&variant.variables());
    let first = scalars.len() + 1;
    let q_index = |i: usize| first + i;
    let p_index = |i: usize| first + n + i;
    let dq_index = |i: usize| first + 2 * n + i;
    let dp_index = |i: usize| first + 3 * n + i;
    let index_of = |name: &str| scalars.iter().find(|s| s.name == name).map(|s| s.index.to_string()).unwrap_or_default();
    let join = |f: &dyn Fn(usize) -> usize| (0..n).map(|i| f(i).to_string()).collect::<Vec<_>>().join(" ");

    let mut vars = String::from("<ModelVariables>\n");
    for s in &scalars {
        let v = s.variable;
        let attributes = match (v.causality, v.kind) {
            (Causality::Input, _) => "causality=\"input\" variability=\"continuous\"".to_string(),
            (Causality::Parameter, _) => "causality=\"parameter\" variability=\"fixed\" initial=\"exact\"".to_string(),
            (Causality::Output, Kind::Integer | Kind::Boolean | Kind::Enumeration { .. }) => {
                "causality=\"output\" variability=\"discrete\" initial=\"calculated\"".to_string()
            }
            (Causality::Output, Kind::Real { .. }) => "causality=\"output\" variability=\"continuous\" initial=\"calculated\"".to_string(),
            (Causality::CalculatedParameter, _) => {
                "causality=\"calculatedParameter\" variability=\"fixed\" initial=\"calculated\"".to_string()
            }
        };
        vars.push_str(&scalar_variable(s.index, &s.name, s.vr, &attributes, &s.description, &type_element(&v, modes)));
    }
    let local = "causality=\"local\" variability=\"continuous\" initial=\"calculated\"";
    let loads = variant.loads();
    for i in 0..n {
        let d = format!(
            "Galerkin coordinate {} of the angle theta (continuous state; set by initialisation, then by fmi2SetContinuousStates)",
            i + 1
        );
        vars.push_str(&scalar_variable(q_index(i), &format!("q[{}]", i + 1), Q_VR_FIRST + i as u32, local, &d, "<Real unit=\"1\"/>"));
    }
    for i in 0..n {
        let d = format!("Generalised velocity p[{0}] = dq[{0}]/dtau (continuous state; dimensionless time tau = t / T0)", i + 1);
        vars.push_str(&scalar_variable(p_index(i), &format!("p[{}]", i + 1), P_VR_FIRST + i as u32, local, &d, "<Real unit=\"1\"/>"));
    }
    for i in 0..n {
        let d = format!("dq[{0}]/dt = p[{0}] / T0", i + 1);
        let e = format!("<Real unit=\"1/s\" derivative=\"{}\"/>", q_index(i));
        vars.push_str(&scalar_variable(dq_index(i), &format!("der(q[{}])", i + 1), DER_Q_VR_FIRST + i as u32, local, &d, &e));
    }
    for i in 0..n {
        let d = format!("dp[{}]/dt = a / T0, a = -M(q)^-1 N(q, p; {loads}) the generalised acceleration", i + 1);
        let e = format!("<Real unit=\"1/s\" derivative=\"{}\"/>", p_index(i));
        vars.push_str(&scalar_variable(dp_index(i), &format!("der(p[{}])", i + 1), DER_P_VR_FIRST + i as u32, local, &d, &e));
    }
    vars.push_str("  </ModelVariables>");

    // The flow input (v or U) is the one input that is not the field's.
    let flow = scalars.iter().find(|s| s.variable.causality == Causality::Input && !["Ba", "alpha"].contains(&s.name.as_str()));
    let (v, ba, alpha) = (flow.map(|s| s.index.to_string()).unwrap_or_default(), index_of("Ba"), index_of("alpha"));
    let mut structure = String::from("<ModelStructure>\n    <Outputs>\n");
    let outputs: Vec<&Scalar> = scalars.iter().filter(|s| s.variable.causality == Causality::Output).collect();
    for s in &outputs {
        let deps = match s.variable.dependencies {
            Dependencies::Shape => join(&q_index),
            Dependencies::Field => format!("{ba} {alpha}"),
            Dependencies::Constant => String::new(),
            Dependencies::Flow => v.clone(),
            Dependencies::Inputs | Dependencies::None => format!("{v} {ba} {alpha}"),
        };
        structure.push_str(&format!("      <Unknown index=\"{}\" dependencies=\"{deps}\"/>\n", s.index));
    }
    structure.push_str("    </Outputs>\n    <Derivatives>\n");
    let states_and_inputs = format!("{} {} {v} {ba} {alpha}", join(&q_index), join(&p_index));
    for i in 0..n {
        structure.push_str(&format!("      <Unknown index=\"{}\" dependencies=\"{}\"/>\n", dq_index(i), p_index(i)));
    }
    for i in 0..n {
        structure.push_str(&format!("      <Unknown index=\"{}\" dependencies=\"{states_and_inputs}\"/>\n", dp_index(i)));
    }
    structure.push_str("    </Derivatives>\n    <InitialUnknowns>\n");
    // Outputs and calculated parameters in index order, then the states and derivatives.
    let mut initial: Vec<usize> = scalars
        .iter()
        .filter(|s| matches!(s.variable.causality, Causality::Output | Causality::CalculatedParameter))
        .map(|s| s.index)
        .collect();
    initial.sort_unstable();
    for index in initial.into_iter().chain(first..first + 4 * n) {
        structure.push_str(&format!("      <Unknown index=\"{index}\"/>\n"));
    }
    structure.push_str("    </InitialUnknowns>\n  </ModelStructure>");

    let text = frame.replace("<!-- @MODEL_VARIABLES -->", &vars).replace("<!-- @MODEL_STRUCTURE -->", &structure);
    let h = fnv(text.as_bytes());
    let guid_tail = format!("{:04x}-{:010x}{n:02x}", (h >> 48) & 0xffff, h & 0xff_ffff_ffff);
    Ok(text.replace("@GUIDN", &guid_tail))
}
