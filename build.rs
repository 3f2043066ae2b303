//! The FMU's variables from their one list, `modelDescription/variables.rs`, in three passes:
//! - parse: emit the FMI 2.0 model description for the build's N (`modelDescription/fmi2.rs`)
//!   and read it back as XML (what an importer will see);
//! - check: the frame (capabilities, units, types, log categories) against the list, and the
//!   list against itself (unique names and value references, typed start values inside their
//!   bounds, units declared); any inconsistency fails the build with a message;
//! - emit: `$OUT_DIR/variables.rs`, included by `src/fmu/variables.rs`: value references, start
//!   values, one enum per type and causality, the `Parameters` and `Inputs` structs with their
//!   typed accessors and bounds. The Rust side uses nothing else for variables.

use std::collections::{HashMap, HashSet};
use std::fmt::Write as _;
use std::path::PathBuf;

#[path = "modelDescription/variables.rs"]
#[allow(dead_code)]
mod variables;

#[path = "modelDescription/fmi2.rs"]
#[allow(dead_code)]
mod fmi2;

#[path = "modelDescription/fmi3.rs"]
#[allow(dead_code)]
mod fmi3;

use variables::{Causality, Kind, Variable, Variant, PHYSICAL_DESCRIPTIONS, PHYSICAL_REPLACEMENTS, VARIABLES};
const LOG_CATEGORIES: [&str; 5] = ["logStatusError", "logStatusWarning", "logSolver", "logAll", "logModelSwitch"];

fn main() {
    for file in [
        "build.rs",
        "modelDescription/variables.rs",
        "modelDescription/fmi2.rs",
        "modelDescription/fmi2.xml",
        "modelDescription/fmi3.rs",
        "modelDescription/fmi3.xml",
    ] {
        println!("cargo:rerun-if-changed={file}");
    }
    println!("cargo:rerun-if-env-changed=MAGPIPE_MODES");
    let modes = variables::modes_from_env(std::env::var("MAGPIPE_MODES").ok().as_deref()).unwrap_or_else(|e| fail(&[e]));
    let mut code = String::new();
    for variant in Variant::ALL {
        let text = fmi2::model_description_of(variant, modes).unwrap_or_else(|e| fail(&[e]));
        let frame = parse(&text).unwrap_or_else(|e| fail(&[e]));
        let text3 = fmi3::model_description_of(variant, modes).unwrap_or_else(|e| fail(&[e]));
        let token = parse_fmi3(&text3).unwrap_or_else(|e| fail(&[e]));
        let errors = check(&frame, variant);
        if !errors.is_empty() {
            fail(&errors);
        }
        let prefix = if variant == Variant::Physical { "PHYSICAL_" } else { "" };
        code += &match variant {
            Variant::Regular => emit(&frame, &text, modes),
            Variant::Physical => emit_physical(&frame, &text, modes),
        };
        code += &format!(
            "/// The FMI 3.0 model description of this build ({0}).\npub const {prefix}MODEL_DESCRIPTION_FMI3: &str = {text3:?};\n/// The FMI 3.0 instantiation token of {0} (a hash of that description).\npub const {prefix}INSTANTIATION_TOKEN: &str = {token:?};\n",
            variant.model_identifier()
        );
    }
    let out = PathBuf::from(std::env::var("OUT_DIR").expect("cargo sets OUT_DIR")).join("variables.rs");
    std::fs::write(&out, code).unwrap_or_else(|e| fail(&[format!("cannot write {}: {e}", out.display())]));
}

fn fail(errors: &[String]) -> ! {
    eprintln!("error: modelDescription/variables.rs and the frame modelDescription/fmi2.xml are inconsistent:\n  {}", errors.join("\n  "));
    std::process::exit(1)
}

// ----- parse ---------------------------------------------------------------------------------

/// What the emitted description declares besides the list's own rows.
struct Frame {
    guid: String,
    fmi_version: String,
    /// (element, attribute) -> value of the CoSimulation and ModelExchange capability flags.
    flags: HashMap<(String, String), String>,
    event_indicators: Option<String>,
    /// Unit name -> its display units.
    units: HashMap<String, HashSet<String>>,
    /// Enumeration type -> item values, in order.
    enumerations: HashMap<String, Vec<i32>>,
    categories: Vec<String>,
    /// (name, value reference) of every ScalarVariable, in order.
    scalars: Vec<(String, u32)>,
}

fn parse(text: &str) -> Result<Frame, String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| format!("XML parse error: {e}"))?;
    let root = doc.root_element();
    let child = |name: &str| root.children().find(|n| n.has_tag_name(name));
    let mut flags = HashMap::new();
    for element in ["CoSimulation", "ModelExchange"] {
        for a in child(element).iter().flat_map(|e| e.attributes()) {
            flags.insert((element.to_string(), a.name().to_string()), a.value().to_string());
        }
    }
    let mut units = HashMap::new();
    for u in child("UnitDefinitions").iter().flat_map(|ud| ud.children().filter(|n| n.has_tag_name("Unit"))) {
        let displays =
            u.children().filter(|n| n.has_tag_name("DisplayUnit")).filter_map(|d| d.attribute("name")).map(String::from).collect();
        units.insert(u.attribute("name").unwrap_or_default().to_string(), displays);
    }
    let mut enumerations = HashMap::new();
    for st in child("TypeDefinitions").iter().flat_map(|td| td.children().filter(|n| n.has_tag_name("SimpleType"))) {
        if let Some(en) = st.children().find(|n| n.has_tag_name("Enumeration")) {
            let values = en
                .children()
                .filter(|n| n.has_tag_name("Item"))
                .map(|item| item.attribute("value").and_then(|v| v.parse::<i32>().ok()).unwrap_or(i32::MIN))
                .collect();
            enumerations.insert(st.attribute("name").unwrap_or_default().to_string(), values);
        }
    }
    let categories = child("LogCategories")
        .iter()
        .flat_map(|lc| lc.children().filter(|n| n.has_tag_name("Category")))
        .filter_map(|c| c.attribute("name"))
        .map(String::from)
        .collect();
    let scalars = child("ModelVariables")
        .iter()
        .flat_map(|mv| mv.children().filter(|n| n.has_tag_name("ScalarVariable")))
        .map(|sv| {
            (
                sv.attribute("name").unwrap_or_default().to_string(),
                sv.attribute("valueReference").and_then(|v| v.parse().ok()).unwrap_or(u32::MAX),
            )
        })
        .collect();
    Ok(Frame {
        guid: root.attribute("guid").unwrap_or_default().to_string(),
        fmi_version: root.attribute("fmiVersion").unwrap_or_default().to_string(),
        flags,
        event_indicators: root.attribute("numberOfEventIndicators").map(String::from),
        units,
        enumerations,
        categories,
        scalars,
    })
}

/// The FMI 3.0 description parses, declares fmiVersion 3.0 and one independent variable; its token.
fn parse_fmi3(text: &str) -> Result<String, String> {
    let doc = roxmltree::Document::parse(text).map_err(|e| format!("FMI 3.0 description: XML parse error: {e}"))?;
    let root = doc.root_element();
    if root.attribute("fmiVersion") != Some("3.0") {
        return Err("the FMI 3.0 description must declare fmiVersion 3.0".into());
    }
    let mv = root.children().find(|n| n.has_tag_name("ModelVariables")).ok_or("the FMI 3.0 description has no ModelVariables")?;
    if mv.children().filter(|n| n.attribute("causality") == Some("independent")).count() != 1 {
        return Err("the FMI 3.0 description must have exactly one independent variable".into());
    }
    Ok(root.attribute("instantiationToken").unwrap_or_default().to_string())
}

// ----- check ---------------------------------------------------------------------------------

fn check(frame: &Frame, variant: Variant) -> Vec<String> {
    let mut errors = Vec::new();
    if frame.fmi_version != "2.0" {
        errors.push("fmiVersion must be \"2.0\"".into());
    }
    if frame.guid.len() != 38 {
        errors.push(format!("the GUID {:?} must be {{8-4-4-4-12}} hex digits", frame.guid));
    }
    let flag = |element: &str, name: &str| frame.flags.get(&(element.to_string(), name.to_string())).map(String::as_str);
    for element in ["CoSimulation", "ModelExchange"] {
        if flag(element, "modelIdentifier") != Some(variant.model_identifier()) {
            errors.push(format!("{element}/@modelIdentifier must be {}", variant.model_identifier()));
        }
    }
    for (element, name) in [
        ("CoSimulation", "canHandleVariableCommunicationStepSize"),
        ("CoSimulation", "canGetAndSetFMUstate"),
        ("CoSimulation", "canSerializeFMUstate"),
        ("CoSimulation", "canInterpolateInputs"),
        ("ModelExchange", "canGetAndSetFMUstate"),
        ("ModelExchange", "canSerializeFMUstate"),
        ("ModelExchange", "providesDirectionalDerivative"),
    ] {
        if flag(element, name) != Some("true") {
            errors.push(format!("{element}/@{name} must be true (the Rust side implements it)"));
        }
    }
    if frame.event_indicators.as_deref() != Some("0") {
        errors.push("numberOfEventIndicators must be 0 (the model has no events)".into());
    }
    if frame.categories != LOG_CATEGORIES {
        errors.push(format!("LogCategories must be {LOG_CATEGORIES:?} in this order (src/fmu/logging.rs), found {:?}", frame.categories));
    }
    for (name, values) in &frame.enumerations {
        if values.is_empty() || values.windows(2).any(|w| w[1] != w[0] + 1) || values.contains(&i32::MIN) {
            errors.push(format!("enumeration {name}: item values must be consecutive integers (the Rust side checks a range)"));
        }
    }
    let mut names = HashSet::new();
    let mut vrs = HashSet::new();
    for (name, vr) in &frame.scalars {
        if !names.insert(name.as_str()) {
            errors.push(format!("duplicate variable name {name}"));
        }
        if !vrs.insert(*vr) {
            errors.push(format!("duplicate valueReference {vr} ({name})"));
        }
    }
    for v in &variant.variables() {
        errors.extend(check_variable(v, frame));
    }
    if variant == Variant::Physical {
        for (field, _) in PHYSICAL_REPLACEMENTS {
            if !VARIABLES.iter().any(|v| v.field == *field) {
                errors.push(format!("PHYSICAL_REPLACEMENTS replaces {field}, which is not a field of VARIABLES"));
            }
        }
        for p in PHYSICAL_DESCRIPTIONS {
            if !VARIABLES.iter().any(|v| v.field == p.field) || PHYSICAL_REPLACEMENTS.iter().any(|(f, _)| *f == p.field) {
                errors.push(format!("PHYSICAL_DESCRIPTIONS describes {}, which is not a shared field of VARIABLES", p.field));
            }
        }
        // src/fmu/physical.rs maps MagPipePhysical's own rows as Real scalars; a name shared
        // with MagPipe keeps its value reference (one `vr` constant).
        for p in physical_rows() {
            if p.count != 1 || !matches!(p.kind, Kind::Real { .. }) {
                errors.push(format!("{}: MagPipePhysical's own variables are Real scalars", p.name));
            }
            if VARIABLES.iter().any(|v| v.name == p.name && v.vr != p.vr) {
                errors.push(format!("{}: a name MagPipe has keeps its value reference in MagPipePhysical", p.name));
            }
        }
    }
    errors
}

fn check_variable(v: &Variable, frame: &Frame) -> Vec<String> {
    let mut errors = Vec::new();
    let name = v.name;
    if v.description.trim().is_empty() {
        errors.push(format!("{name}: every variable needs a description"));
    }
    if !v.field.chars().all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_') || v.field.is_empty() {
        errors.push(format!("{name}: field {:?} must be a snake_case Rust name", v.field));
    }
    match (v.causality, v.start) {
        (Causality::Output, Some(_)) => errors.push(format!("output {name} is calculated: it must not have a start value")),
        (Causality::Input | Causality::Parameter, None) => errors.push(format!("{name} needs a start value")),
        (Causality::CalculatedParameter, Some(_)) => errors.push(format!("calculated parameter {name}: it must not have a start value")),
        _ => {}
    }
    if v.count == 0 || (v.count != 1 && v.causality == Causality::Input) {
        errors.push(format!("{name}: inputs are scalars, arrays have at least one element"));
    }
    let number =
        |s: &str| if s == "@MODES" { Some(variables::DEFAULT_MODES as f64) } else { s.parse::<f64>().ok().filter(|x| x.is_finite()) };
    let (min, max) = (v.min.map(number), v.max.map(number));
    if min == Some(None) || max == Some(None) {
        errors.push(format!("{name}: min and max must be finite numbers"));
    }
    let (min, max) = (min.flatten(), max.flatten());
    let items = match v.kind {
        Kind::Enumeration { declared_type } => match frame.enumerations.get(declared_type) {
            Some(items) => items.clone(),
            None => {
                errors.push(format!("{name}: Enumeration type {declared_type:?} is not in the frame's TypeDefinitions"));
                Vec::new()
            }
        },
        _ => Vec::new(),
    };
    if let Some(s) = v.start {
        let ok = match v.kind {
            Kind::Real { .. } => s.parse::<f64>().is_ok_and(f64::is_finite),
            Kind::Integer => s == "@MODES" || s.parse::<i32>().is_ok(),
            Kind::Enumeration { .. } => s.parse::<i32>().is_ok_and(|x| items.contains(&x)),
            Kind::Boolean => s == "true" || s == "false",
        };
        if !ok {
            errors.push(format!("{name}: start value {s:?} is not a valid value of its type"));
        }
        if let Some(x) = number(s) {
            if min.is_some_and(|m| x < m) || max.is_some_and(|m| x > m) {
                errors.push(format!("{name}: start value {s} is outside [{:?}, {:?}]", v.min, v.max));
            }
        }
    }
    if let (Some(a), Some(b)) = (min, max) {
        if a > b {
            errors.push(format!("{name}: min {a} > max {b}"));
        }
    }
    if let Kind::Real { unit, display_unit, .. } = v.kind {
        match frame.units.get(unit) {
            None => errors.push(format!("{name}: unit {unit} is not in the frame's UnitDefinitions")),
            Some(displays) => {
                if let Some(d) = display_unit.filter(|d| !displays.contains(*d)) {
                    errors.push(format!("{name}: displayUnit {d} is not declared for unit {unit}"));
                }
            }
        }
    } else if matches!(v.kind, Kind::Boolean | Kind::Enumeration { .. }) && (v.min.is_some() || v.max.is_some()) {
        errors.push(format!("{name}: Booleans and Enumerations take no min or max (the items are the range)"));
    }
    errors
}

// ----- emit ----------------------------------------------------------------------------------

fn camel(field: &str) -> String {
    field
        .split('_')
        .map(|w| {
            let mut c = w.chars();
            c.next().map(|f| f.to_ascii_uppercase().to_string() + c.as_str()).unwrap_or_default()
        })
        .collect()
}

fn upper(name: &str) -> String {
    name.chars().map(|c| if c.is_ascii_alphanumeric() { c.to_ascii_uppercase() } else { '_' }).collect()
}

fn rust_type(kind: Kind) -> &'static str {
    match kind {
        Kind::Real { .. } => "f64",
        Kind::Integer | Kind::Enumeration { .. } => "i32",
        Kind::Boolean => "bool",
    }
}

/// The FMI 2.0 type a variable is read and written with (Enumerations as Integers).
fn access_type(kind: Kind) -> &'static str {
    match kind {
        Kind::Real { .. } => "Real",
        Kind::Integer | Kind::Enumeration { .. } => "Integer",
        Kind::Boolean => "Boolean",
    }
}

fn literal(v: &Variable, modes: usize) -> String {
    let s = v.start.unwrap_or_default();
    match v.kind {
        Kind::Real { .. } => format!("{:?}", s.parse::<f64>().unwrap_or_default()),
        _ if s == "@MODES" => modes.to_string(),
        _ => s.to_string(),
    }
}

fn bound(x: Option<&str>, modes: usize) -> String {
    match x {
        None => "None".into(),
        Some("@MODES") => format!("Some({modes}.0)"),
        Some(s) => format!("Some({:?})", s.parse::<f64>().unwrap_or_default()),
    }
}

fn rows<'a>(causality: Causality, ty: &'a str) -> impl Iterator<Item = &'static Variable> + 'a {
    VARIABLES.iter().filter(move |v| v.causality == causality && access_type(v.kind) == ty)
}

/// `pub enum <name>` over the rows, with `name()`, `vr()`, `bounds()` and `ALL` (scalars only).
fn emit_enum(w: &mut String, name: &str, doc: &str, list: &[&Variable], frame: &Frame, modes: usize) {
    let _ = writeln!(w, "/// {doc}");
    let _ = writeln!(w, "#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]\npub enum {name} {{");
    for v in list {
        let _ = writeln!(w, "    /// {}", v.description.replace("{k}", "k").replace("{last}", &(v.first_index + v.count - 1).to_string()));
        if v.count == 1 {
            let _ = writeln!(w, "    {},", camel(v.field));
        } else {
            let _ = writeln!(w, "    {}(usize),", camel(v.field));
        }
    }
    let _ = writeln!(w, "}}\nimpl {name} {{");
    let all: Vec<String> = list
        .iter()
        .flat_map(|v| {
            (0..v.count)
                .map(move |k| if v.count == 1 { format!("{name}::{}", camel(v.field)) } else { format!("{name}::{}({k})", camel(v.field)) })
        })
        .collect();
    let _ = writeln!(w, "    /// Every variable of this kind (array elements one by one), in ModelVariables order.");
    let _ = writeln!(w, "    pub const ALL: [{name}; {}] = [{}];", all.len(), all.join(", "));
    let arm = |v: &Variable| if v.count == 1 { camel(v.field) } else { format!("{}(_)", camel(v.field)) };
    let _ = writeln!(w, "    /// The name in the model description (arrays: without the index).\n    pub fn name(self) -> &'static str {{\n        match self {{");
    for v in list {
        let _ = writeln!(w, "            {name}::{} => {:?},", arm(v), v.name);
    }
    let _ = writeln!(w, "        }}\n    }}");
    let _ = writeln!(w, "    /// The value reference.\n    pub fn vr(self) -> u32 {{\n        match self {{");
    for v in list {
        if v.count == 1 {
            let _ = writeln!(w, "            {name}::{} => {},", camel(v.field), v.vr);
        } else {
            let _ = writeln!(w, "            {name}::{}(k) => {} + k as u32,", camel(v.field), v.vr);
        }
    }
    let _ = writeln!(w, "        }}\n    }}");
    let _ =
        writeln!(w, "    /// The variable of a value reference.\n    pub fn from_vr(vr: u32) -> Option<{name}> {{\n        match vr {{");
    for v in list {
        if v.count == 1 {
            let _ = writeln!(w, "            {} => Some({name}::{}),", v.vr, camel(v.field));
        } else {
            let _ = writeln!(
                w,
                "            {}..={} => Some({name}::{}((vr - {}) as usize)),",
                v.vr,
                v.vr + v.count as u32 - 1,
                camel(v.field),
                v.vr
            );
        }
    }
    let _ = writeln!(w, "            _ => None,\n        }}\n    }}");
    if list.iter().all(|v| v.causality != Causality::Output) {
        let _ = writeln!(w, "    /// The (min, max) of the model description (Enumerations: the first and last item).\n    pub fn bounds(self) -> (Option<f64>, Option<f64>) {{\n        match self {{");
        for v in list {
            let (lo, hi) = match v.kind {
                Kind::Enumeration { declared_type } => {
                    let items = &frame.enumerations[declared_type];
                    (format!("Some({}.0)", items[0]), format!("Some({}.0)", items[items.len() - 1]))
                }
                _ => (bound(v.min, modes), bound(v.max, modes)),
            };
            let _ = writeln!(w, "            {name}::{} => ({lo}, {hi}),", arm(v));
        }
        let _ = writeln!(w, "        }}\n    }}");
    }
    let _ = writeln!(w, "}}\n");
}

/// A struct with one field per row, its Default from the start values and typed accessors
/// through the enums `enum_of("Real")`, `enum_of("Integer")`, `enum_of("Boolean")`.
fn emit_struct(w: &mut String, name: &str, doc: &str, fields: &[&Variable], enum_of: &dyn Fn(&str) -> String, modes: usize) {
    let _ = writeln!(w, "/// {doc}");
    let _ = writeln!(w, "#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]\npub struct {name} {{");
    for v in fields {
        let ty = if v.count == 1 { rust_type(v.kind).to_string() } else { format!("[{}; {}]", rust_type(v.kind), v.count) };
        let _ = writeln!(w, "    /// {} ({})\n    pub {}: {ty},", v.description, v.name, v.field);
    }
    let _ = writeln!(w, "}}\nimpl Default for {name} {{\n    fn default() -> Self {{\n        {name} {{");
    for v in fields {
        let value = if v.count == 1 { literal(v, modes) } else { format!("[{}; {}]", literal(v, modes), v.count) };
        let _ = writeln!(w, "            {}: {value},", v.field);
    }
    let _ = writeln!(w, "        }}\n    }}\n}}\nimpl {name} {{");
    for (ty, rust) in [("Real", "f64"), ("Integer", "i32"), ("Boolean", "bool")] {
        let list: Vec<&&Variable> = fields.iter().filter(|v| access_type(v.kind) == ty).collect();
        if list.is_empty() {
            continue;
        }
        let enum_name = enum_of(ty);
        let getter = ty.to_ascii_lowercase();
        let _ = writeln!(
            w,
            "    /// The value of a {ty} {}.\n    pub fn {getter}(&self, var: {enum_name}) -> {rust} {{\n        match var {{",
            name.to_ascii_lowercase()
        );
        for v in &list {
            if v.count == 1 {
                let _ = writeln!(w, "            {enum_name}::{} => self.{},", camel(v.field), v.field);
            } else {
                let _ = writeln!(w, "            {enum_name}::{}(k) => self.{}[k],", camel(v.field), v.field);
            }
        }
        let _ = writeln!(w, "        }}\n    }}");
        let _ = writeln!(w, "    /// Store a {ty} value (unchecked: see src/fmu/validation.rs).\n    pub fn set_{getter}(&mut self, var: {enum_name}, x: {rust}) {{\n        match var {{");
        for v in &list {
            if v.count == 1 {
                let _ = writeln!(w, "            {enum_name}::{} => self.{} = x,", camel(v.field), v.field);
            } else {
                let _ = writeln!(w, "            {enum_name}::{}(k) => self.{}[k] = x,", camel(v.field), v.field);
            }
        }
        let _ = writeln!(w, "        }}\n    }}");
    }
    let _ = writeln!(w, "}}\n");
}

/// `pub const {name}: [VariableInfo; n]`: the scalars of a description, in order.
fn emit_table(w: &mut String, name: &str, doc: &str, variables: &[Variable], modes: usize) {
    let scalars = fmi2::scalars_of(variables);
    let _ = writeln!(w, "/// {doc}\npub const {name}: [VariableInfo; {}] = [", scalars.len());
    for sc in scalars {
        let v = sc.variable;
        let causality = match v.causality {
            Causality::Input => "Input",
            Causality::Parameter => "Parameter",
            Causality::Output => "Output",
            Causality::CalculatedParameter => "CalculatedParameter",
        };
        let start =
            v.start.map_or("None".to_string(), |st| format!("Some({:?})", if st == "@MODES" { modes.to_string() } else { st.to_string() }));
        let _ = writeln!(
            w,
            "    VariableInfo {{ name: {:?}, vr: {}, ty: VarType::{}, causality: Causality::{causality}, start: {start} }},",
            sc.name,
            sc.vr,
            access_type(v.kind)
        );
    }
    let _ = writeln!(w, "];");
}

/// The rows of MagPipePhysical that MagPipe does not have as they are (new or changed).
fn physical_rows() -> Vec<Variable> {
    variables::physical_rows_replaced().into_iter().filter(|p| !VARIABLES.contains(p)).collect()
}

/// The rows of MagPipePhysical whose names MagPipe does not have (their own `vr` and `start` constants).
fn physical_names() -> Vec<Variable> {
    physical_rows().into_iter().filter(|p| !VARIABLES.iter().any(|v| v.name == p.name)).collect()
}

fn emit(frame: &Frame, text: &str, modes: usize) -> String {
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(w, "// Generated by build.rs from modelDescription/variables.rs. Do not edit.");
    let _ = writeln!(
        w,
        "/// The FMU's GUID (fmi2Instantiate checks it; a hash of the model description).\npub const GUID: &str = {:?};",
        frame.guid
    );
    let id = Variant::Regular.model_identifier();
    let _ = writeln!(
        w,
        "/// The modelIdentifier: the shared library is binaries/<platform>/{id}.so.\npub const MODEL_IDENTIFIER: &str = {id:?};"
    );
    let _ = writeln!(
        w,
        "/// The log categories of the model description, in order.\npub const LOG_CATEGORIES: [&str; {}] = {LOG_CATEGORIES:?};",
        LOG_CATEGORIES.len()
    );
    let _ =
        writeln!(w, "/// Number of centreline points of shape_x / shape_y.\npub const SHAPE_POINTS: usize = {};", variables::SHAPE_POINTS);
    let _ = writeln!(
        w,
        "/// N of this build (MAGPIPE_MODES, default 3): Model Exchange has 2 N continuous states.\npub const ME_MODES: usize = {modes};"
    );
    let _ = writeln!(w, "/// The FMI 2.0 model description of this build.\npub const MODEL_DESCRIPTION: &str = {text:?};");
    emit_table(w, "VARIABLES", "Every scalar of ModelVariables, in order (index = position + 1).", VARIABLES, modes);
    let extra = physical_names();
    let _ = writeln!(
        w,
        "/// Value references, one constant per variable (arrays: the first element), MagPipePhysical's own after MagPipe's.\npub mod vr {{"
    );
    for v in VARIABLES.iter().chain(&extra) {
        let suffix = if v.count == 1 { "" } else { "_FIRST" };
        let _ = writeln!(w, "    pub const {}{suffix}: u32 = {};", upper(v.name), v.vr);
    }
    for (name, first) in [
        ("Q", variables::Q_VR_FIRST),
        ("P", variables::P_VR_FIRST),
        ("DER_Q", variables::DER_Q_VR_FIRST),
        ("DER_P", variables::DER_P_VR_FIRST),
    ] {
        let _ = writeln!(w, "    /// Value reference of the first of the N variables {name} (the others follow).\n    pub const {name}_FIRST: u32 = {first};");
    }
    let _ =
        writeln!(w, "}}\n/// Start values of the inputs and parameters, typed (MagPipePhysical's own after MagPipe's).\npub mod start {{");
    for v in VARIABLES.iter().chain(&extra).filter(|v| v.start.is_some()) {
        let _ = writeln!(w, "    pub const {}: {} = {};", upper(v.name), rust_type(v.kind), literal(v, modes));
    }
    let _ = writeln!(w, "}}\n");
    for (name, doc, causality, ty) in [
        ("RealInput", "The Real inputs.", Causality::Input, "Real"),
        ("RealParameter", "The Real parameters.", Causality::Parameter, "Real"),
        ("IntegerParameter", "The Integer parameters (and Enumerations, read as Integers).", Causality::Parameter, "Integer"),
        ("BooleanParameter", "The Boolean parameters.", Causality::Parameter, "Boolean"),
        ("RealOutput", "The Real outputs.", Causality::Output, "Real"),
        ("IntegerOutput", "The Integer outputs.", Causality::Output, "Integer"),
    ] {
        let list: Vec<&Variable> = rows(causality, ty).collect();
        emit_enum(w, name, doc, &list, frame, modes);
    }
    let parameters: Vec<&Variable> = VARIABLES.iter().filter(|v| v.causality == Causality::Parameter).collect();
    let parameter_enum = |ty: &str| format!("{ty}Parameter");
    emit_struct(w, "Parameters", "The FMU's parameters (all fixed: set before initialisation).", &parameters, &parameter_enum, modes);
    let inputs: Vec<&Variable> = VARIABLES.iter().filter(|v| v.causality == Causality::Input).collect();
    emit_struct(w, "Inputs", "The inputs as last set.", &inputs, &|_| "RealInput".to_string(), modes);
    s
}

/// MagPipePhysical's side: its GUID, description, table of scalars, and the enums of its own
/// rows ([`physical_rows`]): `PhysicalInput`, `PipeParameter` (with the struct
/// `PipeParameters`), `CalculatedParameter`, `PhysicalOutput`.
fn emit_physical(frame: &Frame, text: &str, modes: usize) -> String {
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(
        w,
        "/// MagPipePhysical's GUID (fmi2Instantiate with it makes a MagPipePhysical instance; a hash of its model description).\npub const PHYSICAL_GUID: &str = {:?};",
        frame.guid
    );
    let id = Variant::Physical.model_identifier();
    let _ = writeln!(w, "/// MagPipePhysical's modelIdentifier (the same library, named binaries/<platform>/{id}.so).\npub const PHYSICAL_MODEL_IDENTIFIER: &str = {id:?};");
    let _ = writeln!(
        w,
        "/// MagPipePhysical's FMI 2.0 model description of this build.\npub const PHYSICAL_MODEL_DESCRIPTION: &str = {text:?};"
    );
    emit_table(
        w,
        "PHYSICAL_VARIABLES",
        "Every scalar of MagPipePhysical's ModelVariables, in order.",
        &variables::physical_variables(),
        modes,
    );
    let physical = fmi2::scalars_of(&variables::physical_variables());
    let magpipe_only: Vec<String> = fmi2::scalars()
        .iter()
        .filter(|s| !physical.iter().any(|p| p.vr == s.vr && access_type(p.variable.kind) == access_type(s.variable.kind)))
        .map(|s| s.vr.to_string())
        .collect();
    let _ = writeln!(
        w,
        "/// MagPipe's value references that MagPipePhysical does not have (v, critical_velocity, ...).\npub const MAGPIPE_ONLY: [u32; {}] = [{}];",
        magpipe_only.len(),
        magpipe_only.join(", ")
    );
    let own = physical_rows();
    let of = |causality: Causality| -> Vec<&Variable> { own.iter().filter(|v| v.causality == causality).collect() };
    for (name, doc, causality) in [
        ("PhysicalInput", "MagPipePhysical's own Real inputs.", Causality::Input),
        ("PipeParameter", "MagPipePhysical's pipe properties (Real parameters).", Causality::Parameter),
        ("CalculatedParameter", "MagPipePhysical's calculated parameters (MagPipe's groups and scales).", Causality::CalculatedParameter),
        ("PhysicalOutput", "MagPipePhysical's own Real outputs.", Causality::Output),
    ] {
        emit_enum(w, name, doc, &of(causality), frame, modes);
    }
    emit_struct(
        w,
        "PipeParameters",
        "MagPipePhysical's pipe properties, SI units (all fixed: set before initialisation).",
        &of(Causality::Parameter),
        &|_| "PipeParameter".to_string(),
        modes,
    );
    s
}
