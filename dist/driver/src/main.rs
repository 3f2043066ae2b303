//! `fmu-driver DIR LIBRARY [--scene ramp|flutter] [--stop S] [--step H]`: loads the FMU's shared
//! library LIBRARY at run time (dlopen / LoadLibrary, through libloading), reads the value
//! references, the GUID and the start value of `P_per_Ba` from `DIR/modelDescription.xml` (DIR is
//! the unpacked FMU), runs a scene through the FMI 2.0 co-simulation functions and prints its tip
//! trace.
//!
//! Both scenes have the field of the paper's limit cycle on (P = 10, alpha = pi/3) and start at
//! rest in the equilibrium of the start inputs (`initial_state` = 1), with steps of 0.01 s:
//! - `ramp` (default; the scene of examples/demo.py): the flow raised linearly from v = 0 to 10
//!   over the 60 s of the run (set before each step, as FMPy does with an input table): static
//!   deflection, then flutter past v_cr (about 7.06, at t = 42.4 s), grown from rounding noise;
//! - `flutter`: v = 10 throughout and `initial_perturbation` = 1e-3 (the README's example), 30 s:
//!   the flutter grows from that definite perturbation onto the limit cycle.
//!
//! MagPipePhysical.fmu (a description whose flow input is `U`, in m/s) runs the same scenes in its
//! own units: the field Ba = 10 / P_per_Ba and the flow U = U_per_v v(t) from its calculated
//! parameters `P_per_Ba` and `U_per_v` (read after instantiation), and `critical_velocity` printed
//! as `critical_flow_speed / U_per_v`, so that its trace is read as MagPipe's.
//!
//! Output: comment lines starting with `#` (the platform, the library's fmi2GetVersion and
//! fmi2GetTypesPlatform, the scene and `critical_velocity` at t = 0), then one line per
//! communication point, `time zeta1 eta1`, each number in Rust's shortest round-trip form (so two
//! traces can be compared bit for bit). Exit code 0 only if every call returned fmi2OK or
//! fmi2Warning.
//!
//! The driver is cross-built for every platform of the distribution FMU (`cargo xtask dist`) and
//! run there natively, under wine and under qemu-user; it needs nothing of magpipe but the file
//! layout and the FMI 2.0 C API, declared below.

use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

type Component = *mut c_void;
type Status = c_int;
type Vr = c_uint;

const OK: Status = 0;
const WARNING: Status = 1;
const CO_SIMULATION: c_int = 1;
const FALSE: c_int = 0;
const TRUE: c_int = 1;

/// The FMI 2.0 logger, declared with its fixed arguments and one `char*`: MagPipe calls it with
/// the format "%s" and one string, and on x86-64 (System V and Windows) and AArch64 Linux a
/// variadic argument is passed where the same argument of a non-variadic function goes.
type Logger = unsafe extern "C" fn(*mut c_void, *const c_char, Status, *const c_char, *const c_char, *const c_char);

#[repr(C)]
struct Callbacks {
    logger: Option<Logger>,
    allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    step_finished: Option<unsafe extern "C" fn(*mut c_void, Status)>,
    component_environment: *mut c_void,
}

extern "C" {
    fn calloc(n: usize, size: usize) -> *mut c_void;
    fn free(p: *mut c_void);
}

unsafe extern "C" fn logger(
    _env: *mut c_void,
    name: *const c_char,
    status: Status,
    category: *const c_char,
    format: *const c_char,
    arg: *const c_char,
) {
    let text = |p: *const c_char| if p.is_null() { String::new() } else { unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned() };
    let format = text(format);
    let message = if format == "%s" { text(arg) } else { format };
    eprintln!("fmu-driver: log [{}] status {status} {}: {message}", text(name), text(category));
}

unsafe extern "C" fn allocate(n: usize, size: usize) -> *mut c_void {
    unsafe { calloc(n, size) }
}

unsafe extern "C" fn release(p: *mut c_void) {
    unsafe { free(p) }
}

type Instantiate = unsafe extern "C" fn(*const c_char, c_int, *const c_char, *const c_char, *const Callbacks, c_int, c_int) -> Component;
type Setup = unsafe extern "C" fn(Component, c_int, f64, f64, c_int, f64) -> Status;
type Call = unsafe extern "C" fn(Component) -> Status;
type SetReal = unsafe extern "C" fn(Component, *const Vr, usize, *const f64) -> Status;
type SetInteger = unsafe extern "C" fn(Component, *const Vr, usize, *const c_int) -> Status;
type GetReal = unsafe extern "C" fn(Component, *const Vr, usize, *mut f64) -> Status;
type DoStep = unsafe extern "C" fn(Component, f64, f64, c_int) -> Status;
type FreeInstance = unsafe extern "C" fn(Component);
type GetString = unsafe extern "C" fn() -> *const c_char;

/// What the driver needs of the model description.
#[derive(Debug)]
struct Description {
    guid: String,
    variables: Vec<(String, Vr, Option<String>)>,
}

impl Description {
    /// A minimal reader of modelDescription.xml: the `guid` of the root element, then for every
    /// ScalarVariable its `name`, `valueReference` and the `start` of its type element.
    fn parse(xml: &str) -> Result<Self, String> {
        let attr = |tag: &str, key: &str| -> Option<String> {
            let at = tag.find(&format!(" {key}=\""))? + key.len() + 3;
            let end = tag[at..].find('"')?;
            Some(tag[at..at + end].to_string())
        };
        // The end of the tag that starts at `s`: the first '>' outside a quoted attribute value
        // (a value may hold a raw '>').
        let tag_end = |s: &str| -> Option<usize> {
            let mut quoted = false;
            s.char_indices()
                .find(|&(_, ch)| {
                    quoted ^= ch == '"';
                    ch == '>' && !quoted
                })
                .map(|(i, _)| i)
        };
        let root = xml.find("<fmiModelDescription").ok_or("no <fmiModelDescription>")?;
        let root_tag = &xml[root..root + tag_end(&xml[root..]).ok_or("unterminated root tag")?];
        let guid = attr(root_tag, "guid").ok_or("no guid")?;
        let mut variables = Vec::new();
        let mut rest = xml;
        while let Some(at) = rest.find("<ScalarVariable") {
            rest = &rest[at..];
            let open_end = tag_end(rest).ok_or("unterminated ScalarVariable")?;
            let open = &rest[..open_end];
            let body =
                if open.ends_with('/') { "" } else { &rest[open_end..rest.find("</ScalarVariable>").ok_or("no </ScalarVariable>")?] };
            let name = attr(open, "name").ok_or("ScalarVariable without name")?;
            let vr = attr(open, "valueReference").ok_or("ScalarVariable without valueReference")?;
            let vr = vr.parse().map_err(|e| format!("valueReference {vr}: {e}"))?;
            variables.push((name, vr, attr(body, "start")));
            rest = &rest[open_end..];
        }
        Ok(Description { guid, variables })
    }

    fn vr(&self, name: &str) -> Result<Vr, String> {
        self.variables.iter().find(|v| v.0 == name).map(|v| v.1).ok_or(format!("no variable {name} in the model description"))
    }

    fn start(&self, name: &str) -> Result<f64, String> {
        let v = self.variables.iter().find(|v| v.0 == name).ok_or(format!("no variable {name}"))?;
        let s = v.2.as_deref().ok_or(format!("{name} has no start value"))?;
        s.parse().map_err(|e| format!("start of {name} = {s}: {e}"))
    }
}

/// `file:///...` of a directory, as fmi2Instantiate's resourceLocation.
fn file_uri(dir: &Path) -> String {
    let s = dir.to_string_lossy().replace('\\', "/");
    if s.starts_with('/') {
        format!("file://{s}")
    } else {
        format!("file:///{s}")
    }
}

fn check(what: &str, status: Status) -> Result<(), String> {
    if status == OK || status == WARNING {
        Ok(())
    } else {
        Err(format!("{what} returned status {status}"))
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Scene {
    Ramp,
    Flutter,
}

struct Args {
    dir: PathBuf,
    library: PathBuf,
    scene: Scene,
    stop: f64,
    step: f64,
}

fn parse_args() -> Result<Args, String> {
    let usage =
        "usage: fmu-driver UNPACKED_FMU_DIR LIBRARY [--scene ramp|flutter] [--stop SECONDS (60 ramp, 30 flutter)] [--step SECONDS (0.01)]";
    let mut positional = Vec::new();
    let (mut scene, mut stop, mut step) = (Scene::Ramp, None, 0.01);
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut number = |flag: &str| -> Result<f64, String> {
            let v = args.next().ok_or(format!("{flag} needs a value"))?;
            v.parse().map_err(|e| format!("{flag} {v}: {e}"))
        };
        match a.as_str() {
            "--stop" => stop = Some(number("--stop")?),
            "--scene" => {
                scene = match args.next().as_deref() {
                    Some("ramp") => Scene::Ramp,
                    Some("flutter") => Scene::Flutter,
                    other => return Err(format!("--scene {other:?}: ramp or flutter\n{usage}")),
                }
            }
            "--step" => step = number("--step")?,
            _ if a.starts_with("--") => return Err(format!("unknown option {a}\n{usage}")),
            _ => positional.push(PathBuf::from(a)),
        }
    }
    let stop = stop.unwrap_or(if scene == Scene::Ramp { 60.0 } else { 30.0 });
    match <[PathBuf; 2]>::try_from(positional) {
        Ok([dir, library]) if stop > 0.0 && step > 0.0 => Ok(Args { dir, library, scene, stop, step }),
        _ => Err(usage.into()),
    }
}

fn run(args: &Args) -> Result<(), String> {
    let xml_path = args.dir.join("modelDescription.xml");
    let xml = std::fs::read_to_string(&xml_path).map_err(|e| format!("cannot read {}: {e}", xml_path.display()))?;
    let md = Description::parse(&xml)?;
    // MagPipePhysical: the flow speed U in m/s, the critical flow speed in m/s.
    let physical = md.vr("U").is_ok();
    let (flow_name, critical_name) = if physical { ("U", "critical_flow_speed") } else { ("v", "critical_velocity") };
    let (v, ba, alpha, initial_state) = (md.vr(flow_name)?, md.vr("Ba")?, md.vr("alpha")?, md.vr("initial_state")?);
    let (perturbation, critical_velocity) = (md.vr("initial_perturbation")?, md.vr(critical_name)?);
    // v at time t, and initial_perturbation.
    let (flow, q1): (Box<dyn Fn(f64) -> f64>, f64) = match args.scene {
        Scene::Ramp => {
            let stop = args.stop;
            (Box::new(move |t| 10.0 * t / stop), 0.0)
        }
        Scene::Flutter => (Box::new(|_| 10.0), 1e-3),
    };
    let tip = [md.vr("zeta1")?, md.vr("eta1")?];
    let p_field = 10.0;

    // SAFETY: loading the FMU's library runs no initialiser of ours; the symbols are typed as the
    // FMI 2.0 standard declares them.
    let lib = unsafe { libloading::Library::new(&args.library) }.map_err(|e| format!("cannot load {}: {e}", args.library.display()))?;
    macro_rules! sym {
        ($name:literal, $ty:ty) => {
            *unsafe { lib.get::<$ty>(concat!($name, "\0").as_bytes()) }.map_err(|e| format!("{}: {e}", $name))?
        };
    }
    let get_version = sym!("fmi2GetVersion", GetString);
    let get_types_platform = sym!("fmi2GetTypesPlatform", GetString);
    let instantiate = sym!("fmi2Instantiate", Instantiate);
    let setup = sym!("fmi2SetupExperiment", Setup);
    let enter_init = sym!("fmi2EnterInitializationMode", Call);
    let exit_init = sym!("fmi2ExitInitializationMode", Call);
    let set_real = sym!("fmi2SetReal", SetReal);
    let set_integer = sym!("fmi2SetInteger", SetInteger);
    let get_real = sym!("fmi2GetReal", GetReal);
    let do_step = sym!("fmi2DoStep", DoStep);
    let terminate = sym!("fmi2Terminate", Call);
    let free_instance = sym!("fmi2FreeInstance", FreeInstance);

    let text =
        |p: *const c_char| if p.is_null() { "(null)".to_string() } else { unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned() };
    println!("# fmu-driver on {}-{}: {}", std::env::consts::ARCH, std::env::consts::OS, args.library.display());
    println!("# fmi2GetVersion {}, fmi2GetTypesPlatform {}", text(unsafe { get_version() }), text(unsafe { get_types_platform() }));
    match args.scene {
        Scene::Ramp => {
            println!("# scene ramp: P = {p_field}, alpha = pi/3, initial_state = 1, v = 10 t / {}, step {}", args.stop, args.step)
        }
        Scene::Flutter => println!(
            "# scene flutter: P = {p_field}, alpha = pi/3, initial_state = 1, initial_perturbation = {q1}, v = 10, stop {}, step {}",
            args.stop, args.step
        ),
    }

    let callbacks = Callbacks {
        logger: Some(logger),
        allocate_memory: Some(allocate),
        free_memory: Some(release),
        step_finished: None,
        component_environment: std::ptr::null_mut(),
    };
    let cstr = |s: &str| CString::new(s).map_err(|e| format!("{s:?}: {e}"));
    let (name, guid, resources) = (cstr("magpipe")?, cstr(&md.guid)?, cstr(&file_uri(&args.dir.join("resources")))?);
    let c = unsafe { instantiate(name.as_ptr(), CO_SIMULATION, guid.as_ptr(), resources.as_ptr(), &callbacks, FALSE, FALSE) };
    if c.is_null() {
        return Err("fmi2Instantiate returned NULL".into());
    }
    let result = (|| {
        // The scales: MagPipe's P_per_Ba is a parameter with a start value, MagPipePhysical's
        // P_per_Ba and U_per_v are calculated parameters of its default pipe.
        let (p_per_ba, u_per_v) = if physical {
            let (vrs, mut out) = ([md.vr("P_per_Ba")?, md.vr("U_per_v")?], [0.0; 2]);
            check("fmi2GetReal(P_per_Ba, U_per_v)", unsafe { get_real(c, vrs.as_ptr(), 2, out.as_mut_ptr()) })?;
            println!("# MagPipePhysical: P_per_Ba {:e} per tesla, U_per_v {:e} m/s", out[0], out[1]);
            (out[0], out[1])
        } else {
            (md.start("P_per_Ba")?, 1.0)
        };
        let field = [p_field / p_per_ba, std::f64::consts::FRAC_PI_3];
        let flow = |t: f64| flow(t) * u_per_v;
        check("fmi2SetupExperiment", unsafe { setup(c, FALSE, 0.0, 0.0, TRUE, args.stop) })?;
        check("fmi2SetInteger(initial_state)", unsafe { set_integer(c, &initial_state, 1, &1) })?;
        let starts = [field[0], field[1], flow(0.0), q1];
        check(&format!("fmi2SetReal(Ba, alpha, {flow_name}, initial_perturbation)"), unsafe {
            set_real(c, [ba, alpha, v, perturbation].as_ptr(), 4, starts.as_ptr())
        })?;
        check("fmi2EnterInitializationMode", unsafe { enter_init(c) })?;
        check("fmi2ExitInitializationMode", unsafe { exit_init(c) })?;
        let mut vcr = 0.0;
        check(&format!("fmi2GetReal({critical_name})"), unsafe { get_real(c, &critical_velocity, 1, &mut vcr) })?;
        if physical {
            println!("# critical_flow_speed {vcr:e} m/s");
        }
        println!("# critical_velocity {:e}", vcr / u_per_v);
        println!("# time zeta1 eta1");
        let steps = (args.stop / args.step).round() as usize;
        let mut out = [0.0; 2];
        for k in 0..=steps {
            let t = k as f64 * args.step;
            check("fmi2GetReal(zeta1, eta1)", unsafe { get_real(c, tip.as_ptr(), 2, out.as_mut_ptr()) })?;
            println!("{t:e} {:e} {:e}", out[0], out[1]);
            if k == steps {
                break;
            }
            check(&format!("fmi2SetReal({flow_name})"), unsafe { set_real(c, &v, 1, &flow(t)) })?;
            check(&format!("fmi2DoStep at t = {t}"), unsafe { do_step(c, t, args.step, TRUE) })?;
        }
        check("fmi2Terminate", unsafe { terminate(c) })
    })();
    unsafe { free_instance(c) };
    result
}

fn main() -> ExitCode {
    let started = std::time::Instant::now();
    match parse_args().and_then(|a| run(&a)) {
        Ok(()) => {
            eprintln!("fmu-driver: done in {:.2} s", started.elapsed().as_secs_f64());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("fmu-driver: {e}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_guid_value_references_and_starts() {
        let xml = r#"<?xml version="1.0"?>
<fmiModelDescription fmiVersion="2.0" modelName="M" guid="{abc}" description="a &quot;b&quot;">
  <ModelVariables>
    <ScalarVariable name="v" valueReference="0" causality="input" description="x > y">
      <Real start="0" unit="1"/>
    </ScalarVariable>
    <ScalarVariable name="P_per_Ba" valueReference="13" causality="parameter">
      <Real start="241.358611401" unit="1/T"/>
    </ScalarVariable>
    <ScalarVariable name="eta1" valueReference="101" causality="output">
      <Real/>
    </ScalarVariable>
  </ModelVariables>
</fmiModelDescription>"#;
        let md = Description::parse(xml).unwrap();
        assert_eq!(md.guid, "{abc}");
        assert_eq!((md.vr("v").unwrap(), md.vr("P_per_Ba").unwrap(), md.vr("eta1").unwrap()), (0, 13, 101));
        assert_eq!(md.start("P_per_Ba").unwrap(), 241.358611401);
        assert!(md.start("eta1").is_err() && md.vr("nope").is_err());
    }

    /// The rows of MagPipePhysical's description the driver reads: its flow input U, the
    /// calculated P_per_Ba and U_per_v without start values (read after instantiation).
    #[test]
    fn reads_the_physical_description() {
        let xml = r#"<fmiModelDescription fmiVersion="2.0" guid="{p}">
  <ModelVariables>
    <ScalarVariable name="U" valueReference="3" causality="input"><Real start="0" unit="m/s"/></ScalarVariable>
    <ScalarVariable name="v" valueReference="0" causality="output"><Real unit="1"/></ScalarVariable>
    <ScalarVariable name="P_per_Ba" valueReference="13" causality="calculatedParameter"><Real unit="1/T"/></ScalarVariable>
    <ScalarVariable name="U_per_v" valueReference="510" causality="calculatedParameter"><Real unit="m/s"/></ScalarVariable>
  </ModelVariables>
</fmiModelDescription>"#;
        let md = Description::parse(xml).unwrap();
        assert_eq!((md.vr("U").unwrap(), md.vr("v").unwrap(), md.vr("U_per_v").unwrap()), (3, 0, 510));
        assert!(md.start("P_per_Ba").is_err(), "read after instantiation instead");
    }

    #[test]
    fn resource_uris() {
        assert_eq!(file_uri(Path::new("/tmp/x/resources")), "file:///tmp/x/resources");
        assert_eq!(file_uri(Path::new("Z:\\tmp\\x")), "file:///Z:/tmp/x");
    }
}
