//! The mixed scene of docs/model_auto.md, as a user would build it: S = 1, N = 3, from the straight pipe at
//! v = 3; 300 tau of a slow field sweep below v_cr (alpha 0 -> 2 pi / 3 and Ba for P 0 -> 10,
//! linear ramps), then v ramped 3 -> 10 over 50 tau (through v_cr = 5.59 at tau = 318.5) and
//! 50 tau of flutter at v = 10. Communication step 0.1 tau; the inputs are held over each step
//! (a zero-order hold, FMPy's default) or, with `--derivatives`, ramp inside it (the input
//! derivatives of fmi2SetRealInputDerivatives).
//!
//! For the exact model (the library's default tolerance 1e-3 and the FMU's 1e-6), each
//! hand-picked sequence of rungs an expert would choose (run by `model = auto` with its rung
//! pinned, so the hand-overs are auto's) and `model = auto` at its default model_tolerance:
//! the error of eta1 against the exact model at rtol 1e-10 (pointwise up to the flutter onset,
//! the limit cycle's range over tau 375..400 after it, relative to that range: pointwise traces
//! past a Hopf point do not converge), CPU time (this thread, best of 3, as a ratio to the
//! exact model at the FMU's default tolerance measured in the same run) and work (right-hand
//! sides with a Jacobian counting 20, static Newton iterations, steps per rung). Writes
//! `out/mixed_scene.csv` (tau, inputs, eta1 of the reference, of auto, auto's rung) for
//! `examples/plot_model_auto.py` (docs/model_auto.png).
//!
//! Run: `cargo run --release --example mixed_scene [-- --derivatives] [--tolerance 1e-3]`.

use std::f64::consts::PI;
use std::io::Write;

use magpipe::model::Params;
use magpipe::simulation::{Reduction, SimConfig, Simulation, DEFAULT_MODEL_TOLERANCE};
use magpipe::solver::Method;

const DTAU: f64 = 0.1;
const SWEEP_END: f64 = 300.0;
const RAMP_END: f64 = 350.0;
const END: f64 = 400.0;
const ALPHA_END: f64 = 2.0 * PI / 3.0;
const P_END: f64 = 10.0;
const V0: f64 = 3.0;
const V1: f64 = 10.0;
/// The window of the limit cycle's range.
const RANGE_FROM: f64 = 375.0;

/// CPU time of this thread (s).
fn cpu_now() -> f64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: a valid timespec to fill.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9
}

/// The inputs (v, P, alpha) at tau and their rates.
fn inputs(tau: f64) -> ([f64; 3], [f64; 3]) {
    if tau < SWEEP_END {
        let x = tau / SWEEP_END;
        ([V0, P_END * x, ALPHA_END * x], [0.0, P_END / SWEEP_END, ALPHA_END / SWEEP_END])
    } else if tau < RAMP_END {
        let rate = (V1 - V0) / (RAMP_END - SWEEP_END);
        ([V0 + rate * (tau - SWEEP_END), P_END, ALPHA_END], [rate, 0.0, 0.0])
    } else {
        ([V1, P_END, ALPHA_END], [0.0; 3])
    }
}

/// A rung schedule: the rung pinned from each tau on (None: auto's criterion).
type Schedule = Vec<(f64, Option<Reduction>)>;

struct Run {
    eta1: Vec<f64>,
    rung: Vec<i32>,
    cpu: f64,
    rhs: u64,
    newton: u64,
    steps: [u64; 3],
    switches: u64,
    analyses: u64,
}

fn rung_index(r: Reduction) -> usize {
    match r {
        Reduction::Quasistatic => 2,
        Reduction::Linear => 1,
        _ => 0,
    }
}

fn run(cfg: SimConfig, schedule: &Schedule, derivatives: bool) -> Run {
    let mut s = Simulation::new(cfg).unwrap();
    s.set_loads(V0, 0.0, 0.0, false).unwrap();
    s.start_at_equilibrium().unwrap();
    let steps = (END / DTAU).round() as usize;
    let mut out = Run {
        eta1: Vec::with_capacity(steps),
        rung: Vec::with_capacity(steps),
        cpu: 0.0,
        rhs: 0,
        newton: 0,
        steps: [0; 3],
        switches: 0,
        analyses: 0,
    };
    let mut last_key = None;
    let mut next = 0;
    let start = cpu_now();
    for k in 0..steps {
        let tau = k as f64 * DTAU;
        while next < schedule.len() && schedule[next].0 <= tau + 1e-9 {
            s.pin_rung(schedule[next].1).unwrap();
            next += 1;
        }
        let (u, rate) = inputs(tau);
        if derivatives {
            s.set_flow_rate(rate[0]).unwrap();
            s.set_field_rate(rate[1], rate[2]).unwrap();
            // The inputs are already at u along their ramps but for rounding.
            if k == 0 || [SWEEP_END, RAMP_END].iter().any(|&t| (tau - t).abs() < 1e-9) {
                s.set_loads(u[0], u[1], u[2], true).unwrap();
            }
        } else {
            s.set_loads(u[0], u[1], u[2], true).unwrap();
        }
        let st = s.advance(DTAU).unwrap();
        let rung = if cfg.reduction == Reduction::Auto { s.active_rung() } else { cfg.reduction };
        if rung == Reduction::Quasistatic {
            out.newton += st.rhs_calls;
        } else {
            out.rhs += st.rhs_calls + 20 * st.jacobians;
        }
        out.steps[rung_index(rung)] += 1;
        out.rung.push(match rung {
            Reduction::Quasistatic => 3,
            Reduction::Linear => 2,
            _ => 0,
        });
        out.eta1.push(s.tip().unwrap().eta1);
        let key = s.state().auto.analysis.as_ref().map(|k| k.tau);
        if key != last_key {
            out.analyses += 1;
            last_key = key;
        }
        if std::env::var_os("MIXED_SCENE_SWITCHES").is_some() {
            for sw in s.take_switches() {
                eprintln!("tau {:.2}: {:?} -> {:?}: {}", sw.tau, sw.from, sw.to, sw.reason.describe(cfg.model_tolerance));
            }
        }
    }
    out.cpu = cpu_now() - start;
    out.switches = s.state().auto.switches;
    out
}

/// Largest value of a sampled oscillation, refined by a parabola through each sampled maximum
/// and its neighbours (error O(dtau^4) instead of O(dtau^2)).
fn refined_max(x: &[f64]) -> f64 {
    let mut best = f64::MIN;
    for i in 1..x.len() - 1 {
        if x[i] >= x[i - 1] && x[i] >= x[i + 1] {
            let (a, b, c) = (x[i - 1], x[i], x[i + 1]);
            let d = a - 2.0 * b + c;
            best = best.max(if d < 0.0 { b - (a - c).powi(2) / (8.0 * d) } else { b });
        }
    }
    best
}

fn range(x: &[f64]) -> f64 {
    let neg: Vec<f64> = x.iter().map(|v| -v).collect();
    refined_max(x) + refined_max(&neg)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let derivatives = args.iter().any(|a| a == "--derivatives");
    // `--only TEXT`: the runs whose name contains TEXT, once (for callgrind).
    let only = args.iter().position(|a| a == "--only").map(|i| args[i + 1].clone());
    let tolerance = args.iter().position(|a| a == "--tolerance").map_or(DEFAULT_MODEL_TOLERANCE, |i| args[i + 1].parse().unwrap());
    let base = SimConfig { params: Params { segments: 1, ..Params::PAPER }, ..SimConfig::default() };
    // The flutter onset: v_cr of the field at the end of the sweep.
    let mut probe = Simulation::new(base).unwrap();
    probe.set_loads(V0, P_END, ALPHA_END, false).unwrap();
    let v_cr = probe.analysis().unwrap().critical_velocity;
    let onset = SWEEP_END + (v_cr - V0) / (V1 - V0) * (RAMP_END - SWEEP_END);
    println!(
        "mixed scene: v_cr = {v_cr:.4} at P = {P_END}, alpha = 2 pi / 3: onset at tau = {onset:.2}; inputs {}; communication step {DTAU} tau; model_tolerance {tolerance:e}",
        if derivatives { "ramping inside the steps (input derivatives)" } else { "held over each step (zero-order hold)" }
    );
    // (With --only, under callgrind, no reference: the errors are NaN.)
    let reference = if only.is_some() {
        let steps = (END / DTAU).round() as usize;
        Run { eta1: vec![f64::NAN; steps], rung: vec![0; steps], cpu: 0.0, rhs: 0, newton: 0, steps: [0; 3], switches: 0, analyses: 0 }
    } else {
        run(SimConfig { method: Method::Dop853 { rtol: 1e-10, atol: 1e-12 }, ..base }, &vec![], derivatives)
    };
    let n_onset = (onset / DTAU).floor() as usize;
    let n_range = (RANGE_FROM / DTAU).round() as usize;
    let range_ref = range(&reference.eta1[n_range..]);
    let fmu_default = Method::Auto { rtol: 1e-6, atol: 1e-8 };
    let auto = SimConfig { reduction: Reduction::Auto, model_tolerance: tolerance, ..base };
    let v_at = |v: f64| SWEEP_END + (v - V0) / (V1 - V0) * (RAMP_END - SWEEP_END);
    let (qs, lin, ex) = (Some(Reduction::Quasistatic), Some(Reduction::Linear), Some(Reduction::Full));
    let mut rows: Vec<(String, SimConfig, Schedule)> = vec![
        ("exact, FMU default tolerance 1e-6".into(), SimConfig { method: fmu_default, ..base }, vec![]),
        ("exact, library default tolerance 1e-3".into(), base, vec![]),
    ];
    for (method, label) in [(fmu_default, "1e-6"), (base.method, "1e-3")] {
        let cfg = SimConfig { method, ..auto };
        rows.push((format!("hand: quasistatic sweep, exact ({label})"), cfg, vec![(0.0, qs), (SWEEP_END, ex)]));
        rows.push((format!("hand: quasistatic to v = 4, exact ({label})"), cfg, vec![(0.0, qs), (v_at(4.0), ex)]));
        rows.push((
            format!("hand: quasistatic sweep, linear to v = 5, exact ({label})"),
            cfg,
            vec![(0.0, qs), (SWEEP_END, lin), (v_at(5.0), ex)],
        ));
        rows.push((
            format!("hand: quasistatic sweep, linear to v_cr, exact ({label})"),
            cfg,
            vec![(0.0, qs), (SWEEP_END, lin), (onset, ex)],
        ));
        rows.push((format!("hand: linear to v = 5, exact ({label})"), cfg, vec![(0.0, lin), (v_at(5.0), ex)]));
        rows.push((format!("auto ({label})"), cfg, vec![]));
    }
    println!(
        "\n| run | max abs(d eta1) to onset | limit-cycle range error | CPU (ms) | CPU / exact 1e-6 | RHS | Newton its | steps exact / linear / quasistatic | switches | analyses |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    // Round robin, best of `repeats` CPU times per row: the machine is shared, and each row
    // then samples the same stretches of its load.
    let repeats = if only.is_some() { 1 } else { std::env::var("MIXED_SCENE_REPEATS").ok().and_then(|s| s.parse().ok()).unwrap_or(3) };
    let selected: Vec<usize> = (0..rows.len()).filter(|&i| only.as_ref().is_none_or(|o| rows[i].0.contains(o.as_str()))).collect();
    let mut best: Vec<Option<Run>> = (0..rows.len()).map(|_| None).collect();
    for _ in 0..repeats {
        for &i in &selected {
            let (_, cfg, schedule) = &rows[i];
            let r = run(*cfg, schedule, derivatives);
            if best[i].as_ref().is_none_or(|b| r.cpu < b.cpu) {
                best[i] = Some(r);
            }
        }
    }
    let t_exact = best[0].as_ref().map_or(f64::NAN, |r| r.cpu);
    let mut summary: Vec<(String, f64, f64, f64)> = vec![];
    for &i in &selected {
        let (name, _, _) = &rows[i];
        let r = best[i].as_ref().expect("ran");
        let err = r.eta1[..n_onset].iter().zip(&reference.eta1).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        let range_err = (range(&r.eta1[n_range..]) - range_ref).abs() / range_ref;
        summary.push((name.clone(), err.max(range_err), r.cpu, 0.0));
        println!(
            "| {name} | {err:.2e} | {range_err:.2e} | {:.1} | {:.3} | {} | {} | {} / {} / {} | {} | {} |",
            r.cpu * 1e3,
            r.cpu / t_exact,
            r.rhs,
            r.newton,
            r.steps[0],
            r.steps[1],
            r.steps[2],
            r.switches,
            r.analyses
        );
    }
    // Auto against the best hand-picked sequence with the same integrator tolerance, among all
    // and among those within 1e-3 (error to the onset and of the limit cycle's range).
    for label in ["1e-6", "1e-3"] {
        let Some((_, auto_err, auto_cpu, _)) = summary.iter().find(|r| r.0 == format!("auto ({label})")) else { continue };
        let hands: Vec<_> = summary.iter().filter(|r| r.0.starts_with("hand") && r.0.ends_with(&format!("({label})"))).collect();
        let best_all = hands.iter().min_by(|a, b| a.2.total_cmp(&b.2));
        let best_ok = hands.iter().filter(|r| r.1 <= 1e-3).min_by(|a, b| a.2.total_cmp(&b.2));
        let exact_same = summary.iter().find(|r| r.0.starts_with("exact") && r.0.ends_with(label)).map_or(f64::NAN, |r| r.2);
        if let (Some(all), Some(ok)) = (best_all, best_ok) {
            println!(
                "\nauto ({label}): error {auto_err:.2e}; CPU {:.2} x the exact model at 1e-6, {:.2} x at {label}, {:.2} x the best hand-picked sequence ({}), {:.2} x the best within 1e-3 ({})",
                auto_cpu / t_exact,
                auto_cpu / exact_same,
                auto_cpu / all.2,
                all.0,
                auto_cpu / ok.2,
                ok.0
            );
        }
    }
    let auto_trace = rows.iter().position(|r| r.0 == "auto (1e-6)").and_then(|i| best[i].take());
    println!("\nlimit-cycle range of eta1 (reference, tau {RANGE_FROM}..{END}): {range_ref:.5}");
    let Some(auto) = auto_trace else { return };
    std::fs::create_dir_all("out").unwrap();
    let name = if derivatives { "out/mixed_scene_derivatives.csv" } else { "out/mixed_scene.csv" };
    let mut f = std::io::BufWriter::new(std::fs::File::create(name).unwrap());
    writeln!(f, "tau,v,P,alpha,eta1_reference,eta1_auto,active_model").unwrap();
    for k in 0..reference.eta1.len() {
        let tau = (k + 1) as f64 * DTAU;
        let (u, _) = inputs(tau - 1e-9);
        writeln!(f, "{tau:.4},{:.6},{:.6},{:.6},{:.9},{:.9},{}", u[0], u[1], u[2], reference.eta1[k], auto.eta1[k], auto.rung[k]).unwrap();
    }
    println!("wrote {name}");
}
