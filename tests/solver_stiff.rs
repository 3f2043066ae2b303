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
