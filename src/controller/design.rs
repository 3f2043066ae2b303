//! The tip-tracking controller's design from the pipe's linearisation (docs/control.md): the
//! model in seconds and the FMU's units ([`crate::model::control::StateSpace::in_seconds`]),
//! the field inputs (Ba, alpha) held over each sample of h seconds (zero-order hold), an
//! optional first-order coil lag on both, an integrator of the tip error, and
//!
//! - the LQI gain `K` of `z+ = Aa z + Ba du` with `z = (x, integral of (r - eta1))`,
//!   `Aa = [[Ad, 0], [-h c_eta1, 1]]`, minimising `sum z^T Q z + du^T R du` with Bryson's weights
//!   ([`Weights`]): `Q = blockdiag(C^T diag(0, 1/s_eta1^2, 0) C + s_states I, 1/s_integral^2)`,
//!   `R = diag(1/s_Ba^2, 1/s_alpha^2)`;
//! - the steady Kalman gain `L = Ad P C^T (C P C^T + V)^-1` of the predictor, `P` the DARE
//!   solution of `(Ad^T, C^T, W, V)`, with process noise through the inputs
//!   (`W = Bd diag(0.005^2, 0.05^2) Bd^T + 1e-8 I`) and measurement noise `V = 1e-8 I`.

use nalgebra::{DMatrix, DVector};

use super::riccati::{solve_dare, RiccatiError};
use crate::model::control::StateSpace;

/// Scales of the LQI's cost (Bryson's rule: each term over its scale squared).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights {
    /// The tip error eta1 - r (fractions of L).
    pub eta1: f64,
    /// Its integral (s).
    pub integral: f64,
    /// The field magnitude Ba (T).
    pub ba: f64,
    /// The field angle alpha (rad).
    pub alpha: f64,
    /// The mild weight on every state of the design model.
    pub states: f64,
}

impl Weights {
    /// examples/control_tracking.py's weights.
    pub const DEFAULT: Weights = Weights { eta1: 0.01, integral: 0.004, ba: 0.01, alpha: 0.3, states: 1e-2 };
}

/// Why the controller cannot be designed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DesignError {
    /// A weight or the sample time is not finite and positive (or the coil lag negative).
    #[error("{name} = {value} must be finite and {requirement}")]
    Setting { name: &'static str, value: f64, requirement: &'static str },
    /// The LQI's Riccati equation has no stabilising solution.
    #[error("the tip-tracking gain: {0}")]
    Control(RiccatiError),
    /// The Kalman filter's Riccati equation has no stabilising solution.
    #[error("the estimator gain: {0}")]
    Estimator(RiccatiError),
}

/// Zero-order-hold discretisation of `x' = A x + B u` over h: `(Ad, Bd)` from
/// `exp([[A, B], [0, 0]] h)`.
pub fn zero_order_hold(a: &DMatrix<f64>, b: &DMatrix<f64>, h: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, m) = (a.nrows(), b.ncols());
    let mut big = DMatrix::zeros(n + m, n + m);
    big.view_mut((0, 0), (n, n)).copy_from(&(a * h));
    big.view_mut((0, n), (n, m)).copy_from(&(b * h));
    let e = big.exp();
    (e.view((0, 0), (n, n)).into_owned(), e.view((0, n), (n, m)).into_owned())
}

/// `(A, B, C)` with a first-order lag of `tau` seconds on every input (the coil's): the field the
/// pipe feels follows the command as `da/dt = (c - a) / tau`; the lag states are appended.
/// `tau = 0` returns the model unchanged.
pub fn with_actuator_lag(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>, tau: f64) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    if tau <= 0.0 {
        return (a.clone(), b.clone(), c.clone());
    }
    let (n, m, p) = (a.nrows(), b.ncols(), c.nrows());
    let mut aa = DMatrix::zeros(n + m, n + m);
    aa.view_mut((0, 0), (n, n)).copy_from(a);
    aa.view_mut((0, n), (n, m)).copy_from(b);
    let mut ba = DMatrix::zeros(n + m, m);
    for j in 0..m {
        aa[(n + j, n + j)] = -1.0 / tau;
        ba[(n + j, j)] = 1.0 / tau;
    }
    let mut ca = DMatrix::zeros(p, n + m);
    ca.view_mut((0, 0), (p, n)).copy_from(c);
    (aa, ba, ca)
}

/// The designed tip tracker: its discrete model and gains.
#[derive(Debug, Clone, PartialEq)]
pub struct TipTrackerDesign {
    /// Sample time (s).
    pub h: f64,
    /// Discrete design model `x+ = Ad x + Bd du`, `dy = C x` (with the lag states, if any).
    pub ad: DMatrix<f64>,
    pub bd: DMatrix<f64>,
    pub c: DMatrix<f64>,
    /// LQI gain (2 x (n + 1)): `du = -K (x, z)`.
    pub k: DMatrix<f64>,
    /// Kalman predictor gain (n x 3).
    pub l: DMatrix<f64>,
    /// The operating point: the field (Ba, alpha) and the outputs (zeta1, eta1, theta1).
    pub u_s: [f64; 2],
    pub y_s: DVector<f64>,
    /// The largest modulus of the closed loop's and the estimator's eigenvalues (below 1).
    pub closed_loop_radius: f64,
    pub estimator_radius: f64,
}

/// `value` finite and positive, or the error naming the setting.
fn positive(name: &'static str, value: f64) -> Result<(), DesignError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(DesignError::Setting { name, value, requirement: "positive" })
    }
}

impl TipTrackerDesign {
    /// The design about the operating point of `ss` (in seconds and the FMU's units: inputs
    /// (v, Ba, alpha), outputs (zeta1, eta1, theta1)), at the field `u_s` = (Ba, alpha), sample
    /// time `h` and coil lag `coil_tau` (s, 0 for none).
    pub fn new(ss: &StateSpace, u_s: [f64; 2], h: f64, coil_tau: f64, w: &Weights) -> Result<TipTrackerDesign, DesignError> {
        positive("sample_time", h)?;
        for (name, value) in [
            ("weight_eta1", w.eta1),
            ("weight_integral", w.integral),
            ("weight_Ba", w.ba),
            ("weight_alpha", w.alpha),
            ("weight_states", w.states),
        ] {
            positive(name, value)?;
        }
        if !(coil_tau.is_finite() && coil_tau >= 0.0) {
            return Err(DesignError::Setting { name: "coil_time_constant", value: coil_tau, requirement: ">= 0" });
        }
        let field = ss.b.columns(1, 2).into_owned();
        let (a, b, c) = with_actuator_lag(&ss.a, &field, &ss.c, coil_tau);
        let (ad, bd) = zero_order_hold(&a, &b, h);
        let (n, m) = (ad.nrows(), bd.ncols());
        let c_eta = c.row(1).into_owned();
        let mut aa = DMatrix::zeros(n + 1, n + 1);
        aa.view_mut((0, 0), (n, n)).copy_from(&ad);
        aa.view_mut((n, 0), (1, n)).copy_from(&(-h * &c_eta));
        aa[(n, n)] = 1.0;
        let mut ba = DMatrix::zeros(n + 1, m);
        ba.view_mut((0, 0), (n, m)).copy_from(&bd);
        let mut q = DMatrix::zeros(n + 1, n + 1);
        let qx = c_eta.transpose() * &c_eta / (w.eta1 * w.eta1) + DMatrix::identity(n, n) * w.states;
        q.view_mut((0, 0), (n, n)).copy_from(&qx);
        q[(n, n)] = 1.0 / (w.integral * w.integral);
        let r = DMatrix::from_diagonal(&DVector::from_row_slice(&[1.0 / (w.ba * w.ba), 1.0 / (w.alpha * w.alpha)]));
        let (_, k) = solve_dare(&aa, &ba, &q, &r).map_err(DesignError::Control)?;
        let noise = DMatrix::from_diagonal(&DVector::from_row_slice(&[0.005f64.powi(2), 0.05f64.powi(2)]));
        let wn = &bd * noise * bd.transpose() + DMatrix::identity(n, n) * 1e-8;
        let v = DMatrix::identity(3, 3) * 1e-8;
        let (pf, _) = solve_dare(&ad.transpose(), &c.transpose(), &wn, &v).map_err(DesignError::Estimator)?;
        let s = &c * &pf * c.transpose() + &v;
        // C P C^T + V is positive definite with V (the dual problem's input weight).
        let l = s.cholesky().ok_or(DesignError::Estimator(RiccatiError::InputWeight))?.solve(&(&c * &pf * ad.transpose())).transpose();
        let radius = |m: DMatrix<f64>| m.complex_eigenvalues().iter().map(|z| z.norm()).fold(0.0, f64::max);
        let closed_loop_radius = radius(&aa - &ba * &k);
        let estimator_radius = radius(&ad - &l * &c);
        Ok(TipTrackerDesign { h, ad, bd, c, k, l, u_s, y_s: DVector::from_column_slice(&ss.y_s), closed_loop_radius, estimator_radius })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Loads;

    /// A two-mode-like toy in the FMU's layout (states (q, dq/dt), inputs (v, Ba, alpha),
    /// outputs (zeta1, eta1, theta1)): a damped oscillator driven by Ba and alpha.
    fn toy(b_field: f64) -> StateSpace {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -4.0, -0.1]);
        let b = DMatrix::from_row_slice(2, 3, &[0.0, 0.0, 0.0, 0.5, b_field, b_field]);
        let c = DMatrix::from_row_slice(3, 2, &[0.1, 0.0, 1.0, 0.0, 0.5, 0.0]);
        StateSpace {
            loads: Loads::steady(1.0, 1.0, 0.5),
            q_s: vec![0.1],
            y_s: vec![0.0, 0.2, 0.1],
            a,
            b,
            e: DVector::zeros(2),
            c,
            d: DMatrix::zeros(3, 3),
        }
    }

    #[test]
    fn bad_settings_and_an_unstabilisable_model_are_errors_with_their_names() {
        let ss = toy(1.0);
        let ok = TipTrackerDesign::new(&ss, [0.0, 0.5], 0.01, 0.0, &Weights::DEFAULT).unwrap();
        assert!(ok.closed_loop_radius < 1.0 && ok.estimator_radius < 1.0);
        let e = TipTrackerDesign::new(&ss, [0.0, 0.5], f64::NAN, 0.0, &Weights::DEFAULT).unwrap_err();
        assert!(matches!(e, DesignError::Setting { name: "sample_time", .. }), "{e}");
        let e = TipTrackerDesign::new(&ss, [0.0, 0.5], 0.01, 0.0, &Weights { ba: -1.0, ..Weights::DEFAULT }).unwrap_err();
        assert_eq!(e.to_string(), "weight_Ba = -1 must be finite and positive");
        let e = TipTrackerDesign::new(&ss, [0.0, 0.5], 0.01, -0.2, &Weights::DEFAULT).unwrap_err();
        assert!(matches!(e, DesignError::Setting { name: "coil_time_constant", .. }), "{e}");
        // The field does not reach the pipe: the integrator of the tip error is not stabilisable.
        let e = TipTrackerDesign::new(&toy(0.0), [0.0, 0.5], 0.01, 0.0, &Weights::DEFAULT).unwrap_err();
        assert!(matches!(e, DesignError::Control(_)), "{e}");
    }

    /// The zero-order hold of `x' = -x + u` over h is `(e^-h, 1 - e^-h)`; the coil lag adds a
    /// state that follows the command with its time constant.
    #[test]
    fn the_zero_order_hold_and_the_coil_lag_have_their_closed_forms() {
        let (ad, bd) = zero_order_hold(&DMatrix::from_element(1, 1, -1.0), &DMatrix::from_element(1, 1, 1.0), 0.3);
        assert!((ad[(0, 0)] - (-0.3f64).exp()).abs() < 1e-15 && (bd[(0, 0)] - (1.0 - (-0.3f64).exp())).abs() < 1e-15);
        let (a, b, c) = with_actuator_lag(
            &DMatrix::from_element(1, 1, -1.0),
            &DMatrix::from_element(1, 1, 2.0),
            &DMatrix::from_element(1, 1, 1.0),
            0.5,
        );
        assert_eq!(a, DMatrix::from_row_slice(2, 2, &[-1.0, 2.0, 0.0, -2.0]));
        assert_eq!(b, DMatrix::from_row_slice(2, 1, &[0.0, 2.0]));
        assert_eq!(c, DMatrix::from_row_slice(1, 2, &[1.0, 0.0]));
    }
}
