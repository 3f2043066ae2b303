//! The model ladder: the linear and quasistatic rungs against the full nonlinear model.

use std::f64::consts::PI;

use magpipe::simulation::{Reduction, SimConfig, Simulation};
use magpipe::solver::Method;

fn sim(reduction: Reduction) -> Simulation {
    let cfg = SimConfig { method: Method::Dopri5 { rtol: 1e-10, atol: 1e-12 }, reduction, ..Default::default() };
    Simulation::new(cfg).unwrap()
}

/// Linear rung: about the equilibrium at v = 4, P = 10, alpha = pi/3 a perturbation of size a
/// evolves like the full model up to O(a^2): the gap over 20 tau shrinks ~4x when a halves
/// (asserted > 3x) and is below 1e-2 a at a = 1e-3.
#[test]
fn linear_rung_is_the_first_order_model() {
    let mut gaps = vec![];
    for amp in [2e-3, 1e-3] {
        let run = |r: Reduction| {
            let mut s = sim(r);
            s.set_loads(4.0, 10.0, PI / 3.0, false).unwrap();
            s.start_at_equilibrium().unwrap();
            let mut q = s.q().to_vec();
            q[0] += amp;
            q[1] -= 0.5 * amp;
            s.set_coordinates(&q, &[0.0; 3]).unwrap();
            (0..200)
                .map(|_| {
                    s.advance(0.1).unwrap();
                    s.tip().unwrap().eta1
                })
                .collect::<Vec<f64>>()
        };
        let (full, lin) = (run(Reduction::Full), run(Reduction::Linear));
        gaps.push(full.iter().zip(&lin).fold(0.0f64, |m, (a, b)| m.max((a - b).abs())));
    }
    assert!(gaps[0] / gaps[1] > 3.0, "gaps {gaps:?}");
    assert!(gaps[1] < 1e-2 * 1e-3, "gap {:.2e} at a = 1e-3", gaps[1]);
}

/// Quasistatic rung: a slow sweep of the field angle 0 -> pi/3 (smoothstep over 400 tau) at
/// v = 3, P = 10, well below v_cr: it follows the full model within 2e-3 in eta1 and lands on
/// its equilibrium. Each of its steps is a warm-started Newton solve.
#[test]
fn quasistatic_rung_follows_a_slow_sweep() {
    let mut full = sim(Reduction::Full);
    let mut qs = sim(Reduction::Quasistatic);
    for s in [&mut full, &mut qs] {
        s.set_loads(3.0, 10.0, 0.0, false).unwrap();
        s.start_at_equilibrium().unwrap();
    }
    let mut gap: f64 = 0.0;
    let steps = 800;
    for k in 1..=steps {
        let x = k as f64 / steps as f64;
        let alpha = PI / 3.0 * x * x * (3.0 - 2.0 * x);
        for s in [&mut full, &mut qs] {
            s.set_loads(3.0, 10.0, alpha, true).unwrap();
            s.advance(0.5).unwrap();
        }
        gap = gap.max((full.tip().unwrap().eta1 - qs.tip().unwrap().eta1).abs());
    }
    assert!(gap < 2e-3, "max |eta1 full - quasistatic| = {gap:.2e}");
    let (lo, hi) = (full.tip().unwrap().eta1, qs.tip().unwrap().eta1);
    assert!(hi.abs() > 0.1, "the sweep must deflect the pipe: {hi}");
    assert!((lo - hi).abs() < 2e-3);
}

/// Coil lag: with time constant tau_c the field relaxes to its command exactly as
/// `1 - exp(-t / tau_c)` (checked at several times to 1e-12), and the pipe driven through the lag
/// ends at the same equilibrium as without it (|delta eta1| < 1e-6 after 40 tau_c).
#[test]
fn coil_lag_is_a_first_order_filter() {
    let tau_c = 0.5;
    let cfg = SimConfig { method: Method::Dopri5 { rtol: 1e-10, atol: 1e-12 }, coil_time_constant: tau_c, ..Default::default() };
    let mut lagged = Simulation::new(cfg).unwrap();
    lagged.set_loads(3.0, 0.0, 0.0, false).unwrap();
    lagged.start_at_equilibrium().unwrap();
    lagged.set_loads(3.0, 10.0, PI / 3.0, false).unwrap();
    assert_eq!(lagged.state().field, (0.0, 0.0), "the field does not jump");
    let mut t = 0.0;
    for dt in [0.1, 0.2, 0.4, 0.8] {
        lagged.advance(dt).unwrap();
        t += dt;
        let f = 1.0 - (-t / tau_c).exp();
        let (p, a) = lagged.state().field;
        assert!((p - 10.0 * f).abs() < 1e-12 && (a - PI / 3.0 * f).abs() < 1e-12, "t = {t}: {p}, {a}");
    }
    lagged.advance(40.0 * tau_c - t).unwrap();
    let mut direct = Simulation::new(SimConfig { coil_time_constant: 0.0, ..cfg }).unwrap();
    direct.set_loads(3.0, 10.0, PI / 3.0, false).unwrap();
    direct.start_at_equilibrium().unwrap();
    let gap = (lagged.tip().unwrap().eta1 - direct.tip().unwrap().eta1).abs();
    assert!(gap < 1e-6, "gap {gap:.2e}");
    assert!(Simulation::new(SimConfig { coil_time_constant: f64::NAN, ..cfg }).is_err());
}

/// Linear rung on a ramped field sweep (alpha at 0.01 rad/tau for 40 tau from the equilibrium at
/// v = 3, P = 10, given as a rate, `set_field_rate`): the pipe's motion about its moving
/// equilibrium is small, so the linear rung with the ramps' first-order forcing (M22a) follows
/// the full model to second order in the rate. Asserted: the gap is below 1e-6 (1.9e-7 measured), a hundredth
/// of the quasistatic rung's lag on the same sweep (2.7e-4: first order in the rate) and of the
/// gap the same rung shows when alpha is held over each step instead (1.8e-3: a staircase).
#[test]
fn linear_rung_follows_a_ramped_sweep_to_second_order() {
    let run = |r: Reduction, held: bool| {
        let mut s = sim(r);
        s.set_loads(3.0, 10.0, 0.0, false).unwrap();
        s.start_at_equilibrium().unwrap();
        let rate = 0.01;
        (1..=80)
            .map(|k| {
                if held {
                    s.set_loads(3.0, 10.0, rate * 0.5 * (k - 1) as f64, false).unwrap();
                } else {
                    s.set_field_rate(0.0, rate).unwrap();
                }
                s.advance(0.5).unwrap();
                s.tip().unwrap().eta1
            })
            .collect::<Vec<f64>>()
    };
    let gap = |a: &[f64], b: &[f64]| a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    let full = run(Reduction::Full, false);
    let linear = gap(&full, &run(Reduction::Linear, false));
    let quasistatic = gap(&full, &run(Reduction::Quasistatic, false));
    let staircase = gap(&full, &run(Reduction::Linear, true));
    eprintln!("gaps to the full model: linear {linear:.2e}, quasistatic {quasistatic:.2e}, linear on a staircase {staircase:.2e}");
    assert!(linear < 1e-6 && linear < quasistatic / 100.0 && linear < staircase / 100.0, "{linear:.2e} {quasistatic:.2e} {staircase:.2e}");
}
