//! How the quadrature error falls with the number of nodes, and that the default rule meets its
//! target (relative error of the acceleration below 1e-6 in a severe state: tip angle 3.4-3.9 rad,
//! large rates; below 1e-9 in a limit-cycle-like state). The numbers behind the default are in
//! docs/integrators.md ("Model fidelity").

use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};

fn severe_state(n: usize) -> (Vec<f64>, Vec<f64>) {
    let q = (1..=n).map(|r| 2.5 * if r % 2 == 1 { 1.0 } else { -1.0 } / (r * r) as f64).collect();
    let p = (1..=n).map(|r| 20.0 / (r * r) as f64).collect();
    (q, p)
}

fn acceleration(params: Params, disc: Discretisation, q: &[f64], p: &[f64]) -> Option<Vec<f64>> {
    let mut m = Model::new(params, disc, Fidelity::Exact).unwrap();
    let mut a = vec![0.0; q.len()];
    let loads = Loads { v: 10.0, v_rate: 1.0, p: 10.0, alpha: 1.0, ..Loads::default() };
    m.acceleration(q, p, &loads, &mut a).ok().map(|_| a)
}

fn rel_err(a: &[f64], b: &[f64]) -> f64 {
    let sc = a.iter().fold(0.0f64, |x, y| x.max(y.abs()));
    a.iter().zip(b).fold(0.0f64, |x, (u, v)| x.max((u - v).abs())) / sc
}

/// Spectral convergence on one panel per segment: every 4 extra nodes gain more than a factor 10
/// until the rounding floor (1e-13), for S = 1 and S = 3.
#[test]
fn error_falls_spectrally_with_nodes() {
    for s in [1u32, 3] {
        let params = Params { segments: s, ..Params::PAPER };
        let (q, p) = severe_state(3);
        let reference = acceleration(params, Discretisation { modes: 3, nodes_per_panel: 48, panels_per_segment: 4 }, &q, &p).unwrap();
        let errs: Vec<f64> = [8usize, 12, 16, 20]
            .iter()
            .map(|&k| {
                let a = acceleration(params, Discretisation { modes: 3, nodes_per_panel: k, panels_per_segment: 2 }, &q, &p).unwrap();
                rel_err(&reference, &a)
            })
            .collect();
        eprintln!("S = {s}: errors at 2 panels x (8, 12, 16, 20) nodes per segment: {errs:?}");
        for w in errs.windows(2) {
            assert!(w[1] < 0.1 * w[0] || w[1] < 1e-13, "S = {s}: {errs:?}");
        }
    }
}

/// The default rule keeps the relative error below 1e-6 in the severe state for every
/// N in 1..=32 and S = 1, 2, 3, and below 1e-9 in a state like the limit cycle's (tip angle
/// about 0.6 rad, rates of a few 1/tau) for N = 3, 6, 12.
#[test]
fn default_rule_meets_its_target() {
    let mild = |n: usize| -> (Vec<f64>, Vec<f64>) {
        let q = (1..=n).map(|r| 0.6 * (-0.2f64).powi(r as i32 - 1)).collect();
        let p = (1..=n).map(|r| 3.0 * (-0.3f64).powi(r as i32 - 1)).collect();
        (q, p)
    };
    let mut worst = (0.0f64, 0.0f64);
    for n in 1..=32usize {
        for s in [1u32, 2, 3] {
            let params = Params { segments: s, ..Params::PAPER };
            let fine = Discretisation { modes: n, nodes_per_panel: 40, panels_per_segment: 8 };
            let (q, p) = severe_state(n);
            let e =
                rel_err(&acceleration(params, fine, &q, &p).unwrap(), &acceleration(params, Discretisation::for_modes(n), &q, &p).unwrap());
            assert!(e < 1e-6, "severe state, N = {n}, S = {s}: error {e:.1e}");
            worst.0 = worst.0.max(e);
            if [3, 6, 12].contains(&n) {
                let (q, p) = mild(n);
                let e = rel_err(
                    &acceleration(params, fine, &q, &p).unwrap(),
                    &acceleration(params, Discretisation::for_modes(n), &q, &p).unwrap(),
                );
                assert!(e < 1e-9, "mild state, N = {n}, S = {s}: error {e:.1e}");
                worst.1 = worst.1.max(e);
            }
        }
    }
    eprintln!("default rule: worst relative acceleration error {:.1e} (severe), {:.1e} (mild)", worst.0, worst.1);
}
