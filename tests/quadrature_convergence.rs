//! How the quadrature error falls with the number of nodes, and that the default rule meets its
//! target (relative error of the acceleration below 1e-8 in a severe state: tip angle 3.4-3.9 rad,
//! large rates). The numbers behind the default are in docs/quadrature.md.

use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};

fn severe_state(n: usize) -> (Vec<f64>, Vec<f64>) {
    let q = (1..=n).map(|r| 2.5 * if r % 2 == 1 { 1.0 } else { -1.0 } / (r * r) as f64).collect();
    let p = (1..=n).map(|r| 20.0 / (r * r) as f64).collect();
    (q, p)
}

fn acceleration(params: Params, disc: Discretisation, q: &[f64], p: &[f64]) -> Option<Vec<f64>> {
    let mut m = Model::new(params, disc, Fidelity::Exact).unwrap();
    let mut a = vec![0.0; q.len()];
    let loads = Loads { v: 10.0, v_rate: 1.0, p: 10.0, alpha: 1.0 };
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

/// The default rule keeps the relative error below 1e-8 for N = 3, 6, 12 and S = 1, 2.
#[test]
fn default_rule_meets_its_target() {
    for n in [3usize, 6, 12] {
        for s in [1u32, 2] {
            let params = Params { segments: s, ..Params::PAPER };
            let (q, p) = severe_state(n);
            let reference = acceleration(params, Discretisation { modes: n, nodes_per_panel: 40, panels_per_segment: 8 }, &q, &p).unwrap();
            let a = acceleration(params, Discretisation::for_modes(n), &q, &p).unwrap();
            let e = rel_err(&reference, &a);
            assert!(e < 1e-8, "N = {n}, S = {s}: error {e:.1e}");
        }
    }
}
