//! Verification of the integrators on problems with known solutions, and their observed
//! order of convergence (fitted slope of log error against log work within +-0.3 of the
//! nominal order).

use magpipe::solver::{Integrator, Method, OdeSystem, SolverError, SystemError};

mod common;
use common::VanDerPol;

/// x'' = -w^2 x as y = [x, x'].
struct Harmonic {
    w: f64,
}

impl OdeSystem for Harmonic {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SystemError> {
        dy[0] = y[1];
        dy[1] = -self.w * self.w * y[0];
        Ok(())
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut nalgebra::DMatrix<f64>) -> Result<bool, SystemError> {
        jac.fill(0.0);
        jac[(0, 1)] = 1.0;
        jac[(1, 0)] = -self.w * self.w;
        Ok(true)
    }
}

fn solve(sys: &mut dyn OdeSystem, method: Method, y0: &[f64], t_end: f64) -> Result<(Vec<f64>, u64, u64), SolverError> {
    let mut integ = Integrator::new(method, y0.len())?;
    let mut y = y0.to_vec();
    let mut t = 0.0;
    let s = integ.advance(sys, &mut t, &mut y, t_end)?;
    assert_eq!(t, t_end);
    Ok((y, s.accepted + s.rejected, s.rhs_calls))
}

fn adaptive(name: &str, rtol: f64) -> Method {
    let atol = rtol * 1e-2;
    match name {
        "dopri5" => Method::Dopri5 { rtol, atol },
        "dop853" => Method::Dop853 { rtol, atol },
        "radau5" => Method::Radau5 { rtol, atol },
        "auto" => Method::Auto { rtol, atol },
        _ => unreachable!(),
    }
}

/// Least-squares slope of log(err) against log(x).
fn slope(x: &[f64], e: &[f64]) -> f64 {
    let lx: Vec<f64> = x.iter().map(|v| v.ln()).collect();
    let le: Vec<f64> = e.iter().map(|v| v.ln()).collect();
    let n = lx.len() as f64;
    let (mx, me) = (lx.iter().sum::<f64>() / n, le.iter().sum::<f64>() / n);
    let num: f64 = lx.iter().zip(&le).map(|(a, b)| (a - mx) * (b - me)).sum();
    let den: f64 = lx.iter().map(|a| (a - mx).powi(2)).sum();
    num / den
}

#[test]
fn harmonic_oscillator_matches_cos_sin() {
    // x = cos(w t), x' = -w sin(w t) over 5 periods of w = 2.
    let (w, t_end) = (2.0, 5.0 * std::f64::consts::PI);
    let exact = [(w * t_end).cos(), -w * (w * t_end).sin()];
    let cases: [(Method, f64); 5] = [
        (Method::Rk4 { step: 1e-3 }, 1e-9),
        (Method::Dopri5 { rtol: 1e-10, atol: 1e-12 }, 1e-8),
        (Method::Dop853 { rtol: 1e-10, atol: 1e-12 }, 1e-8),
        (Method::Radau5 { rtol: 1e-10, atol: 1e-12 }, 1e-8),
        (Method::Auto { rtol: 1e-10, atol: 1e-12 }, 1e-8),
    ];
    for (m, tol) in cases {
        let (y, _, _) = solve(&mut Harmonic { w }, m, &[1.0, 0.0], t_end).unwrap();
        let err = (y[0] - exact[0]).abs().max((y[1] - exact[1]).abs() / w);
        assert!(err < tol, "{m:?}: error {err:.3e} > {tol:.1e}");
    }
}

#[test]
fn van_der_pol_agrees_with_tight_reference() {
    // eps = 1 over three periods (T = 6.6633): the tight DOP853 and Radau runs, independent
    // methods, must agree to 1e-9; each method at rtol 1e-7 within 1e-5 of them.
    let t_end = 20.0;
    let y0 = [2.0, 0.0];
    let (r1, _, _) = solve(&mut VanDerPol { eps: 1.0 }, Method::Dop853 { rtol: 1e-13, atol: 1e-15 }, &y0, t_end).unwrap();
    let (r2, _, _) = solve(&mut VanDerPol { eps: 1.0 }, Method::Radau5 { rtol: 1e-12, atol: 1e-14 }, &y0, t_end).unwrap();
    let d = (r1[0] - r2[0]).abs().max((r1[1] - r2[1]).abs());
    assert!(d < 1e-9, "references disagree by {d:.3e}");
    for name in ["dopri5", "dop853", "radau5", "auto"] {
        let (y, _, _) = solve(&mut VanDerPol { eps: 1.0 }, adaptive(name, 1e-7), &y0, t_end).unwrap();
        let err = (y[0] - r1[0]).abs().max((y[1] - r1[1]).abs());
        assert!(err < 1e-5, "{name}: error {err:.3e}");
    }
    let (y, _, _) = solve(&mut VanDerPol { eps: 1.0 }, Method::Rk4 { step: 1e-3 }, &y0, t_end).unwrap();
    let err = (y[0] - r1[0]).abs().max((y[1] - r1[1]).abs());
    assert!(err < 1e-8, "rk4: error {err:.3e}");
}

#[test]
fn rk4_observed_order_is_four() {
    // Fixed steps h = 0.1 / 2^k on the oscillator, w = 1, t in [0, 10].
    let t_end = 10.0;
    let (mut hs, mut es) = (vec![], vec![]);
    for k in 0..5 {
        let h = 0.1 / 2f64.powi(k);
        let (y, _, _) = solve(&mut Harmonic { w: 1.0 }, Method::Rk4 { step: h }, &[1.0, 0.0], t_end).unwrap();
        hs.push(h);
        es.push((y[0] - t_end.cos()).abs().max((y[1] + t_end.sin()).abs()));
    }
    let p = slope(&hs, &es);
    assert!((p - 4.0).abs() < 0.3, "RK4 observed order {p:.2}");
}

/// Observed order with fixed steps: each call advances one step h (the proposed step is set
/// to h and every step is accepted: atol = 1e10), on the oscillator w = 1, t in [0, 14], with
/// an analytic Jacobian (exact for this linear problem, so Radau's Newton iteration converges
/// to round-off).
fn fixed_step_order(name: &str, hs: &[f64]) -> f64 {
    let t_end = 14.0;
    let mut es = vec![];
    for &h in hs {
        let m = match name {
            "dopri5" => Method::Dopri5 { rtol: 1.0, atol: 1e10 },
            "dop853" => Method::Dop853 { rtol: 1.0, atol: 1e10 },
            "radau5" => Method::Radau5 { rtol: 1.0, atol: 1e10 },
            _ => unreachable!(),
        };
        let mut integ = Integrator::new(m, 2).unwrap();
        let mut sys = Harmonic { w: 1.0 };
        let (mut t, mut y) = (0.0, vec![1.0, 0.0]);
        let steps = (t_end / h).round() as usize;
        for k in 0..steps {
            integ.state.h_next = h;
            integ.advance(&mut sys, &mut t, &mut y, (k + 1) as f64 * h).unwrap();
        }
        assert_eq!(integ.state.stats.accepted as usize, steps, "{name}: one accepted step per call");
        es.push((y[0] - t.cos()).abs().max((y[1] + t.sin()).abs()));
    }
    let p = slope(hs, &es);
    eprintln!("{name}: h {hs:?} errors {es:?} observed order {p:.3}");
    p
}

#[test]
fn dopri5_observed_order_is_five() {
    let p = fixed_step_order("dopri5", &[0.2, 0.1, 0.05, 0.025]);
    assert!((p - 5.0).abs() < 0.3, "DOPRI5 observed order {p:.2}");
}

#[test]
fn dop853_observed_order_is_eight() {
    let p = fixed_step_order("dop853", &[1.0, 0.7, 0.5, 0.35]);
    assert!((p - 8.0).abs() < 0.3, "DOP853 observed order {p:.2}");
}

#[test]
fn radau5_observed_order_is_five() {
    let p = fixed_step_order("radau5", &[0.2, 0.1, 0.05, 0.025]);
    assert!((p - 5.0).abs() < 0.3, "Radau IIA observed order {p:.2}");
}

/// The continuous output inside a step, against cos/sin: one step [0, h] of each method with
/// the proposed step h (every step accepted: atol = 1e10), then a call ending a third into
/// the next step [h, 2h], served by that step's continuous output. Its error is the
/// interpolant's local error O(h^(q+1)) (the step's start is more accurate): q = 4 for DOPRI5
/// (Hairer's continuous extension), 7 for DOP853, 3 for RK4 (cubic Hermite) and for Radau
/// (the collocation polynomial); the fitted slopes are asserted within 0.5 of q + 1.
#[test]
fn continuous_outputs_have_their_order() {
    for (name, q) in [("rk4", 3.0), ("dopri5", 4.0), ("dop853", 7.0), ("radau5", 3.0)] {
        let hs: &[f64] = if name == "dop853" { &[0.8, 0.6, 0.45, 0.35] } else { &[0.2, 0.1, 0.05, 0.025] };
        let mut es = vec![];
        for &h in hs {
            let m = match name {
                "rk4" => Method::Rk4 { step: h },
                "dopri5" => Method::Dopri5 { rtol: 1.0, atol: 1e10 },
                "dop853" => Method::Dop853 { rtol: 1.0, atol: 1e10 },
                _ => Method::Radau5 { rtol: 1.0, atol: 1e10 },
            };
            let mut integ = Integrator::new(m, 2).unwrap();
            let mut sys = Harmonic { w: 1.0 };
            let (mut t, mut y) = (0.0, vec![1.0, 0.0]);
            integ.state.h_next = h;
            integ.advance(&mut sys, &mut t, &mut y, h).unwrap();
            integ.state.h_next = h;
            let t_out = h + h / 3.0;
            integ.advance(&mut sys, &mut t, &mut y, t_out).unwrap();
            let last = integ.state.step.as_ref().unwrap();
            assert!(last.t > t_out && last.dense.is_some(), "{name}: served from the step [h, 2h]");
            assert_eq!(integ.state.stats.accepted, 2, "{name}: two steps");
            es.push((y[0] - t_out.cos()).abs().max((y[1] + t_out.sin()).abs()));
        }
        let p = slope(hs, &es);
        eprintln!("{name}: continuous output errors {es:?}, slope {p:.2}");
        assert!((p - (q + 1.0)).abs() < 0.5, "{name}: continuous output error slope {p:.2}, expected {}", q + 1.0);
    }
}

/// A caller that changes y between calls (without telling the integrator) gets a fresh start
/// from its y, not the continuation of the integrator's own last step.
#[test]
fn a_changed_state_between_calls_starts_afresh() {
    let m = Method::Dop853 { rtol: 1e-10, atol: 1e-12 };
    let mut integ = Integrator::new(m, 2).unwrap();
    let mut sys = Harmonic { w: 1.0 };
    let (mut t, mut y) = (0.0, vec![1.0, 0.0]);
    integ.advance(&mut sys, &mut t, &mut y, 0.3).unwrap();
    assert!(integ.state.step.as_ref().is_some_and(|s| s.t > 0.3), "the last step ends past the call");
    // Rotate the state by a quarter period's worth: the exact solution from there is known.
    let (c, s) = (0.4f64.cos(), 0.4f64.sin());
    let y_new = vec![c * y[0] + s * y[1], -s * y[0] + c * y[1]];
    let mut y2 = y_new.clone();
    integ.advance(&mut sys, &mut t, &mut y2, 1.0).unwrap();
    // x(t) = a cos(t - 0.3) + b sin(t - 0.3) from (a, b) at t = 0.3.
    let dt: f64 = 0.7;
    let exact = [y_new[0] * dt.cos() + y_new[1] * dt.sin(), -y_new[0] * dt.sin() + y_new[1] * dt.cos()];
    let err = (y2[0] - exact[0]).abs().max((y2[1] - exact[1]).abs());
    assert!(err < 1e-8, "continued from the changed state: error {err:.3e}");
}
