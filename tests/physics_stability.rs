//! Stability acceptance checks against the paper's numbers (Sect. 3.1; docs/model.md, "What the paper reports").

use std::f64::consts::PI;

use magpipe::model::stability::{CriticalOptions, InstabilityKind};
use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};

fn model(params: Params, modes: usize) -> Model {
    Model::new(params, Discretisation::for_modes(modes), Fidelity::Exact).unwrap()
}

fn v_cr(m: &mut Model, p: f64, alpha: f64) -> f64 {
    m.critical_velocity(p, alpha, CriticalOptions::default()).unwrap().v_cr.expect("a crossing below v_max")
}

/// Paper: v_cr = 6.37 without field (mu = 5e-3), second-mode flutter; tolerance 0.01.
#[test]
fn critical_velocity_without_field_is_6_37_by_second_mode_flutter() {
    let mut m = model(Params::PAPER, 3);
    let c = m.critical_velocity(0.0, 0.0, CriticalOptions::default()).unwrap();
    let v = c.v_cr.unwrap();
    assert!((v - 6.37).abs() <= 0.01, "v_cr = {v}");
    let rep = c.report.unwrap();
    assert_eq!(rep.kind, InstabilityKind::Flutter);
    assert_eq!(rep.mode, Some(2), "unstable mode {:?}", rep.mode);
    assert!(!c.unstable_at_rest);
}

/// Paper: v_cr = 6.17 for mu = 0 (Paidoussis & Semler: 6.15); tolerance 0.01.
#[test]
fn critical_velocity_undamped_is_6_17() {
    let mut m = model(Params { mu: 0.0, ..Params::PAPER }, 3);
    let v = v_cr(&mut m, 0.0, 0.0);
    assert!((v - 6.17).abs() <= 0.01, "v_cr = {v}");
}

/// Paper Appendix: N = 3 and N = 4 agree for v_cr. Without field within 0.01 (measured 0.002);
/// with P up to 15 at alpha = pi/3 within 0.015 (measured: 0.012 at P = 15, where the static
/// deflection is largest).
#[test]
fn four_modes_agree_with_three() {
    let (mut m3, mut m4) = (model(Params::PAPER, 3), model(Params::PAPER, 4));
    for (p, tol) in [(0.0, 0.01), (5.0, 0.015), (10.0, 0.015), (15.0, 0.015)] {
        let (a, b) = (v_cr(&mut m3, p, PI / 3.0), v_cr(&mut m4, p, PI / 3.0));
        assert!((a - b).abs() <= tol, "P = {p}: N=3 {a}, N=4 {b}");
    }
}

/// Paper Fig. 2, 5a: S = 1, P = 10: v_cr falls strictly as alpha goes 0, pi/3, 2pi/3, and every
/// loss of stability is second-mode flutter.
#[test]
fn critical_velocity_falls_with_field_angle() {
    let mut m = model(Params::PAPER, 3);
    let mut last = f64::INFINITY;
    for k in 0..3 {
        let alpha = k as f64 * PI / 3.0;
        let c = m.critical_velocity(10.0, alpha, CriticalOptions::default()).unwrap();
        let v = c.v_cr.unwrap();
        assert!(v < last - 0.1, "alpha = {alpha}: v_cr = {v} not below {last}");
        assert_eq!(c.report.unwrap().mode, Some(2));
        last = v;
    }
}

/// Paper Fig. 6a: at alpha = 0 the static pipe stays straight for every v (|q| < 1e-14).
#[test]
fn aligned_field_keeps_the_pipe_straight() {
    let mut m = model(Params::PAPER, 3);
    for k in 0..=20 {
        let sol = m.static_equilibrium(&Loads::steady(k as f64, 10.0, 0.0), None).unwrap();
        assert!(sol.q.iter().all(|q| q.abs() < 1e-14), "v = {k}: {:?}", sol.q);
    }
}

/// A field opposing the pipe (S = 1, alpha = pi) with large P buckles the straight pipe at v = 0:
/// the straight state is then unstable by divergence (a real eigenvalue), and the scan along
/// the straight branch gives v_cr = 0 (the branch rule follows the buckled pipe instead:
/// tests/physics_branches.rs).
#[test]
fn opposing_field_makes_the_straight_pipe_unstable_at_rest() {
    let mut m = model(Params::PAPER, 3);
    // Small P: still stable at rest.
    let c = m.critical_velocity(2.0, PI, CriticalOptions::default()).unwrap();
    assert!(!c.unstable_at_rest);
    let c = m.critical_velocity(10.0, PI, CriticalOptions::default()).unwrap();
    assert!(c.unstable_at_rest);
    assert_eq!(c.v_cr, Some(0.0));
    assert_eq!(c.report.unwrap().kind, InstabilityKind::Divergence);
}

/// Paper Sect. 3.1.2: the effect of the field on v_cr shrinks as S grows. Measured as the mean
/// |v_cr(P = 10, alpha) - v_cr(P = 0)| over alpha = pi/6 .. 5pi/6: S = 1 gives 0.91, S = 4 0.35;
/// asserted: S = 4 below 0.6 times S = 1.
#[test]
fn field_effect_shrinks_with_more_segments() {
    let mut m0 = model(Params::PAPER, 3);
    let base = v_cr(&mut m0, 0.0, 0.0);
    let mean_shift = |s: u32| {
        let mut m = model(Params { segments: s, ..Params::PAPER }, 3);
        (1..=5).map(|k| (v_cr(&mut m, 10.0, k as f64 * PI / 6.0) - base).abs()).sum::<f64>() / 5.0
    };
    let (d1, d4) = (mean_shift(1), mean_shift(4));
    assert!(d4 < 0.6 * d1, "mean |dv_cr| S=1: {d1}, S=4: {d4}");
}

/// The scan step of the default search does not skip a crossing: a 5x finer scan finds the
/// same v_cr (to the bisection tolerance) across fields and segment counts.
#[test]
fn default_scan_is_fine_enough() {
    let fine = CriticalOptions { step: 0.05, ..CriticalOptions::default() };
    for (s, p, alpha) in [(1u32, 10.0, PI / 3.0), (2, 10.0, PI / 3.0), (1, 15.0, 2.0 * PI / 3.0), (3, 5.0, PI / 2.0)] {
        let mut m = model(Params { segments: s, ..Params::PAPER }, 3);
        let a = m.critical_velocity(p, alpha, CriticalOptions::default()).unwrap().v_cr;
        let b = m.critical_velocity(p, alpha, fine).unwrap().v_cr;
        match (a, b) {
            (Some(a), Some(b)) => assert!((a - b).abs() < 1e-5, "S={s} P={p} alpha={alpha}: {a} vs {b}"),
            (a, b) => assert_eq!(a.is_some(), b.is_some(), "S={s} P={p}: {a:?} vs {b:?}"),
        }
    }
}
