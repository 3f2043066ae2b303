//! The FMI 3.0 model description, emitted from the same variable list (`variables.rs`) as the
//! FMI 2.0 one into the frame `fmi3.xml`: arrays (`shape_x`, `shape_y`, the parameter arrays,
//! the Galerkin states `q`, `p` and their derivatives) are single variables with a Dimension
//! and one value reference (the FMI 2.0 value reference of their first element), Integers are
//! Int32, Enumerations Int64; units, types, log categories and the default experiment are
//! taken from the FMI 2.0 frame. The instantiation token is a hash of the emitted text.

use super::fmi2::{escape, physical_frame};
use super::variables::{
    Causality, Dependencies, Kind, Variable, Variant, DER_P_VR_FIRST, DER_Q_VR_FIRST, MAX_BUILD_MODES, P_VR_FIRST, Q_VR_FIRST, TIME_VR,
};

/// The frame of the FMI 3.0 model description.
pub const FRAME: &str = include_str!("fmi3.xml");

/// The FMI 3.0 element name of a kind.
fn element(kind: Kind) -> &'static str {
    match kind {
        Kind::Real { .. } => "Float64",
        Kind::Integer => "Int32",
        Kind::Boolean => "Boolean",
        Kind::Enumeration { .. } => "Enumeration",
    }
}

/// The blocks of the variant's FMI 2.0 frame from `<UnitDefinitions>` to the default experiment,
/// with the FMI 2.0 SimpleTypes rewritten as FMI 3.0 EnumerationTypes.
fn shared_blocks(variant: Variant) -> Result<String, String> {
    let fmi2_frame = super::fmi2::frame(variant)?;
    let start = fmi2_frame.find("  <UnitDefinitions>").ok_or("fmi2.xml has no UnitDefinitions")?;
    let end = fmi2_frame.find("<!-- @MODEL_VARIABLES -->").ok_or("fmi2.xml has no @MODEL_VARIABLES")?;
    let blocks: String = fmi2_frame[start..end]
        .lines()
        .filter(|l| !matches!(l.trim(), "<Enumeration>" | "</Enumeration>"))
        .map(|l| {
            let l = l.replace("<SimpleType ", "<EnumerationType ").replace("</SimpleType>", "</EnumerationType>");
            // The Items lose one level of nesting.
            if l.trim_start().starts_with("<Item ") {
                format!("{}\n", &l[2..])
            } else {
                format!("{l}\n")
            }
        })
        .collect();
    Ok(blocks.trim().to_string())
}

fn attributes(v: &Variable, count: usize) -> String {
    let mut a = match (v.causality, v.kind) {
        (Causality::Input, _) => "causality=\"input\" variability=\"continuous\"".to_string(),
        (Causality::Parameter, _) => "causality=\"parameter\" variability=\"fixed\" initial=\"exact\"".to_string(),
        (Causality::Output, Kind::Real { .. }) => "causality=\"output\" variability=\"continuous\" initial=\"calculated\"".to_string(),
        (Causality::Output, _) => "causality=\"output\" variability=\"discrete\" initial=\"calculated\"".to_string(),
        (Causality::CalculatedParameter, _) => "causality=\"calculatedParameter\" variability=\"fixed\" initial=\"calculated\"".to_string(),
    };
    if let Some(s) = v.start {
        let s = if s == "@MODES" { count.to_string() } else { s.to_string() };
        a.push_str(&format!(" start=\"{}\"", vec![s; v.count].join(" ")));
    }
    match v.kind {
        Kind::Real { unit, display_unit, quantity } => {
            if let Some(q) = quantity {
                a.push_str(&format!(" quantity=\"{q}\""));
            }
            a.push_str(&format!(" unit=\"{unit}\""));
            if let Some(d) = display_unit {
                a.push_str(&format!(" displayUnit=\"{d}\""));
            }
        }
        Kind::Enumeration { declared_type } => a = format!("declaredType=\"{declared_type}\" {a}"),
        _ => {}
    }
    for (name, value) in [("min", v.min), ("max", v.max)] {
        if let Some(x) = value {
            a.push_str(&format!(" {name}=\"{x}\""));
        }
    }
    a
}

/// One FMI 3.0 variable (an array when `dimension` is Some).
fn variable(tag: &str, name: &str, vr: u32, attributes: &str, description: &str, dimension: Option<usize>) -> String {
    let head =
        format!("    <{tag} name=\"{}\" valueReference=\"{vr}\" {attributes}\n      description=\"{}\"", escape(name), escape(description));
    match dimension {
        None => format!("{head}/>\n"),
        Some(n) => format!("{head}>\n      <Dimension start=\"{n}\"/>\n    </{tag}>\n"),
    }
}

/// MagPipe's model description for `modes` states q (and as many p).
pub fn model_description(modes: usize) -> Result<String, String> {
    model_description_of(Variant::Regular, modes)
}

/// The FMI 3.0 frame of a variant.
pub fn frame(variant: Variant) -> Result<String, String> {
    match variant {
        Variant::Regular => Ok(FRAME.to_string()),
        Variant::Physical => physical_frame(
            FRAME,
            ("instantiationToken=\"{9c2d4e71-3a5b-4f0e-", "instantiationToken=\"{9c2d4e71-3a5b-5b3d-"),
            Variant::Regular.model_identifier_fmi3(),
        ),
    }
}

/// The model description of `variant` for `modes` states q (and as many p).
pub fn model_description_of(variant: Variant, modes: usize) -> Result<String, String> {
    if !(1..=MAX_BUILD_MODES).contains(&modes) {
        return Err(format!("N = {modes} modes: must be in [1, {MAX_BUILD_MODES}]"));
    }
    let variables = variant.variables();
    let n = modes;
    let mut vars = String::from("<ModelVariables>\n");
    vars.push_str(&variable(
        "Float64",
        "time",
        TIME_VR,
        "causality=\"independent\" variability=\"continuous\"",
        "FMU time t = T0 tau (s)",
        None,
    ));
    for v in &variables {
        let description = v.description.replace("{k}", "k").replace("{last}", &(v.first_index + v.count - 1).to_string());
        let dimension = (v.count > 1).then_some(v.count);
        vars.push_str(&variable(element(v.kind), v.name, v.vr, &attributes(v, n), &description, dimension));
    }
    let local = "causality=\"local\" variability=\"continuous\" initial=\"calculated\"";
    vars.push_str(&variable(
        "Float64",
        "q",
        Q_VR_FIRST,
        &format!("{local} unit=\"1\""),
        "Galerkin coordinates of the angle theta (continuous states)",
        Some(n),
    ));
    vars.push_str(&variable(
        "Float64",
        "p",
        P_VR_FIRST,
        &format!("{local} unit=\"1\""),
        "Generalised velocities p = dq/dtau (continuous states; tau = t / T0)",
        Some(n),
    ));
    let dq = format!("{local} unit=\"1/s\" derivative=\"{Q_VR_FIRST}\"");
    vars.push_str(&variable("Float64", "der(q)", DER_Q_VR_FIRST, &dq, "dq/dt = p / T0", Some(n)));
    let dp = format!("{local} unit=\"1/s\" derivative=\"{P_VR_FIRST}\"");
    let d = format!("dp/dt = a / T0, a = -M(q)^-1 N(q, p; {})", variant.loads());
    vars.push_str(&variable("Float64", "der(p)", DER_P_VR_FIRST, &dp, &d, Some(n)));
    vars.push_str("  </ModelVariables>");

    let vr_of = |name: &str| variables.iter().find(|v| v.name == name).map(|v| v.vr.to_string()).unwrap_or_default();
    // The flow input (v or U) is the one input that is not the field's.
    let flow = variables.iter().find(|v| v.causality == Causality::Input && !["Ba", "alpha"].contains(&v.name));
    let (v, ba, alpha) = (flow.map(|v| v.vr.to_string()).unwrap_or_default(), vr_of("Ba"), vr_of("alpha"));
    let outputs: Vec<&Variable> = variables.iter().filter(|v| v.causality == Causality::Output).collect();
    let mut structure = String::from("<ModelStructure>\n");
    for o in &outputs {
        let deps = match o.dependencies {
            Dependencies::Shape => Q_VR_FIRST.to_string(),
            Dependencies::Field => format!("{ba} {alpha}"),
            Dependencies::Constant => String::new(),
            Dependencies::Flow => v.clone(),
            Dependencies::Inputs | Dependencies::None => format!("{v} {ba} {alpha}"),
        };
        structure.push_str(&format!("    <Output valueReference=\"{}\" dependencies=\"{deps}\"/>\n", o.vr));
    }
    structure.push_str(&format!("    <ContinuousStateDerivative valueReference=\"{DER_Q_VR_FIRST}\" dependencies=\"{P_VR_FIRST}\"/>\n"));
    structure.push_str(&format!(
        "    <ContinuousStateDerivative valueReference=\"{DER_P_VR_FIRST}\" dependencies=\"{Q_VR_FIRST} {P_VR_FIRST} {v} {ba} {alpha}\"/>\n"
    ));
    let calculated = variables.iter().filter(|v| v.causality == Causality::CalculatedParameter).map(|v| v.vr);
    for vr in outputs.iter().map(|o| o.vr).chain(calculated).chain([Q_VR_FIRST, P_VR_FIRST, DER_Q_VR_FIRST, DER_P_VR_FIRST]) {
        structure.push_str(&format!("    <InitialUnknown valueReference=\"{vr}\"/>\n"));
    }
    structure.push_str("  </ModelStructure>");

    let text = frame(variant)?
        .replace("<!-- @FROM_FMI2 -->", &shared_blocks(variant)?)
        .replace("<!-- @MODEL_VARIABLES -->", &vars)
        .replace("<!-- @MODEL_STRUCTURE -->", &structure);
    let h = super::fmi2::fnv(text.as_bytes());
    Ok(text.replace("@TOKEN", &format!("{:04x}-{:010x}{n:02x}", (h >> 48) & 0xffff, h & 0xff_ffff_ffff)))
}
