//! The model ladder on a slow field sweep below v_cr (v = 3, P = 10, alpha 0 -> pi/3 as a
//! smoothstep over 400 tau, 800 communication steps): error in eta1 of each rung against the
//! full model at rtol 1e-9, and CPU time. Run: `cargo run --release --example ladder_study`.

use std::f64::consts::PI;
use std::time::Instant;

use magpipe::model::Fidelity;
use magpipe::simulation::{Reduction, SimConfig, Simulation};
use magpipe::solver::Method;

fn run(cfg: SimConfig) -> (Vec<f64>, f64) {
    let mut s = Simulation::new(cfg).unwrap();
    s.set_loads(3.0, 10.0, 0.0, false).unwrap();
    s.start_at_equilibrium().unwrap();
    let t = Instant::now();
    let steps = 800;
    let mut eta = Vec::with_capacity(steps);
    for k in 1..=steps {
        let x = k as f64 / steps as f64;
        s.set_loads(3.0, 10.0, PI / 3.0 * x * x * (3.0 - 2.0 * x), true).unwrap();
        s.advance(0.5).unwrap();
        eta.push(s.tip().unwrap().eta1);
    }
    (eta, t.elapsed().as_secs_f64())
}

fn main() {
    let base = SimConfig::default();
    let (reference, _) = run(SimConfig { method: Method::Dop853 { rtol: 1e-9, atol: 1e-11 }, ..base });
    println!("{:<34} {:>12} {:>12} {:>10}", "rung", "max |d eta1|", "CPU (ms)", "speed-up");
    let (_, t_full) = run(base);
    for (name, cfg) in [
        ("exact, default integrator", base),
        ("cubic-Taylor, default integrator", SimConfig { fidelity: Fidelity::Cubic, ..base }),
        ("linear (re-linearised per step)", SimConfig { reduction: Reduction::Linear, ..base }),
        ("quasistatic", SimConfig { reduction: Reduction::Quasistatic, ..base }),
    ] {
        let (eta, t) = run(cfg);
        let err = eta.iter().zip(&reference).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        println!("{name:<34} {err:>12.2e} {:>12.2} {:>10.0}", t * 1e3, t_full / t);
    }
}
