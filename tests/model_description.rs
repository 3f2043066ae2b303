//! The model description emitted from the variable list is consistent for every N of a build
//! (build.rs checks N = MAGPIPE_MODES with an XML parser; this checks the others), and the
//! generated typed variables agree with the table of scalars.

#[path = "../modelDescription/variables.rs"]
#[allow(dead_code)]
mod variables;

#[path = "../modelDescription/fmi2.rs"]
#[allow(dead_code)]
mod fmi2;

use magpipe::fmu::variables::{
    lookup, BooleanParameter, Causality, IntegerOutput, IntegerParameter, IntegerVariable, RealInput, RealOutput, RealParameter,
    RealVariable, VarType, GUID, MODEL_DESCRIPTION, SHAPE_POINTS, VARIABLES,
};

#[test]
fn description_is_consistent_for_every_n() {
    let base = fmi2::scalars().len();
    let mut guids = std::collections::HashSet::new();
    for n in 1..=variables::MAX_BUILD_MODES {
        let xml = fmi2::model_description(n).unwrap();
        let guid = xml.split("guid=\"").nth(1).unwrap().split('"').next().unwrap().to_string();
        assert_eq!(guid.len(), 38, "N = {n}: GUID {guid}");
        assert!(guid.ends_with(&format!("{n:02x}}}")), "N = {n}: GUID {guid} ends with N");
        assert!(guids.insert(guid), "N = {n}: GUIDs differ between N");
        assert!(!xml.contains("@GUIDN") && !xml.contains("@MODES") && !xml.contains("<!-- @M"), "N = {n}: markers left");
        assert_eq!(xml.matches("<ScalarVariable").count(), base + 4 * n);
        assert_eq!(xml.matches("derivative=\"").count(), 2 * n);
        for i in 1..=n {
            for name in [format!("q[{i}]"), format!("p[{i}]"), format!("der(q[{i}])"), format!("der(p[{i}])")] {
                assert_eq!(xml.matches(&format!("name=\"{name}\"")).count(), 1, "N = {n}: {name}");
            }
        }
        assert!(xml.contains(&format!("<Integer start=\"{n}\" min=\"1\" max=\"32\"/>")));
        // der(q[1]) is the variable after the 2N states and depends on p[1].
        let dq1 = base + 2 * n + 1;
        assert!(xml.contains(&format!("<Unknown index=\"{dq1}\" dependencies=\"{}\"/>", base + n + 1)), "N = {n}");
    }
    assert!(fmi2::model_description(0).is_err());
    assert!(fmi2::model_description(variables::MAX_BUILD_MODES + 1).is_err());
    assert_eq!(variables::modes_from_env(None), Ok(3));
    assert_eq!(variables::modes_from_env(Some("6")), Ok(6));
    assert!(variables::modes_from_env(Some("six")).is_err());
    // The library's description is the one of the default build.
    assert_eq!(MODEL_DESCRIPTION, fmi2::model_description(variables::DEFAULT_MODES).unwrap());
    assert!(MODEL_DESCRIPTION.contains(GUID));
}

#[test]
fn every_scalar_has_its_typed_variable_and_back() {
    for row in VARIABLES.iter() {
        let found = match row.ty {
            VarType::Real => match RealVariable::from_vr(row.vr) {
                Some(RealVariable::Input(v)) => (v.vr(), v.name(), Causality::Input),
                Some(RealVariable::Parameter(v)) => (v.vr(), v.name(), Causality::Parameter),
                Some(RealVariable::Output(v)) => (v.vr(), v.name(), Causality::Output),
                other => panic!("{}: {other:?}", row.name),
            },
            VarType::Integer => match IntegerVariable::from_vr(row.vr) {
                Some(IntegerVariable::Parameter(v)) => (v.vr(), v.name(), Causality::Parameter),
                Some(IntegerVariable::Output(v)) => (v.vr(), v.name(), Causality::Output),
                None => panic!("{}", row.name),
            },
            VarType::Boolean => {
                let v = BooleanParameter::from_vr(row.vr).unwrap();
                (v.vr(), v.name(), Causality::Parameter)
            }
            VarType::String => panic!("no String variables"),
        };
        assert_eq!(found.0, row.vr, "{}", row.name);
        assert_eq!(row.name.split('[').next().unwrap(), found.1);
        assert_eq!(found.2, row.causality, "{}", row.name);
    }
    // One scalar per element of the list, and every parameter in one of the typed enums.
    assert_eq!(VARIABLES.len(), variables::VARIABLES.iter().map(|v| v.count).sum::<usize>());
    let parameters = variables::VARIABLES.iter().filter(|v| v.causality == variables::Causality::Parameter).map(|v| v.count).sum::<usize>();
    assert_eq!(RealParameter::ALL.len() + IntegerParameter::ALL.len() + 1, parameters);
    assert_eq!(RealInput::ALL.len(), 3);
    assert_eq!(lookup(RealOutput::ShapeY(SHAPE_POINTS - 1).vr(), VarType::Real).unwrap().name, format!("shape_y[{}]", SHAPE_POINTS - 1));
    assert_eq!(IntegerOutput::from_vr(IntegerOutput::StableEquilibria.vr()), Some(IntegerOutput::StableEquilibria));
    // Enumerations are bounded by their items; parameters' bounds are the description's.
    assert_eq!(IntegerParameter::Model.bounds(), (Some(0.0), Some(4.0)));
    assert_eq!(RealParameter::Beta.bounds(), (Some(0.0), Some(1.0)));
    assert_eq!(RealInput::V.bounds(), (Some(0.0), Some(20.0)));
}

/// The `description` attributes of a model description, unescaped.
fn descriptions(xml: &str) -> Vec<String> {
    xml.split("description=\"")
        .skip(1)
        .map(|rest| {
            let text = rest.split('"').next().unwrap();
            text.replace("&lt;", "<").replace("&gt;", ">").replace("&quot;", "\"").replace("&apos;", "'").replace("&amp;", "&")
        })
        .collect()
}

/// The words of a description that could name a variable: runs of letters, digits and `_`.
fn words(text: &str) -> Vec<&str> {
    text.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).filter(|w| !w.is_empty()).collect()
}

#[test]
fn magpipe_physical_describes_its_variables_in_its_own_names_and_units() {
    use magpipe::fmu::variables::{PHYSICAL_MODEL_DESCRIPTION, PHYSICAL_MODEL_DESCRIPTION_FMI3, PHYSICAL_VARIABLES};
    let base = |name: &'static str| name.split('[').next().unwrap();
    let physical: std::collections::HashSet<&str> = PHYSICAL_VARIABLES.iter().map(|v| base(v.name)).collect();
    // MagPipe's names that MagPipePhysical does not have (critical_velocity, ..., dvcr_dBa), and
    // the symbols of MagPipe's dimensionless load and critical velocity, P and v_cr, which
    // MagPipePhysical has as Ba (with P_per_Ba) and critical_flow_speed.
    let mut foreign: Vec<&str> = VARIABLES.iter().map(|v| base(v.name)).filter(|n| !physical.contains(n)).collect();
    foreign.sort_unstable();
    foreign.dedup();
    assert_eq!(foreign, ["critical_velocity", "critical_velocity_error", "dvcr_dBa", "dvcr_dalpha"]);
    foreign.extend(["P", "v_cr"]);
    // MagPipe's phrases of its input v: in MagPipePhysical v is an output, the flow is U.
    let input_v = ["jump of v", "v jumps", "as v rises", "up to v ="];
    for (version, xml) in [("FMI 2.0", PHYSICAL_MODEL_DESCRIPTION), ("FMI 3.0", PHYSICAL_MODEL_DESCRIPTION_FMI3)] {
        let texts = descriptions(xml);
        assert!(texts.len() > 60, "{version}: {} descriptions", texts.len());
        for text in &texts {
            let named: Vec<&str> = words(text).into_iter().filter(|w| foreign.contains(w)).collect();
            assert!(named.is_empty(), "{version}: {named:?} in {text:?}");
            assert!(!text.contains("MagPipe.fmu"), "{version}: names the other FMU in {text:?}");
            for phrase in input_v {
                assert!(!text.contains(phrase), "{version}: {phrase:?} in {text:?}");
            }
        }
    }
    // The check sees what it looks for: MagPipe's own description names P, v_cr and its input v.
    let magpipe = descriptions(magpipe::fmu::variables::MODEL_DESCRIPTION).join(" ");
    assert!(words(&magpipe).contains(&"P") && words(&magpipe).contains(&"v_cr") && magpipe.contains("jump of v"));
}
