//! Reads `modelDescription/modelDescription.xml`, checks it, and generates the Rust table of its
//! variables (`$OUT_DIR/variables.rs`, included by `src/fmi2/variables.rs`). The FMU code uses
//! only the generated constants for value references, so the XML and the Rust side cannot
//! disagree: a variable the Rust side needs that is missing, has another type or causality, a
//! duplicate value reference, or a wrong ModelStructure fails the build with a message.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::fmt::Write as _;
use std::path::PathBuf;

const XML: &str = "modelDescription/modelDescription.xml";

#[path = "modelDescription/expand.rs"]
#[allow(dead_code)]
mod expand;
const MODEL_IDENTIFIER: &str = "MagPipe";
/// Number of centreline points of `shape_x[k]`, `shape_y[k]`.
const SHAPE_POINTS: usize = 21;

/// The variables the Rust side reads or writes: (name, type, causality).
const REQUIRED: &[(&str, &str, &str)] = &[
    ("v", "Real", "input"),
    ("Ba", "Real", "input"),
    ("alpha", "Real", "input"),
    ("beta", "Real", "parameter"),
    ("gamma", "Real", "parameter"),
    ("mu", "Real", "parameter"),
    ("S", "Integer", "parameter"),
    ("N", "Integer", "parameter"),
    ("P_per_Ba", "Real", "parameter"),
    ("T0", "Real", "parameter"),
    ("L", "Real", "parameter"),
    ("model", "Enumeration", "parameter"),
    ("solver", "Enumeration", "parameter"),
    ("tolerance", "Real", "parameter"),
    ("rk4_step", "Real", "parameter"),
    ("nodes_per_panel", "Integer", "parameter"),
    ("initial_state", "Enumeration", "parameter"),
    ("initial_perturbation", "Real", "parameter"),
    ("flow_impulse", "Boolean", "parameter"),
    ("coil_time_constant", "Real", "parameter"),
    ("max_rhs_per_step", "Integer", "parameter"),
    ("buckling_side", "Integer", "parameter"),
    ("instability", "Integer", "output"),
    ("stable_equilibria", "Integer", "output"),
    ("zeta1", "Real", "output"),
    ("eta1", "Real", "output"),
    ("theta1", "Real", "output"),
    ("tip_x", "Real", "output"),
    ("tip_y", "Real", "output"),
    ("critical_velocity", "Real", "output"),
    ("stability_margin", "Real", "output"),
];

struct Var {
    index: usize,
    name: String,
    vr: u32,
    ty: String,
    causality: String,
    variability: String,
    start: Option<String>,
}

fn main() {
    println!("cargo:rerun-if-changed={XML}");
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=modelDescription/expand.rs");
    println!("cargo:rerun-if-env-changed=MAGPIPE_MODES");
    let template = std::fs::read_to_string(XML).unwrap_or_else(|e| fail(&format!("cannot read {XML}: {e}")));
    let modes = expand::modes_from_env(std::env::var("MAGPIPE_MODES").ok().as_deref()).unwrap_or_else(|e| fail(&e));
    let text = expand::expand(&template, modes).unwrap_or_else(|e| fail(&e));
    let code = match generate(&text, modes) {
        Ok(code) => code,
        Err(errors) => fail(&errors.join("\n  ")),
    };
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("variables.rs");
    std::fs::write(&out, code).unwrap_or_else(|e| fail(&format!("cannot write {}: {e}", out.display())));
}

fn fail(msg: &str) -> ! {
    eprintln!("error: {XML} is inconsistent with the Rust side of the FMU:\n  {msg}");
    std::process::exit(1)
}

fn generate(text: &str, modes: usize) -> Result<String, Vec<String>> {
    let doc = roxmltree::Document::parse(text).map_err(|e| vec![format!("XML parse error: {e}")])?;
    let root = doc.root_element();
    let mut errors = Vec::new();
    if root.tag_name().name() != "fmiModelDescription" {
        return Err(vec!["the root element must be fmiModelDescription".into()]);
    }
    if root.attribute("fmiVersion") != Some("2.0") {
        errors.push("fmiVersion must be \"2.0\"".into());
    }
    let guid = root.attribute("guid").unwrap_or_default().to_string();
    if guid.is_empty() {
        errors.push("the guid attribute is missing".into());
    }
    let child = |name: &str| root.children().find(|n| n.has_tag_name(name));
    match child("CoSimulation") {
        Some(cs) => {
            if cs.attribute("modelIdentifier") != Some(MODEL_IDENTIFIER) {
                errors.push(format!("CoSimulation/@modelIdentifier must be {MODEL_IDENTIFIER}"));
            }
            for flag in ["canHandleVariableCommunicationStepSize", "canGetAndSetFMUstate", "canSerializeFMUstate", "canInterpolateInputs"] {
                if cs.attribute(flag) != Some("true") {
                    errors.push(format!("CoSimulation/@{flag} must be true (the Rust side implements it)"));
                }
            }
        }
        None => errors.push("the CoSimulation element is missing".into()),
    }
    match child("ModelExchange") {
        Some(me) => {
            if me.attribute("modelIdentifier") != Some(MODEL_IDENTIFIER) {
                errors.push(format!("ModelExchange/@modelIdentifier must be {MODEL_IDENTIFIER}"));
            }
            for flag in ["canGetAndSetFMUstate", "canSerializeFMUstate", "providesDirectionalDerivative"] {
                if me.attribute(flag) != Some("true") {
                    errors.push(format!("ModelExchange/@{flag} must be true (the Rust side implements it)"));
                }
            }
        }
        None => errors.push("the ModelExchange element is missing".into()),
    }
    if root.attribute("numberOfEventIndicators") != Some("0") {
        errors.push("numberOfEventIndicators must be 0 (the model has no events)".into());
    }

    // Units and display units declared.
    let mut units: HashMap<String, HashSet<String>> = HashMap::new();
    if let Some(ud) = child("UnitDefinitions") {
        for u in ud.children().filter(|n| n.has_tag_name("Unit")) {
            let name = u.attribute("name").unwrap_or_default().to_string();
            let displays =
                u.children().filter(|n| n.has_tag_name("DisplayUnit")).filter_map(|d| d.attribute("name")).map(String::from).collect();
            units.insert(name, displays);
        }
    }
    // Enumeration types: declared type name -> item values (FMI 2.0 accesses them as Integers).
    let mut enumerations: HashMap<String, Vec<i32>> = HashMap::new();
    if let Some(td) = child("TypeDefinitions") {
        for st in td.children().filter(|n| n.has_tag_name("SimpleType")) {
            let name = st.attribute("name").unwrap_or_default().to_string();
            if let Some(en) = st.children().find(|n| n.has_tag_name("Enumeration")) {
                let mut values = Vec::new();
                for item in en.children().filter(|n| n.has_tag_name("Item")) {
                    match item.attribute("value").and_then(|v| v.parse::<i32>().ok()) {
                        Some(v) if item.attribute("name").is_some_and(|n| !n.is_empty()) => values.push(v),
                        _ => errors.push(format!("enumeration {name}: every Item needs a name and an integer value")),
                    }
                }
                if values.windows(2).any(|w| w[1] != w[0] + 1) {
                    errors.push(format!("enumeration {name}: item values must be consecutive (the Rust side checks a range)"));
                }
                enumerations.insert(name, values);
            }
        }
    }
    let categories: Vec<String> = child("LogCategories")
        .map(|lc| lc.children().filter(|n| n.has_tag_name("Category")).filter_map(|c| c.attribute("name")).map(String::from).collect())
        .unwrap_or_default();
    for needed in ["logStatusError", "logStatusWarning", "logSolver", "logAll"] {
        if !categories.iter().any(|c| c == needed) {
            errors.push(format!("LogCategories must declare {needed}"));
        }
    }

    // Variables.
    let mut vars = Vec::new();
    if let Some(mv) = child("ModelVariables") {
        for (i, sv) in mv.children().filter(|n| n.has_tag_name("ScalarVariable")).enumerate() {
            let index = i + 1;
            let name = sv.attribute("name").unwrap_or_default().to_string();
            let vr = match sv.attribute("valueReference").map(str::parse::<u32>) {
                Some(Ok(vr)) => vr,
                _ => {
                    errors.push(format!("variable {index} ({name}): missing or invalid valueReference"));
                    continue;
                }
            };
            if sv.attribute("description").is_none_or(|d| d.trim().is_empty()) {
                errors.push(format!("variable {name}: every variable needs a description"));
            }
            let Some(t) = sv.children().find(|n| n.is_element()) else {
                errors.push(format!("variable {name}: no type element"));
                continue;
            };
            let ty = t.tag_name().name().to_string();
            let start = t.attribute("start").map(String::from);
            let items = if ty == "Enumeration" {
                let declared = t.attribute("declaredType").unwrap_or_default();
                let items = enumerations.get(declared).cloned();
                if items.is_none() {
                    errors.push(format!("variable {name}: Enumeration type {declared:?} is not in TypeDefinitions"));
                }
                items.unwrap_or_default()
            } else {
                Vec::new()
            };
            if let Some(s) = &start {
                let ok = match ty.as_str() {
                    "Real" => s.parse::<f64>().is_ok_and(f64::is_finite),
                    "Integer" => s.parse::<i32>().is_ok(),
                    "Enumeration" => s.parse::<i32>().is_ok_and(|v| items.contains(&v)),
                    "Boolean" => s == "true" || s == "false",
                    _ => false,
                };
                if !ok {
                    errors.push(format!("variable {name}: start value {s:?} is not a valid {ty}"));
                }
            }
            if ty == "Real" {
                if let Some(u) = t.attribute("unit") {
                    match units.get(u) {
                        None => errors.push(format!("variable {name}: unit {u} is not in UnitDefinitions")),
                        Some(displays) => {
                            if let Some(d) = t.attribute("displayUnit") {
                                if !displays.contains(d) {
                                    errors.push(format!("variable {name}: displayUnit {d} is not declared for unit {u}"));
                                }
                            }
                        }
                    }
                } else {
                    errors.push(format!("variable {name}: every Real variable declares a unit"));
                }
            }
            vars.push(Var {
                index,
                name,
                vr,
                ty,
                causality: sv.attribute("causality").unwrap_or("local").to_string(),
                variability: sv.attribute("variability").unwrap_or("continuous").to_string(),
                start,
            });
        }
    } else {
        errors.push("the ModelVariables element is missing".into());
    }

    let mut by_name: HashMap<&str, &Var> = HashMap::new();
    let mut by_vr: HashMap<u32, &Var> = HashMap::new();
    for v in &vars {
        if by_name.insert(&v.name, v).is_some() {
            errors.push(format!("duplicate variable name {}", v.name));
        }
        if let Some(other) = by_vr.insert(v.vr, v) {
            errors.push(format!("duplicate valueReference {} ({} and {})", v.vr, other.name, v.name));
        }
        match (v.causality.as_str(), v.start.is_some()) {
            ("input" | "parameter", false) => errors.push(format!("{} {} needs a start value", v.causality, v.name)),
            ("output", true) => errors.push(format!("output {} is calculated: it must not have a start value", v.name)),
            _ => {}
        }
    }
    for (name, ty, causality) in REQUIRED {
        match by_name.get(name) {
            None => errors.push(format!("the Rust side needs variable {name} ({ty}, {causality})")),
            Some(v) if v.ty != *ty || v.causality != *causality => {
                errors.push(format!("variable {name} must be {ty} with causality {causality}, found {} {}", v.ty, v.causality))
            }
            _ => {}
        }
    }
    let mut shape_first = BTreeMap::new();
    for array in ["shape_x", "shape_y"] {
        let mut first = None;
        for k in 0..SHAPE_POINTS {
            let name = format!("{array}[{k}]");
            match by_name.get(name.as_str()) {
                Some(v) if v.ty == "Real" && v.causality == "output" => {
                    let f = *first.get_or_insert(v.vr);
                    if v.vr != f + k as u32 {
                        errors.push(format!(
                            "{array}[k] must have consecutive value references: {name} has {}, expected {}",
                            v.vr,
                            f + k as u32
                        ));
                    }
                }
                _ => errors.push(format!("the Rust side needs Real output {name}")),
            }
        }
        if by_name.contains_key(format!("{array}[{SHAPE_POINTS}]").as_str()) {
            errors.push(format!("{array} has more than {SHAPE_POINTS} points"));
        }
        shape_first.insert(array, first.unwrap_or(0));
    }
    let known_names: HashSet<&str> =
        REQUIRED.iter().map(|r| r.0).chain(vars.iter().filter(|v| v.name.starts_with("shape_")).map(|v| v.name.as_str())).collect();
    // The continuous states and their derivatives: names, value references and order.
    let mut state_indices = Vec::new();
    let mut derivative_indices = Vec::new();
    for (prefix, first, what) in [
        ("q", expand::Q_VR_FIRST, "state"),
        ("p", expand::P_VR_FIRST, "state"),
        ("der(q", expand::DER_Q_VR_FIRST, "derivative"),
        ("der(p", expand::DER_P_VR_FIRST, "derivative"),
    ] {
        for i in 0..modes {
            let name = if what == "state" { format!("{prefix}[{}]", i + 1) } else { format!("{prefix}[{}])", i + 1) };
            match by_name.get(name.as_str()) {
                Some(v) if v.ty == "Real" && v.causality == "local" && v.vr == first + i as u32 => {
                    if what == "state" {
                        state_indices.push(v.index)
                    } else {
                        derivative_indices.push(v.index)
                    }
                }
                _ => errors.push(format!("the Rust side needs local Real {name} with valueReference {}", first + i as u32)),
            }
        }
    }
    let known_names: HashSet<&str> =
        known_names.into_iter().chain(vars.iter().filter(|v| v.causality == "local").map(|v| v.name.as_str())).collect();
    for v in &vars {
        if !known_names.contains(v.name.as_str()) {
            errors.push(format!("variable {} is not known to the Rust side (add it to build.rs and src/fmi2)", v.name));
        }
    }

    // ModelStructure: Outputs and InitialUnknowns list exactly the outputs, by index, in order.
    let outputs: Vec<usize> = vars.iter().filter(|v| v.causality == "output").map(|v| v.index).collect();
    let initial_unknowns: Vec<usize> = outputs.iter().chain(&state_indices).chain(&derivative_indices).copied().collect();
    let n_vars = vars.len();
    match child("ModelStructure") {
        None => errors.push("the ModelStructure element is missing".into()),
        Some(ms) => {
            for (section, what, expected) in [
                ("Outputs", "outputs", &outputs),
                ("Derivatives", "state derivatives", &derivative_indices),
                ("InitialUnknowns", "initial unknowns (outputs, states, derivatives)", &initial_unknowns),
            ] {
                let listed: Vec<(usize, Option<String>)> = ms
                    .children()
                    .find(|n| n.has_tag_name(section))
                    .map(|s| {
                        s.children()
                            .filter(|n| n.has_tag_name("Unknown"))
                            .map(|u| {
                                (
                                    u.attribute("index").and_then(|i| i.parse().ok()).unwrap_or(0),
                                    u.attribute("dependencies").map(String::from),
                                )
                            })
                            .collect()
                    })
                    .unwrap_or_default();
                let indices: Vec<usize> = listed.iter().map(|l| l.0).collect();
                if indices != *expected {
                    errors.push(format!(
                        "ModelStructure/{section} must list the {what} by index in order: expected {expected:?}, found {indices:?}"
                    ));
                }
                for (idx, deps) in &listed {
                    for d in deps.as_deref().unwrap_or("").split_whitespace() {
                        match d.parse::<usize>() {
                            Ok(j) if (1..=n_vars).contains(&j) => {
                                let dv = &vars[j - 1];
                                let is_state = state_indices.contains(&j);
                                let allowed = if section == "Outputs" || section == "Derivatives" {
                                    dv.causality == "input" || is_state
                                } else {
                                    dv.causality == "input" || dv.causality == "parameter"
                                };
                                if !allowed {
                                    errors.push(format!(
                                        "ModelStructure/{section}: unknown {idx} depends on {} ({}), which is not an input or a state",
                                        dv.name, dv.causality
                                    ));
                                }
                            }
                            _ => errors.push(format!("ModelStructure/{section}: unknown {idx} has invalid dependency {d:?}")),
                        }
                    }
                }
            }
        }
    }
    if !errors.is_empty() {
        return Err(errors);
    }

    // Generate.
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(w, "// Generated by build.rs from {XML}. Do not edit.");
    let _ = writeln!(w, "/// The FMU's GUID (fmi2Instantiate checks it).");
    let _ = writeln!(w, "pub const GUID: &str = {guid:?};");
    let _ = writeln!(w, "/// CoSimulation/@modelIdentifier: the shared library is binaries/<platform>/{MODEL_IDENTIFIER}.so.");
    let _ = writeln!(w, "pub const MODEL_IDENTIFIER: &str = {MODEL_IDENTIFIER:?};");
    let _ = writeln!(w, "/// The log categories declared in the XML, in order.");
    let _ = writeln!(w, "pub const LOG_CATEGORIES: [&str; {}] = {categories:?};", categories.len());
    let _ = writeln!(w, "/// Number of centreline points of shape_x / shape_y.");
    let _ = writeln!(w, "pub const SHAPE_POINTS: usize = {SHAPE_POINTS};");
    let _ = writeln!(w, "/// N of this build (MAGPIPE_MODES, default 3): Model Exchange has 2 N continuous states.");
    let _ = writeln!(w, "pub const ME_MODES: usize = {modes};");
    let _ = writeln!(w, "/// The model description of this build (the expanded template).");
    let _ = writeln!(w, "pub const MODEL_DESCRIPTION: &str = {text:?};");
    let _ = writeln!(w, "/// Every variable of the XML, in ModelVariables order (index = position + 1).");
    let _ = writeln!(w, "pub const VARIABLES: [VariableInfo; {}] = [", vars.len());
    for v in &vars {
        let start = match &v.start {
            None => "None".to_string(),
            Some(st) => format!("Some({st:?})"),
        };
        let _ = writeln!(
            w,
            "    VariableInfo {{ name: {:?}, vr: {}, ty: VarType::{}, causality: Causality::{}, variability: {:?}, start: {start} }},",
            v.name,
            v.vr,
            // FMI 2.0 reads and writes Enumerations with fmi2GetInteger / fmi2SetInteger.
            if v.ty == "Enumeration" { "Integer" } else { &v.ty },
            capitalise(&v.causality),
            v.variability
        );
    }
    let _ = writeln!(w, "];");
    let _ = writeln!(w, "/// Value references, one constant per variable the Rust side uses.");
    let _ = writeln!(w, "pub mod vr {{");
    for (name, _, _) in REQUIRED {
        let _ = writeln!(w, "    pub const {}: u32 = {};", ident(name), by_name[name].vr);
    }
    for (array, first) in &shape_first {
        let _ = writeln!(w, "    /// Value reference of {array}[0]; {array}[k] is this plus k.");
        let _ = writeln!(w, "    pub const {}_FIRST: u32 = {first};", ident(array));
    }
    for (name, first) in
        [("Q", expand::Q_VR_FIRST), ("P", expand::P_VR_FIRST), ("DER_Q", expand::DER_Q_VR_FIRST), ("DER_P", expand::DER_P_VR_FIRST)]
    {
        let _ = writeln!(w, "    /// Value reference of the first of the N variables {name} (the others follow).");
        let _ = writeln!(w, "    pub const {name}_FIRST: u32 = {first};");
    }
    let _ = writeln!(w, "}}");
    let _ = writeln!(w, "/// Start values of the inputs and parameters, typed.");
    let _ = writeln!(w, "pub mod start {{");
    for (name, ty, causality) in REQUIRED {
        if *causality == "output" {
            continue;
        }
        let st = by_name[name].start.as_deref().unwrap_or_default();
        let (rty, lit) = match *ty {
            "Real" => ("f64", format!("{:?}", st.parse::<f64>().unwrap_or_default())),
            "Integer" | "Enumeration" => ("i32", st.to_string()),
            _ => ("bool", st.to_string()),
        };
        let _ = writeln!(w, "    pub const {}: {rty} = {lit};", ident(name));
    }
    let _ = writeln!(w, "}}");
    Ok(s)
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    c.next().map(|f| f.to_uppercase().chain(c).collect()).unwrap_or_default()
}

fn ident(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_uppercase() } else { '_' }).collect()
}
