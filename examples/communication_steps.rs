//! The cost of a system simulation against its communication step, measured on the FMI 2.0
//! functions themselves (the symbols an importer loads, called in-process through the rlib):
//! 20 tau at communication steps h = 0.5, 0.05, 0.005 and 0.001 tau, for N = 3, 6 and 10, at the
//! FMU's defaults (solver auto, tolerance 1e-6), in three scenes:
//!
//! - `constant`: the limit cycle's onset, v = 10, P = 10, alpha = pi/3 from the straight pipe
//!   (initial_perturbation 1e-3), inputs constant;
//! - `staircase`: a slow field sweep below v_cr, v = 3, P = 10, alpha from 0 to pi/3 over the
//!   20 tau, from the equilibrium, alpha set at each communication point (zero-order hold);
//! - `ramps`: the same sweep given with its derivative (fmi2SetRealInputDerivatives, order 1):
//!   alpha ramps inside every step, no jumps.
//!
//! Each run's accuracy: the largest |eta1 - eta1_ref| at the common points (every 0.5 tau), the
//! reference being the same scene at tolerance 1e-10 driven by ramps at h = 0.5 tau (for
//! `staircase` this includes the hold's own error, which is not the integrator's). Time is the
//! thread's CPU time, the best of 3 runs (1 run above 2 s), and each as a ratio to the h = 0.5
//! run of the same scene and N, measured in this process.
//!
//! `cargo run --release --example communication_steps -- [--json out/communication_steps.json]`
//! `COMMUNICATION_STEPS_ONLY=scene,N,h` runs that case once (for `valgrind --tool=callgrind`).

use std::f64::consts::FRAC_PI_3;
use std::ffi::CString;
use std::fmt::Write as _;
use std::ptr;

use magpipe::fmi2::ffi::*;
use magpipe::fmi2::*;
use magpipe::fmu::variables::{start, vr, GUID};

const STEPS: [f64; 4] = [0.5, 0.05, 0.005, 0.001];
const MODES: [i32; 3] = [3, 6, 10];
const SPAN: f64 = 20.0;
const SAMPLE: f64 = 0.5;

#[derive(Clone, Copy, PartialEq)]
enum Scene {
    Constant,
    Staircase,
    Ramps,
}

impl Scene {
    const ALL: [Scene; 3] = [Scene::Constant, Scene::Staircase, Scene::Ramps];
    fn name(self) -> &'static str {
        match self {
            Scene::Constant => "constant",
            Scene::Staircase => "staircase",
            Scene::Ramps => "ramps",
        }
    }
}

/// CPU time of this thread (s).
fn cpu_now() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid timespec to fill.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

fn check(status: fmi2Status, what: &str) {
    assert!(status == fmi2Status_fmi2OK || status == fmi2Status_fmi2Warning, "{what}: status {status}");
}

/// One co-simulation run: eta1 at the sample points and the CPU time of the stepping loop.
fn run(scene: Scene, modes: i32, h_tau: f64, tolerance: f64) -> (Vec<f64>, f64) {
    let name = CString::new("bench").unwrap();
    let guid = CString::new(GUID).unwrap();
    // SAFETY: valid strings; NULL callbacks and resource location are allowed by this FMU.
    let c = unsafe { fmi2Instantiate(name.as_ptr(), fmi2Type_fmi2CoSimulation, guid.as_ptr(), ptr::null(), ptr::null(), 0, 0) };
    assert!(!c.is_null());
    let t0 = start::T0;
    let ba = 10.0 / start::P_PER_BA;
    let (v, alpha0, rate) = match scene {
        Scene::Constant => (10.0, FRAC_PI_3, 0.0),
        Scene::Staircase | Scene::Ramps => (3.0, 0.0, FRAC_PI_3 / SPAN),
    };
    let (initial_state, perturbation) = if scene == Scene::Constant { (0, 1e-3) } else { (1, 0.0) };
    let h = h_tau * t0;
    let steps = (SPAN / h_tau).round() as usize;
    let every = (SAMPLE / h_tau).round() as usize;
    let mut eta = Vec::with_capacity(steps / every);
    // SAFETY: a live instance; arrays of the lengths passed.
    unsafe {
        check(
            fmi2SetReal(
                c,
                [vr::V, vr::BA, vr::ALPHA, vr::TOLERANCE, vr::INITIAL_PERTURBATION].as_ptr(),
                5,
                [v, ba, alpha0, tolerance, perturbation].as_ptr(),
            ),
            "set",
        );
        check(fmi2SetInteger(c, [vr::N, vr::INITIAL_STATE].as_ptr(), 2, [modes, initial_state].as_ptr()), "set N");
        check(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), "setup");
        check(fmi2EnterInitializationMode(c), "enter");
        check(fmi2ExitInitializationMode(c), "exit");
    }
    let mut out = [0.0];
    let cpu = cpu_now();
    for k in 0..steps {
        let t = k as f64 * h;
        // SAFETY: as above.
        unsafe {
            match scene {
                Scene::Constant => {}
                // The sweep's value at the step's start, held over the step.
                Scene::Staircase => check(fmi2SetReal(c, &vr::ALPHA, 1, &(rate * (k as f64 * h_tau))), "alpha"),
                // Its derivative: alpha already is at its ramp's value (the end of the last one).
                Scene::Ramps => check(fmi2SetRealInputDerivatives(c, &vr::ALPHA, 1, &1, &(rate / t0)), "dalpha/dt"),
            }
            check(fmi2DoStep(c, t, h, 1), "step");
            check(fmi2GetReal(c, &vr::ETA1, 1, out.as_mut_ptr()), "eta1");
        }
        if (k + 1) % every == 0 {
            eta.push(out[0]);
        }
    }
    let cpu = cpu_now() - cpu;
    // SAFETY: the instance is not used afterwards.
    unsafe {
        fmi2Terminate(c);
        fmi2FreeInstance(c);
    }
    (eta, cpu)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()))
}

fn parse_only(s: &str) -> Option<(Scene, i32, f64)> {
    let mut it = s.split(',');
    let name = it.next()?;
    let scene = Scene::ALL.into_iter().find(|x| x.name() == name)?;
    Some((scene, it.next()?.parse().ok()?, it.next()?.parse().ok()?))
}

fn main() {
    if let Ok(only) = std::env::var("COMMUNICATION_STEPS_ONLY") {
        let (scene, n, h) = parse_only(&only).expect("COMMUNICATION_STEPS_ONLY=scene,N,h");
        let (_, cpu) = run(scene, n, h, start::TOLERANCE);
        println!("{} N = {n} h = {h} tau: {:.1} ms", scene.name(), cpu * 1e3);
        return;
    }
    let args: Vec<String> = std::env::args().skip(1).collect();
    let json_path = args.iter().position(|a| a == "--json").and_then(|i| args.get(i + 1)).cloned();
    let mut json = String::from("[\n");
    println!("Cost of 20 tau against the communication step h, on the FMI 2.0 functions (tolerance {}, solver auto)", start::TOLERANCE);
    println!("| scene | N | h (tau) | steps | CPU (ms) | per step (us) | vs h = 0.5 | max error eta1 |");
    println!("|---|---|---|---|---|---|---|---|");
    for scene in Scene::ALL {
        for n in MODES {
            let reference = run(if scene == Scene::Constant { scene } else { Scene::Ramps }, n, SAMPLE, 1e-10).0;
            let mut coarse = f64::NAN;
            for h in STEPS {
                let (eta, first) = run(scene, n, h, start::TOLERANCE);
                let repeats = if first > 2.0 { 0 } else { 2 };
                let cpu = (0..repeats).map(|_| run(scene, n, h, start::TOLERANCE).1).fold(first, f64::min);
                if h == STEPS[0] {
                    coarse = cpu;
                }
                let steps = (SPAN / h).round();
                let err = max_diff(&eta, &reference);
                println!(
                    "| {} | {n} | {h} | {steps} | {:.1} | {:.1} | {:.2} | {err:.1e} |",
                    scene.name(),
                    cpu * 1e3,
                    cpu / steps * 1e6,
                    cpu / coarse
                );
                let _ = writeln!(
                    json,
                    "  {{\"scene\": \"{}\", \"N\": {n}, \"h\": {h}, \"cpu\": {cpu:.6e}, \"ratio\": {:.4}, \"error\": {err:.3e}}},",
                    scene.name(),
                    cpu / coarse
                );
            }
        }
    }
    if let Some(path) = json_path {
        let json = format!("{}\n]\n", json.trim_end().trim_end_matches(','));
        if let Some(dir) = std::path::Path::new(&path).parent() {
            std::fs::create_dir_all(dir).unwrap();
        }
        std::fs::write(&path, json).unwrap();
        println!("wrote {path}");
    }
}
