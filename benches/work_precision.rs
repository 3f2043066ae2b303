//! Work-precision benchmark of the integrators on the pipe scenes of docs/integrators.md, through
//! `magpipe::simulation::Simulation` (the code path of the FMU).
//!
//! Scenes (P = 10, alpha = pi/3, S = 1, from the straight pipe at rest, sampled every 0.5 tau):
//! (a) static deflection below v_cr, v = 5, N = 3, 50 tau; (b) limit cycle v = 10, N = 3,
//! 100 tau; (c) the same at N = 12 (stiff); (d) v ramping 0 -> 10 through v_cr over 100 tau.
//! Error: max over samples of |eta1 - eta1_ref| / (range of eta1_ref); the reference is DOP853
//! at rtol 1e-13, checked against Radau IIA at rtol 1e-12 (their disagreement is printed). In
//! scene (d) only the samples before v passes v_cr count: after the Hopf point the flutter grows
//! from a perturbation of round-off size (slow passage, delayed onset), so no double-precision
//! trace converges there (the two references differ by O(1) of the range; printed).
//! CPU time is this thread's CPU clock (best of a few repeats for the cheap runs).
//!
//! Run: `cargo bench --bench work_precision [-- --quick] [-- --scenes abcdfe] [-- --no-scipy]`
//! (scenes a-d; f = model-fidelity axis, e = energy drift; default all).
//! Writes target/bench/work_precision.csv, fidelity.csv, energy.csv, reference_b.csv; runs
//! examples/scipy_reference.py with .venv/bin/python when present (target/bench/scipy.csv);
//! then examples/plot_work_precision.py draws docs/work_precision*.png.

use std::fmt::Write as _;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::Command;

use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};
use magpipe::simulation::{SimConfig, Simulation, DEFAULT_METHOD};
use magpipe::solver::{Method, Stats};

const ALPHA: f64 = std::f64::consts::FRAC_PI_3;
const DT: f64 = 0.5;

#[derive(Clone, Copy, Debug)]
struct Scene {
    name: char,
    v: f64,
    v_rate: f64,
    modes: usize,
    t_end: f64,
}

const SCENES: [Scene; 4] = [
    Scene { name: 'a', v: 5.0, v_rate: 0.0, modes: 3, t_end: 50.0 },
    Scene { name: 'b', v: 10.0, v_rate: 0.0, modes: 3, t_end: 100.0 },
    Scene { name: 'c', v: 10.0, v_rate: 0.0, modes: 12, t_end: 100.0 },
    Scene { name: 'd', v: 0.0, v_rate: 0.1, modes: 3, t_end: 100.0 },
];

fn thread_cpu() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes into the timespec we own.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// Outcome of one run: eta1 samples (t = DT, 2 DT, ...), work, CPU seconds, or an error.
struct Run {
    eta: Vec<f64>,
    stats: Stats,
    cpu: f64,
    error: Option<String>,
    stiff: bool,
}

fn simulate(scene: &Scene, disc: Discretisation, fidelity: Fidelity, params: Params, method: Method) -> Run {
    let cfg = SimConfig { params, disc, fidelity, method, ..SimConfig::default() };
    let mut sim = Simulation::new(cfg).expect("valid configuration");
    sim.set_loads(scene.v, 10.0, ALPHA, false).unwrap();
    sim.set_flow_rate(scene.v_rate).unwrap();
    let samples = (scene.t_end / DT).round() as usize;
    let mut eta = Vec::with_capacity(samples);
    let mut stats = Stats::default();
    let mut error = None;
    let t0 = thread_cpu();
    for _ in 0..samples {
        match sim.advance(DT) {
            Ok(s) => stats += &s,
            Err(e) => {
                error = Some(e.to_string());
                break;
            }
        }
        eta.push(sim.tip().unwrap().eta1);
    }
    let cpu = thread_cpu() - t0;
    Run { eta, stats, cpu, error, stiff: sim.state().integrator.stiff }
}

/// Best CPU time of up to `reps` repeats (repeats only while a run is cheap).
fn timed(scene: &Scene, disc: Discretisation, fidelity: Fidelity, params: Params, method: Method) -> Run {
    let mut best = simulate(scene, disc, fidelity, params, method);
    let mut reps = 1;
    while best.cpu < 0.2 && reps < 5 {
        let r = simulate(scene, disc, fidelity, params, method);
        if r.cpu < best.cpu {
            best.cpu = r.cpu;
        }
        reps += 1;
    }
    best
}

fn range(x: &[f64]) -> f64 {
    x.iter().cloned().fold(f64::MIN, f64::max) - x.iter().cloned().fold(f64::MAX, f64::min)
}

/// |range of eta1 over the second half - the reference's| (absolute, eta1 is dimensionless).
fn range_error(eta: &[f64], reference: &[f64]) -> f64 {
    if eta.len() < reference.len() {
        return f64::INFINITY;
    }
    let h = reference.len() / 2;
    (range(&eta[h..]) - range(&reference[h..])).abs()
}

fn rel_error(eta: &[f64], reference: &[f64]) -> f64 {
    if eta.len() < reference.len() {
        return f64::INFINITY;
    }
    let r = range(reference).max(1e-300);
    eta.iter().zip(reference).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / r
}

fn tol_method(name: &str, tol: f64) -> Method {
    let (rtol, atol) = (tol, tol * 1e-2);
    match name {
        "rk4" => Method::Rk4 { step: tol },
        "dopri5" => Method::Dopri5 { rtol, atol },
        "dop853" => Method::Dop853 { rtol, atol },
        "radau5" => Method::Radau5 { rtol, atol },
        "auto" => Method::Auto { rtol, atol },
        _ => unreachable!(),
    }
}

/// CPU time at error `target`, interpolated log-log between the two runs that bracket it
/// (the cheapest run at or below target if no bracket).
fn cost_at(points: &[(f64, f64)], target: f64) -> Option<f64> {
    let mut pts: Vec<(f64, f64)> = points.iter().cloned().filter(|p| p.0.is_finite() && p.0 > 0.0).collect();
    pts.sort_by(|a, b| b.0.partial_cmp(&a.0).unwrap());
    for w in pts.windows(2) {
        let ((e1, c1), (e2, c2)) = (w[0], w[1]);
        if e1 >= target && e2 <= target {
            let s = (target.ln() - e1.ln()) / (e2.ln() - e1.ln());
            return Some((c1.ln() + s * (c2.ln() - c1.ln())).exp());
        }
    }
    pts.iter().filter(|p| p.0 <= target).map(|p| p.1).fold(None, |m: Option<f64>, c| Some(m.map_or(c, |x| x.min(c))))
}

struct Args {
    quick: bool,
    scenes: String,
    scipy: bool,
    plots: bool,
    all: bool,
}

fn parse_args() -> Args {
    let mut a = Args { quick: false, scenes: "abcdfe".into(), scipy: true, plots: true, all: true };
    let argv: Vec<String> = std::env::args().skip(1).collect();
    let mut i = 0;
    while i < argv.len() {
        match argv[i].as_str() {
            "--quick" => a.quick = true,
            "--no-scipy" => a.scipy = false,
            "--no-plots" => a.plots = false,
            "--scenes" => {
                i += 1;
                a.scenes = argv.get(i).cloned().unwrap_or_default();
                a.all = false;
            }
            _ => {} // cargo passes --bench
        }
        i += 1;
    }
    a
}

fn main() {
    let args = parse_args();
    let out = PathBuf::from("target/bench");
    fs::create_dir_all(&out).unwrap();
    let disc3 = Discretisation::for_modes(3);
    let mut csv =
        String::from("scene,method,setting,error,range_error,cpu_s,rhs_calls,accepted,rejected,jacobians,factorizations,switched,status\n");
    let mut default_cpu: Vec<(char, f64)> = vec![];
    let mut summary = String::new();
    let mut ratios = String::new();
    println!("default method: {DEFAULT_METHOD:?}");
    for scene in SCENES.iter().filter(|s| args.scenes.contains(s.name)) {
        let disc = Discretisation::for_modes(scene.modes);
        let params = Params::PAPER;
        println!("\n== scene ({}) v = {} dv/dtau = {} N = {} over {} tau", scene.name, scene.v, scene.v_rate, scene.modes, scene.t_end);
        // At N = 12 the explicit reference is limited by stability and, at rtol 1e-13, by
        // round-off in the error estimate of the resting fast modes (measured: > 10 min); there
        // DOP853 runs at rtol 1e-10.
        let explicit_ref =
            if scene.modes >= 12 { Method::Dop853 { rtol: 1e-10, atol: 1e-12 } } else { Method::Dop853 { rtol: 1e-13, atol: 1e-15 } };
        let r1 = simulate(scene, disc, Fidelity::Exact, params, explicit_ref);
        let r2 = simulate(scene, disc, Fidelity::Exact, params, Method::Radau5 { rtol: 1e-12, atol: 1e-14 });
        assert!(r1.error.is_none() && r2.error.is_none(), "reference failed: {:?} {:?}", r1.error, r2.error);
        // Scene (d): score only the samples with v < v_cr (see the module comment).
        let scored = if scene.v_rate > 0.0 {
            let cv = Model::new(params, disc, Fidelity::Exact)
                .unwrap()
                .critical_velocity(10.0, ALPHA, Default::default())
                .expect("v_cr of scene (d)");
            let v_cr = cv.v_cr.expect("scene (d) passes a v_cr");
            let k = ((v_cr - scene.v) / scene.v_rate / DT).floor() as usize;
            let h = r1.eta.len() / 2;
            println!(
                "scene (d): v_cr = {v_cr:.4} reached at tau = {:.2}: scored samples 1..{k}; after onset the references differ by {:.2e} \
                 of the range pointwise and by {:.2e} in the range of the last half",
                (v_cr - scene.v) / scene.v_rate,
                rel_error(&r2.eta, &r1.eta),
                range_error(&r2.eta[h..], &r1.eta[h..])
            );
            k
        } else {
            r1.eta.len()
        };
        let reference = r1.eta[..scored].to_vec();
        // The range column: eta1 range over the second half of the whole run (after onset in d).
        let full_reference = r1.eta.clone();
        let disagreement = rel_error(&r2.eta[..scored], &reference);
        println!(
            "reference: {:?} ({:.2} s, {} rhs) vs Radau5 rtol 1e-12 ({:.2} s, {} rhs): disagreement {disagreement:.2e} of the eta1 range {:.4}",
            explicit_ref,
            r1.cpu,
            r1.stats.rhs_calls,
            r2.cpu,
            r2.stats.rhs_calls,
            range(&reference)
        );
        let _ = writeln!(summary, "scene {}: reference disagreement {disagreement:.2e}, eta1 range {:.4}", scene.name, range(&reference));
        if scene.name == 'b' {
            let mut s = String::from("tau,eta1\n");
            for (k, e) in reference.iter().enumerate() {
                let _ = writeln!(s, "{},{:.17e}", (k + 1) as f64 * DT, e);
            }
            fs::write(out.join("reference_b.csv"), s).unwrap();
        }
        let stiff = scene.modes >= 12;
        let tols: Vec<f64> = if args.quick { vec![1e-3, 1e-5, 1e-7, 1e-9] } else { vec![1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10] };
        let steps: Vec<f64> =
            if stiff { vec![2.5e-4, 1.25e-4] } else { vec![0.04, 0.02, 0.01, 0.005, 0.0025, 0.00125, 0.000625, 0.0003125] };
        let mut per_method: Vec<(&str, Vec<(f64, f64)>)> = vec![];
        for name in ["rk4", "dopri5", "dop853", "radau5", "auto"] {
            let settings: Vec<f64> = match (name, stiff) {
                ("rk4", _) => steps.clone(),
                ("dopri5", true) | ("dop853", true) => vec![1e-6],
                ("dop853", false) => {
                    let mut t = tols.clone();
                    t.extend([1e-11, 1e-12]);
                    t
                }
                _ => tols.clone(),
            };
            let mut pts = vec![];
            for &setting in &settings {
                let m = tol_method(name, setting);
                let r = timed(scene, disc, Fidelity::Exact, params, m);
                let err = if r.error.is_some() { f64::INFINITY } else { rel_error(&r.eta, &reference) };
                let rerr = range_error(&r.eta, &full_reference);
                let status = r.error.clone().unwrap_or_else(|| "ok".into()).replace(',', ";");
                println!(
                    "  {name:7} {setting:9.2e}  err {err:9.2e}  range err {rerr:9.2e}  cpu {:8.4} s  rhs {:9}  steps {:8} rej {:6} jac {:5} lu {:6}{}  {}",
                    r.cpu,
                    r.stats.rhs_calls,
                    r.stats.accepted,
                    r.stats.rejected,
                    r.stats.jacobians,
                    r.stats.factorizations,
                    if r.stiff { " [switched to radau5]" } else { "" },
                    if r.error.is_some() { status.as_str() } else { "" }
                );
                let _ = writeln!(
                    csv,
                    "{},{name},{setting:e},{err:e},{rerr:e},{:e},{},{},{},{},{},{},{status}",
                    scene.name,
                    r.cpu,
                    r.stats.rhs_calls,
                    r.stats.accepted,
                    r.stats.rejected,
                    r.stats.jacobians,
                    r.stats.factorizations,
                    r.stiff
                );
                pts.push((err, r.cpu));
            }
            per_method.push((name, pts));
        }
        // Equal-accuracy costs.
        for target in [1e-3, 1e-6] {
            let mut line = format!("scene {} CPU at error {target:.0e}:", scene.name);
            for (name, pts) in &per_method {
                match cost_at(pts, target) {
                    Some(c) => line += &format!(" {name} {c:.4} s;"),
                    None => line += &format!(" {name} -;"),
                }
            }
            println!("{line}");
            let _ = writeln!(summary, "{line}");
        }
        if scene.name == 'b' || scene.name == 'c' {
            let get = |n: &str| per_method.iter().find(|p| p.0 == n).and_then(|p| cost_at(&p.1, 1e-6));
            if let (Some(a), Some(r)) = (get("auto"), get("rk4")) {
                let _ = writeln!(ratios, "scene {}: at 1e-6, RK4 CPU / auto CPU = {:.1}", scene.name, r / a);
            }
            for n in ["dopri5", "dop853", "radau5"] {
                if let (Some(a), Some(x)) = (get("auto"), get(n)) {
                    let _ = writeln!(ratios, "scene {}: at 1e-6, {n} CPU / auto CPU = {:.2}", scene.name, x / a);
                }
            }
        }
        // The default method as configured.
        let r = timed(scene, disc, Fidelity::Exact, params, DEFAULT_METHOD);
        let err = rel_error(&r.eta, &reference);
        let line = format!(
            "scene {} DEFAULT {:?}: err {err:.2e}, cpu {:.4} s, rhs {}, range error {:.2e}{}",
            scene.name,
            DEFAULT_METHOD,
            r.cpu,
            r.stats.rhs_calls,
            range_error(&r.eta, &full_reference),
            r.error.map(|e| format!(" ERROR {e}")).unwrap_or_default()
        );
        println!("{line}");
        let _ = writeln!(summary, "{line}");
        default_cpu.push((scene.name, r.cpu));
        let _ = writeln!(
            csv,
            "{},default,{},{err:e},{:e},{:e},{},{},{},{},{},{},ok",
            scene.name,
            DEFAULT_METHOD.name(),
            range_error(&r.eta, &full_reference),
            r.cpu,
            r.stats.rhs_calls,
            r.stats.accepted,
            r.stats.rejected,
            r.stats.jacobians,
            r.stats.factorizations,
            r.stiff
        );
    }
    // One file per scene, so that a rerun of some scenes keeps the others; the combined
    // file is rebuilt from all of them.
    let header = csv.lines().next().unwrap().to_string();
    for scene in SCENES.iter().filter(|s| args.scenes.contains(s.name)) {
        let mut part = format!("{header}\n");
        for line in csv.lines().skip(1).filter(|l| l.starts_with(scene.name)) {
            part += line;
            part.push('\n');
        }
        fs::write(out.join(format!("work_precision_{}.csv", scene.name)), part).unwrap();
    }
    let mut all = format!("{header}\n");
    for scene in SCENES.iter() {
        if let Ok(part) = fs::read_to_string(out.join(format!("work_precision_{}.csv", scene.name))) {
            for line in part.lines().skip(1) {
                all += line;
                all.push('\n');
            }
        }
    }
    fs::write(out.join("work_precision.csv"), &all).unwrap();
    let cpu_of = |c: char| default_cpu.iter().find(|x| x.0 == c).map(|x| x.1);
    if let (Some(b), Some(c)) = (cpu_of('b'), cpu_of('c')) {
        let _ = writeln!(ratios, "default method: scene c (N = 12) CPU / scene b (N = 3) CPU = {:.1}", c / b);
    }

    if args.scenes.contains('f') || args.all {
        fidelity(&out, &mut summary, args.quick);
    }
    if args.scenes.contains('e') || args.all {
        energy(&out, &mut summary);
    }
    let _ = disc3;

    if args.scenes.contains('b') {
        scipy(&out, &mut ratios, args.scipy);
    }
    println!("\n== summary\n{summary}{ratios}");
    fs::write(out.join("summary.txt"), format!("{summary}{ratios}")).unwrap();
    if args.plots {
        let py = Path::new(".venv/bin/python");
        if py.exists() {
            let st = Command::new(py).arg("examples/plot_work_precision.py").status();
            println!("plots: {st:?}");
        } else {
            println!("plots skipped: .venv/bin/python not found");
        }
    }
}

/// Model-fidelity axis: error and cost against N, quadrature nodes and exact vs cubic, in
/// scenes (a) (static deflection: error of the eta1 trace) and (b) (limit cycle: error of the
/// eta1 range over the last 50 tau), each integrated with Radau5 at rtol 1e-10 against the
/// finest model (N = 16 for the N axis; 40 nodes x 2 panels for the node axis); the cost is
/// the CPU time of the default method on that model.
fn fidelity(out: &Path, summary: &mut String, quick: bool) {
    println!("\n== model fidelity");
    let mut csv = String::from("scene,axis,modes,nodes_per_panel,panels,fidelity,error,cpu_default_s,rhs_default\n");
    let tight = Method::Radau5 { rtol: 1e-10, atol: 1e-12 };
    for scene in [SCENES[0], SCENES[1]] {
        let metric = |eta: &[f64], reference: &[f64]| -> f64 {
            if scene.name == 'a' {
                rel_error(eta, reference)
            } else if eta.len() < reference.len() {
                f64::INFINITY
            } else {
                let h = reference.len() / 2;
                (range(&eta[h..]) - range(&reference[h..])).abs() / range(&reference[h..])
            }
        };
        let mut rows: Vec<(&str, Discretisation, Fidelity)> = vec![];
        let ns: Vec<usize> = if quick { vec![3, 4, 6] } else { vec![3, 4, 6, 8, 12] };
        for &n in &ns {
            rows.push(("modes", Discretisation::for_modes(n), Fidelity::Exact));
        }
        for nodes in [4usize, 6, 8, 12, 16, 24] {
            rows.push(("nodes", Discretisation { modes: 3, nodes_per_panel: nodes, panels_per_segment: 1 }, Fidelity::Exact));
        }
        rows.push(("nodes", Discretisation { modes: 3, nodes_per_panel: 8, panels_per_segment: 2 }, Fidelity::Exact));
        rows.push(("fidelity", Discretisation::for_modes(3), Fidelity::Cubic));
        let n_ref = simulate(&scene, Discretisation::for_modes(if quick { 8 } else { 16 }), Fidelity::Exact, Params::PAPER, tight);
        let q_ref = simulate(
            &scene,
            Discretisation { modes: 3, nodes_per_panel: 40, panels_per_segment: 2 },
            Fidelity::Exact,
            Params::PAPER,
            tight,
        );
        for (axis, disc, fid) in rows {
            let accurate = simulate(&scene, disc, fid, Params::PAPER, tight);
            let reference = if axis == "modes" { &n_ref.eta } else { &q_ref.eta };
            let err = if accurate.error.is_some() { f64::INFINITY } else { metric(&accurate.eta, reference) };
            let cost = timed(&scene, disc, fid, Params::PAPER, DEFAULT_METHOD);
            println!(
                "  scene {} {axis:8} N {:2} nodes {:2} x {} {:?}: model error {err:9.2e}  default cost {:.4} s ({} rhs){}",
                scene.name,
                disc.modes,
                disc.nodes_per_panel,
                disc.panels_per_segment,
                fid,
                cost.cpu,
                cost.stats.rhs_calls,
                cost.error.map(|e| format!(" ERROR {e}")).unwrap_or_default()
            );
            let _ = writeln!(
                csv,
                "{},{axis},{},{},{},{:?},{err:e},{:e},{}",
                scene.name, disc.modes, disc.nodes_per_panel, disc.panels_per_segment, fid, cost.cpu, cost.stats.rhs_calls
            );
            let _ = writeln!(
                summary,
                "fidelity scene {} {axis} N={} nodes={}x{} {:?}: error {err:.2e}, default cpu {:.4} s",
                scene.name, disc.modes, disc.nodes_per_panel, disc.panels_per_segment, fid, cost.cpu
            );
        }
    }
    fs::write(out.join("fidelity.csv"), csv).unwrap();
}

/// Energy drift with mu = 0, v = 0, P = 0 (a conservative pipe under gravity): released at
/// rest from q = (0.5, 0, 0), it swings about the hanging position; the drift of
/// `Model::energy` per period of the first mode is reported.
fn energy(out: &Path, summary: &mut String) {
    println!("\n== energy drift, mu = 0, v = 0, P = 0, N = 3, released from q = (0.5, 0, 0) at rest");
    let params = Params { mu: 0.0, ..Params::PAPER };
    let loads = Loads::steady(0.0, 0.0, 0.0);
    let mut model = Model::new(params, Discretisation::for_modes(3), Fidelity::Exact).unwrap();
    let lin = model.linearise(&[0.0; 3], &loads).unwrap();
    let period =
        2.0 * std::f64::consts::PI / lin.eigenvalues().unwrap().iter().map(|z| z.im.abs()).filter(|w| *w > 1e-9).fold(f64::MAX, f64::min);
    let periods = 50.0;
    let t_end = periods * period;
    let mut csv = String::from("method,setting,drift_per_period,rel_drift_per_period,cpu_s,rhs_calls\n");
    let cases: Vec<Method> = vec![
        Method::Rk4 { step: 0.01 },
        Method::Rk4 { step: 0.001 },
        Method::Dopri5 { rtol: 1e-6, atol: 1e-8 },
        Method::Dopri5 { rtol: 1e-9, atol: 1e-11 },
        Method::Dop853 { rtol: 1e-6, atol: 1e-8 },
        Method::Dop853 { rtol: 1e-9, atol: 1e-11 },
        Method::Radau5 { rtol: 1e-6, atol: 1e-8 },
        Method::Radau5 { rtol: 1e-9, atol: 1e-11 },
        Method::Auto { rtol: 1e-6, atol: 1e-8 },
        DEFAULT_METHOD,
    ];
    for m in cases {
        let cfg = SimConfig { params, disc: Discretisation::for_modes(3), fidelity: Fidelity::Exact, method: m, ..SimConfig::default() };
        let mut sim = Simulation::new(cfg).unwrap();
        sim.set_loads(0.0, 0.0, 0.0, false).unwrap();
        sim.set_coordinates(&[0.5, 0.0, 0.0], &[0.0; 3]).unwrap();
        let e0 = sim.model().energy(&[0.5, 0.0, 0.0], &[0.0; 3], &loads).unwrap();
        let t0 = thread_cpu();
        let mut stats = Stats::default();
        let samples = (t_end / DT).ceil() as usize;
        let mut ok = true;
        for _ in 0..samples {
            match sim.advance(DT) {
                Ok(s) => stats += &s,
                Err(e) => {
                    println!("  {m:?}: {e}");
                    ok = false;
                    break;
                }
            }
        }
        let cpu = thread_cpu() - t0;
        let (q, p) = (sim.q().to_vec(), sim.p().to_vec());
        let e1 = sim.model().energy(&q, &p, &loads).unwrap();
        let tau = sim.state().tau;
        let drift = (e1 - e0) / (tau / period);
        let setting = match m {
            Method::Rk4 { step } => step,
            Method::Dopri5 { rtol, .. } | Method::Dop853 { rtol, .. } | Method::Radau5 { rtol, .. } | Method::Auto { rtol, .. } => rtol,
        };
        println!(
            "  {:7} {setting:8.1e}: energy {e0:.6} -> {e1:.6} over {:.1} periods (T = {period:.4}): drift per period {drift:+.3e} ({:+.2e} relative), cpu {cpu:.4} s{}",
            m.name(),
            tau / period,
            drift / e0,
            if ok { "" } else { " (stopped)" }
        );
        let _ = writeln!(csv, "{},{setting:e},{drift:e},{:e},{cpu:e},{}", m.name(), drift / e0, stats.rhs_calls);
        let _ = writeln!(summary, "energy drift per period {} {setting:.0e}: {:+.2e} relative", m.name(), drift / e0);
    }
    fs::write(out.join("energy.csv"), csv).unwrap();
}

/// SciPy side by side: runs examples/scipy_reference.py (which checks its model against our
/// reference trace first) and prints the CPU ratio of our default to SciPy's best at 1e-6.
/// With `run` false, the ratio is taken from an existing target/bench/scipy.csv.
fn scipy(out: &Path, ratios: &mut String, run: bool) {
    let py = Path::new(".venv/bin/python");
    if !run {
        println!("\n== SciPy: not run (--no-scipy); using target/bench/scipy.csv if present");
    } else if !py.exists() {
        println!("scipy comparison skipped: .venv/bin/python not found");
        return;
    } else {
        println!("\n== SciPy solve_ivp on scene (b) (examples/scipy_reference.py)");
        let st = Command::new(py)
            .args(["examples/scipy_reference.py", "--reference", "target/bench/reference_b.csv", "--out", "target/bench/scipy.csv"])
            .status();
        println!("scipy: {st:?}");
    }
    let Ok(text) = fs::read_to_string(out.join("scipy.csv")) else { return };
    let mut best: Option<(String, f64)> = None;
    let mut by_method: std::collections::BTreeMap<String, Vec<(f64, f64)>> = Default::default();
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f.len() < 5 {
            continue;
        }
        let (err, cpu): (f64, f64) = (f[2].parse().unwrap_or(f64::INFINITY), f[3].parse().unwrap_or(f64::INFINITY));
        by_method.entry(f[0].to_string()).or_default().push((err, cpu));
    }
    for (m, pts) in &by_method {
        if let Some(c) = cost_at(pts, 1e-6) {
            println!("  scipy {m}: CPU at 1e-6 ~ {c:.2} s");
            if best.as_ref().is_none_or(|b| c < b.1) {
                best = Some((m.clone(), c));
            }
        }
    }
    let Ok(ours) = fs::read_to_string(out.join("work_precision.csv")) else { return };
    let mut auto = vec![];
    for line in ours.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        if f[0] == "b" && f[1] == "auto" {
            auto.push((f[3].parse().unwrap_or(f64::INFINITY), f[5].parse().unwrap_or(f64::INFINITY)));
        }
    }
    if let (Some((m, c)), Some(a)) = (best, cost_at(&auto, 1e-6)) {
        let line = format!("scene b: at 1e-6, SciPy best ({m}) CPU {c:.2} s / our auto CPU {a:.4} s = {:.0}x", c / a);
        println!("{line}");
        let _ = writeln!(ratios, "{line}");
    }
}
