//! Stiff problems and failure modes of the integrators on plain ODEs: a linear stiff system
//! with a known matrix-exponential solution, stiff Van der Pol, a finite-time blow-up, a
//! right-hand side that turns NaN, too-tight tolerances, and bit-identical restarts from a
//! saved integrator state.

use magpipe::solver::{Integrator, IntegratorState, Method, OdeSystem, SolverError, SystemError};

mod common;
use common::VanDerPol;

/// y' = A y with A = R diag(-1, -lambda) R^T, R a rotation by 0.6 rad:
/// y(t) = R diag(e^-t, e^(-lambda t)) R^T y0.
struct LinearStiff {
    lambda: f64,
}

impl LinearStiff {
    fn matrix(&self) -> [[f64; 2]; 2] {
        let (s, c) = 0.6f64.sin_cos();
        let (d1, d2) = (-1.0, -self.lambda);
        [[c * c * d1 + s * s * d2, c * s * (d1 - d2)], [c * s * (d1 - d2), s * s * d1 + c * c * d2]]
    }
    fn exact(&self, t: f64, y0: [f64; 2]) -> [f64; 2] {
        let (s, c) = 0.6f64.sin_cos();
        // z = R^T y0, scaled, then R z.
        let z = [c * y0[0] + s * y0[1], -s * y0[0] + c * y0[1]];
        let z = [z[0] * (-t).exp(), z[1] * (-self.lambda * t).exp()];
        [c * z[0] - s * z[1], s * z[0] + c * z[1]]
    }
}

impl OdeSystem for LinearStiff {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SystemError> {
        let a = self.matrix();
        dy[0] = a[0][0] * y[0] + a[0][1] * y[1];
        dy[1] = a[1][0] * y[0] + a[1][1] * y[1];
        Ok(())
    }
}

/// y' = y^2, y(0) = 1: y = 1 / (1 - t) blows up at t = 1.
struct BlowUp;

impl OdeSystem for BlowUp {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SystemError> {
        dy[0] = y[0] * y[0];
        Ok(())
    }
}

/// y' = 1 / sqrt(1 - y) (NaN past y = 1): y reaches 1 at t = 2/3, after which the right-hand
/// side is NaN.
struct NanPast;

impl OdeSystem for NanPast {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SystemError> {
        dy[0] = 1.0 / (1.0 - y[0]).sqrt();
        Ok(())
    }
}

fn all_adaptive(rtol: f64) -> Vec<Method> {
    let atol = rtol * 1e-2;
    vec![Method::Dopri5 { rtol, atol }, Method::Dop853 { rtol, atol }, Method::Radau5 { rtol, atol }, Method::Auto { rtol, atol }]
}

#[test]
fn linear_stiff_system_radau_and_auto_accurate_and_cheap() {
    // Eigenvalues -1 and -1e4, t in [0, 10]; y0 = (1, 1). Error tolerance 1e-5 absolute.
    let sys = LinearStiff { lambda: 1e4 };
    let y0 = [1.0, 1.0];
    let exact = sys.exact(10.0, y0);
    let mid = sys.exact(0.5, y0);
    for m in [Method::Radau5 { rtol: 1e-6, atol: 1e-8 }, Method::Auto { rtol: 1e-6, atol: 1e-8 }] {
        let mut integ = Integrator::new(m, 2).unwrap();
        let (mut t, mut y) = (0.0, y0.to_vec());
        integ.advance(&mut LinearStiff { lambda: 1e4 }, &mut t, &mut y, 0.5).unwrap();
        assert!((y[0] - mid[0]).abs() < 1e-5 && (y[1] - mid[1]).abs() < 1e-5, "{m:?} at 0.5: {y:?} vs {mid:?}");
        integ.advance(&mut LinearStiff { lambda: 1e4 }, &mut t, &mut y, 10.0).unwrap();
        let err = (y[0] - exact[0]).abs().max((y[1] - exact[1]).abs());
        assert!(err < 1e-5, "{m:?}: error {err:.3e}");
        let s = integ.state.stats;
        // Explicit methods need >= 10 * 1e4 / 3.3 ~ 30000 steps here.
        assert!(s.rhs_calls < 5000, "{m:?}: {s:?}");
        if let Method::Auto { .. } = m {
            assert!(integ.state.stiff, "auto must have switched to the implicit method");
        }
    }
    // DOPRI5 is stable only through its step control: many steps, but still accurate.
    let mut integ = Integrator::new(Method::Dopri5 { rtol: 1e-6, atol: 1e-8 }, 2).unwrap();
    let (mut t, mut y) = (0.0, y0.to_vec());
    integ.advance(&mut LinearStiff { lambda: 1e4 }, &mut t, &mut y, 10.0).unwrap();
    assert!((y[0] - exact[0]).abs() < 1e-5);
    assert!(integ.state.stats.accepted > 20_000, "{:?}", integ.state.stats);
}

#[test]
fn rk4_past_its_stability_limit_fails_loudly() {
    // h = 0.01 with lambda = 1e4: h lambda = 100 >> 2.8.
    let mut integ = Integrator::new(Method::Rk4 { step: 0.01 }, 2).unwrap();
    let (mut t, mut y) = (0.0, vec![1.0, 1.0]);
    let r = integ.advance(&mut LinearStiff { lambda: 1e4 }, &mut t, &mut y, 1.0);
    match r {
        Err(SolverError::Unstable { h_rho, h_max, .. }) => {
            assert!((h_rho - 100.0).abs() < 5.0, "h rho = {h_rho}");
            assert!((h_max - 2.78e-4).abs() < 2e-5, "h_max = {h_max}");
        }
        other => panic!("expected Unstable, got {other:?}"),
    }
    assert!(y.iter().all(|v| v.is_finite()));
    // Inside the limit (h = 2e-4, h lambda = 2) it runs and is accurate.
    let mut integ = Integrator::new(Method::Rk4 { step: 2e-4 }, 2).unwrap();
    let (mut t, mut y) = (0.0, vec![1.0, 1.0]);
    integ.advance(&mut LinearStiff { lambda: 1e4 }, &mut t, &mut y, 1.0).unwrap();
    let e = LinearStiff { lambda: 1e4 }.exact(1.0, [1.0, 1.0]);
    assert!((y[0] - e[0]).abs() < 1e-8 && (y[1] - e[1]).abs() < 1e-8);
}

#[test]
fn stiff_van_der_pol_radau_completes_and_agrees_with_tight_run() {
    // eps = 1000 over t in [0, 2000] (more than one relaxation period, ~ (3 - 2 ln 2) eps).
    let run = |m: Method| {
        let mut integ = Integrator::new(m, 2).unwrap();
        let (mut t, mut y) = (0.0, vec![2.0, 0.0]);
        let mut xmax: f64 = 0.0;
        for k in 1..=20 {
            integ.advance(&mut VanDerPol { eps: 1000.0 }, &mut t, &mut y, 100.0 * k as f64).unwrap();
            xmax = xmax.max(y[0].abs());
        }
        (y, xmax, integ.state.stats)
    };
    let (y_ref, _, _) = run(Method::Radau5 { rtol: 1e-10, atol: 1e-12 });
    let (y, xmax, s) = run(Method::Radau5 { rtol: 1e-6, atol: 1e-8 });
    assert!((y[0] - y_ref[0]).abs() < 1e-3, "{y:?} vs {y_ref:?}");
    // The relaxation oscillation stays within |x| <= 2.02.
    assert!(xmax < 2.02, "max |x| = {xmax}");
    assert!(s.accepted < 3000, "{s:?}");
    let (y_auto, _, _) = run(Method::Auto { rtol: 1e-6, atol: 1e-8 });
    assert!((y_auto[0] - y_ref[0]).abs() < 1e-3, "{y_auto:?} vs {y_ref:?}");
}

#[test]
fn finite_time_blow_up_is_a_typed_error_never_nan() {
    for m in all_adaptive(1e-6) {
        let mut integ = Integrator::new(m, 1).unwrap();
        let (mut t, mut y) = (0.0, vec![1.0]);
        let r = integ.advance(&mut BlowUp, &mut t, &mut y, 2.0);
        match r {
            Err(SolverError::StepUnderflow { t: tf, .. }) | Err(SolverError::NewtonFailure { t: tf, .. }) => {
                assert!((tf - 1.0).abs() < 1e-3, "{m:?} stopped at {tf}");
            }
            Err(SolverError::NonFinite { t: tf }) => assert!(tf <= 1.0 + 1e-3, "{m:?}"),
            other => panic!("{m:?}: expected a typed error, got {other:?}"),
        }
        assert!(y[0].is_finite() && t <= 1.0 + 1e-3, "{m:?}: y = {y:?} at t = {t}");
    }
}

#[test]
fn nan_right_hand_side_stops_with_an_error() {
    for m in all_adaptive(1e-6) {
        let mut integ = Integrator::new(m, 1).unwrap();
        let (mut t, mut y) = (0.0, vec![0.0]);
        let r = integ.advance(&mut NanPast, &mut t, &mut y, 1.0);
        assert!(r.is_err(), "{m:?}: {r:?}");
        assert!(y[0].is_finite() && y[0] <= 1.0 && t <= 2.0 / 3.0 + 1e-6, "{m:?}: y = {y:?} at {t}");
    }
}

#[test]
fn tolerance_tighter_than_double_precision_is_refused() {
    for solver in [0, 2, 3, 4] {
        assert!(matches!(Method::from_settings(solver, 1e-16, 0.01), Err(SolverError::InvalidSetting(_))));
        assert!(matches!(Method::from_settings(solver, f64::NAN, 0.01), Err(SolverError::InvalidSetting(_))));
        assert!(Method::from_settings(solver, 1e-14, 0.01).is_ok());
    }
    assert!(matches!(Method::from_settings(1, 1e-6, 0.0), Err(SolverError::InvalidSetting(_))));
    assert!(matches!(Method::from_settings(5, 1e-6, 0.01), Err(SolverError::InvalidSetting(_))));
    assert!(matches!(Integrator::new(Method::Dopri5 { rtol: 1e-16, atol: 1e-18 }, 2), Err(SolverError::InvalidSetting(_))));
    assert_eq!(Method::from_settings(3, 1e-6, 0.01).unwrap(), Method::Radau5 { rtol: 1e-6, atol: 1e-8 });
    assert_eq!(Method::from_settings(4, 1e-6, 0.01).unwrap(), Method::Dop853 { rtol: 1e-6, atol: 1e-8 });
    assert_eq!(Method::from_settings(0, 1e-6, 0.01).unwrap(), Method::Auto { rtol: 1e-6, atol: 1e-8 });
}

#[test]
fn restart_from_saved_state_is_bit_identical() {
    // Van der Pol eps = 5 in 40 calls of 0.5; save after 15 calls (through serde), restore
    // into a fresh integrator, continue: identical to the uninterrupted run, for every method.
    // The linear stiff system checks the same for auto across its switch to Radau.
    let mut methods = all_adaptive(1e-7);
    methods.push(Method::Rk4 { step: 0.01 });
    for m in methods {
        for stiff in [false, true] {
            let mk = || -> Box<dyn OdeSystem> {
                if stiff {
                    Box::new(LinearStiff { lambda: 1e4 })
                } else {
                    Box::new(VanDerPol { eps: 5.0 })
                }
            };
            if stiff && matches!(m, Method::Rk4 { .. }) {
                continue;
            }
            let dt = if stiff { 0.01 } else { 0.5 };
            let mut a = Integrator::new(m, 2).unwrap();
            let (mut ta, mut ya) = (0.0, vec![2.0, 0.0]);
            let mut sys = mk();
            let mut saved: Option<(f64, Vec<f64>, String)> = None;
            for k in 1..=40 {
                a.advance(sys.as_mut(), &mut ta, &mut ya, k as f64 * dt).unwrap();
                if k == 15 {
                    saved = Some((ta, ya.clone(), serde_json_like(&a.state)));
                }
            }
            let (tb0, yb0, st) = saved.unwrap();
            let mut b = Integrator::new(m, 2).unwrap();
            b.state = parse_state(&st);
            let (mut tb, mut yb) = (tb0, yb0);
            let mut sys = mk();
            for k in 16..=40 {
                b.advance(sys.as_mut(), &mut tb, &mut yb, k as f64 * dt).unwrap();
            }
            assert_eq!(ya, yb, "{m:?} stiff={stiff}: restart differs");
            assert_eq!(a.state, b.state, "{m:?} stiff={stiff}");
            if stiff && matches!(m, Method::Auto { .. }) {
                assert!(a.state.stiff);
            }
        }
    }
}

/// Round trip of the integrator state through postcard (the FMU's serialisation).
fn serde_json_like(s: &IntegratorState) -> String {
    let bytes = postcard::to_stdvec(s).unwrap();
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn parse_state(hex: &str) -> IntegratorState {
    let bytes: Vec<u8> = (0..hex.len() / 2).map(|i| u8::from_str_radix(&hex[2 * i..2 * i + 2], 16).unwrap()).collect();
    postcard::from_bytes(&bytes).unwrap()
}

/// q'' = -K q - C q' as y = (q, p) with K = R diag(k) R^T, C = R diag(c) R^T, R a rotation by
/// 0.6 rad: a lightly damped slow mode (k 1, c 0.1) and a stiff overdamped one (k 1e4, c 1e3,
/// eigenvalues about -10 and -990); `second` says whether it declares its second-order form.
struct DampedPair {
    second: bool,
}

const PAIR_K: [f64; 2] = [1.0, 1e4];
const PAIR_C: [f64; 2] = [0.1, 1e3];

fn rotate(v: [f64; 2], back: bool) -> [f64; 2] {
    let (s, c) = 0.6f64.sin_cos();
    let s = if back { -s } else { s };
    [c * v[0] - s * v[1], s * v[0] + c * v[1]]
}

/// x'' + c x' + k x = 0 from (x0, v0): the closed form of each mode.
fn damped_mode(k: f64, c: f64, x0: f64, v0: f64, t: f64) -> f64 {
    let disc = c * c - 4.0 * k;
    if disc < 0.0 {
        let w = (-disc).sqrt() / 2.0;
        (-c * t / 2.0).exp() * (x0 * (w * t).cos() + (v0 + c * x0 / 2.0) / w * (w * t).sin())
    } else {
        let (r1, r2) = ((-c + disc.sqrt()) / 2.0, (-c - disc.sqrt()) / 2.0);
        let b = (v0 - r1 * x0) / (r2 - r1);
        (x0 - b) * (r1 * t).exp() + b * (r2 * t).exp()
    }
}

impl DampedPair {
    fn apply(m: &[f64; 2], v: &[f64]) -> [f64; 2] {
        let z = rotate([v[0], v[1]], true);
        rotate([m[0] * z[0], m[1] * z[1]], false)
    }
}

impl OdeSystem for DampedPair {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SystemError> {
        let (kq, cp) = (Self::apply(&PAIR_K, &y[..2]), Self::apply(&PAIR_C, &y[2..]));
        dy[..2].copy_from_slice(&y[2..]);
        dy[2] = -kq[0] - cp[0];
        dy[3] = -kq[1] - cp[1];
        Ok(())
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut nalgebra::DMatrix<f64>) -> Result<bool, SystemError> {
        jac.fill(0.0);
        for j in 0..2 {
            let mut e = [0.0; 2];
            e[j] = 1.0;
            let (kq, cp) = (Self::apply(&PAIR_K, &e), Self::apply(&PAIR_C, &e));
            jac[(j, 2 + j)] = 1.0;
            for i in 0..2 {
                jac[(2 + i, j)] = -kq[i];
                jac[(2 + i, 2 + j)] = -cp[i];
            }
        }
        Ok(true)
    }
    fn second_order(&self) -> bool {
        self.second
    }
}

#[test]
fn radau_second_order_reduction_matches_the_full_system_and_the_closed_form() {
    let (q0, p0) = ([1.0, 0.5], [0.0, -2.0]);
    let (zq, zp) = (rotate(q0, true), rotate(p0, true));
    let t_end = 10.0;
    let modal = [0, 1].map(|i| damped_mode(PAIR_K[i], PAIR_C[i], zq[i], zp[i], t_end));
    let exact = rotate(modal, false);
    let mut runs = Vec::new();
    for second in [false, true] {
        let mut integ = Integrator::new(Method::Radau5 { rtol: 1e-8, atol: 1e-10 }, 4).unwrap();
        let (mut t, mut y) = (0.0, vec![q0[0], q0[1], p0[0], p0[1]]);
        integ.advance(&mut DampedPair { second }, &mut t, &mut y, t_end).unwrap();
        let err = (y[0] - exact[0]).abs().max((y[1] - exact[1]).abs());
        assert!(err < 1e-7, "second order {second}: error {err:.3e} against the closed form");
        assert!(integ.state.stats.accepted < 2000, "the stiff mode must not limit the step: {:?}", integ.state.stats);
        runs.push((y, integ.state.stats.accepted));
    }
    // Same method, same steps: the reduced solve differs from the full one only by round-off.
    let diff = runs[0].0.iter().zip(&runs[1].0).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(diff < 1e-10, "reduced and full iteration matrices disagree by {diff:.3e}");
    assert!(runs[0].1.abs_diff(runs[1].1) <= 2, "steps {} vs {}", runs[0].1, runs[1].1);
}
