//! The model ladder on slow field sweeps below v_cr (v = 3, P = 10, alpha 0 -> pi/3 as a
//! smoothstep, 800 communication points): error in eta1 of each rung against the full model at
//! rtol 1e-9, CPU time and work. Three sweeps: over 400 tau (communication step 0.5 tau), 4000 tau
//! (5 tau) and 40000 tau (50 tau); the exact model also at the FMU's default tolerance (1e-6).
//! Two ways to hand the sweep to the pipe, as a master would: `ramps` (the default) gives alpha's
//! derivative over each step (`Simulation::set_field_rate`, the FMU's
//! fmi2SetRealInputDerivatives), so alpha is the piecewise-linear interpolant of the smoothstep
//! and never jumps; `staircase` sets alpha at each communication point and holds it (zero-order
//! hold: a jump at every point). Each drive has its own reference (the same drive at rtol 1e-9).
//! Run: `cargo run --release --example ladder_study [-- ramps|staircase|both]`.

use std::f64::consts::PI;
use std::time::Instant;

use magpipe::model::Fidelity;
use magpipe::simulation::{Reduction, SimConfig, Simulation};
use magpipe::solver::{Method, Stats};

const POINTS: usize = 800;

#[derive(Clone, Copy, PartialEq, Eq, Debug)]
enum Drive {
    Ramps,
    Staircase,
}

/// alpha of the sweep at point k of POINTS (a smoothstep from 0 to pi/3).
fn alpha_at(k: usize) -> f64 {
    let x = k as f64 / POINTS as f64;
    PI / 3.0 * x * x * (3.0 - 2.0 * x)
}

fn run(cfg: SimConfig, dt: f64, drive: Drive) -> (Vec<f64>, f64, Stats) {
    let mut s = Simulation::new(cfg).unwrap();
    s.set_loads(3.0, 10.0, 0.0, false).unwrap();
    s.start_at_equilibrium().unwrap();
    let t = Instant::now();
    let mut eta = Vec::with_capacity(POINTS);
    let mut work = Stats::default();
    for k in 1..=POINTS {
        match drive {
            // alpha is at alpha_at(k - 1), the end of the last ramp: only the rate changes.
            Drive::Ramps => s.set_field_rate(0.0, (alpha_at(k) - alpha_at(k - 1)) / dt).unwrap(),
            Drive::Staircase => s.set_loads(3.0, 10.0, alpha_at(k), true).unwrap(),
        }
        work += &s.advance(dt).unwrap();
        eta.push(s.tip().unwrap().eta1);
    }
    (eta, t.elapsed().as_secs_f64(), work)
}

fn study(drive: Drive) {
    let base = SimConfig::default();
    println!("\n## drive: {drive:?}");
    for dt in [0.5, 5.0, 50.0] {
        println!("\nsweep over {} tau, communication step {dt} tau", POINTS as f64 * dt);
        let (reference, _, _) = run(SimConfig { method: Method::Dop853 { rtol: 1e-9, atol: 1e-11 }, ..base }, dt, drive);
        println!("{:<34} {:>12} {:>10} {:>9} {:>10} {:>8} {:>8}", "rung", "max |d eta1|", "CPU (ms)", "speed-up", "RHS", "Jac", "steps");
        // Best of three: the timings are short and the machine is shared.
        let best = |cfg: SimConfig| (0..3).map(|_| run(cfg, dt, drive)).min_by(|a, b| a.1.total_cmp(&b.1)).unwrap();
        let (_, t_full, _) = best(base);
        let fmu_default = SimConfig { method: Method::Auto { rtol: 1e-6, atol: 1e-8 }, ..base };
        let mut t_quasistatic = f64::NAN;
        for (name, cfg) in [
            ("exact, default integrator", base),
            ("cubic-Taylor, default integrator", SimConfig { fidelity: Fidelity::Cubic, ..base }),
            ("linear (re-linearised per step)", SimConfig { reduction: Reduction::Linear, ..base }),
            ("quasistatic", SimConfig { reduction: Reduction::Quasistatic, ..base }),
            ("exact, FMU default tolerance 1e-6", fmu_default),
        ] {
            let (eta, t, w) = best(cfg);
            if cfg.reduction == Reduction::Quasistatic {
                t_quasistatic = t;
            }
            let err = eta.iter().zip(&reference).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
            println!(
                "{name:<34} {err:>12.2e} {:>10.2} {:>9.1} {:>10} {:>8} {:>8}",
                t * 1e3,
                t_full / t,
                w.rhs_calls,
                w.jacobians,
                w.accepted
            );
        }
        let (_, t_tight, _) = best(fmu_default);
        println!("quasistatic against the exact model at the FMU's default tolerance: {:.0}x", t_tight / t_quasistatic);
    }
}

fn main() {
    match std::env::args().nth(1).as_deref() {
        None | Some("ramps") => study(Drive::Ramps),
        Some("staircase") => study(Drive::Staircase),
        Some("both") => {
            study(Drive::Ramps);
            study(Drive::Staircase);
        }
        Some(other) => eprintln!("usage: ladder_study [ramps|staircase|both], not {other}"),
    }
}
