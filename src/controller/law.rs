//! The tip tracker's discrete-time law (docs/control.md): at each sample the Kalman predictor's
//! estimate `x` of the design model's state, the integral `z` of the tip error, the command
//! `u = u_s - K (x, z)` clipped to the actuator limits, with anti-windup (the integral stops
//! while a command is held at a limit and the error would push it further), and the estimate
//! advanced with the command actually applied: `x+ = Ad x + Bd (u_applied - u_s) + L (dy - C x)`.

use nalgebra::DVector;

use super::design::TipTrackerDesign;

/// The actuator limits of the field command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// Lower and upper bounds of (Ba, alpha) in (T, rad).
    pub lower: [f64; 2],
    pub upper: [f64; 2],
}

/// The controller's state between samples.
#[derive(Debug, Clone, PartialEq)]
pub struct TipTracker {
    pub design: TipTrackerDesign,
    pub limits: Limits,
    /// The estimate of the design model's state (deviation from the operating point).
    pub x: DVector<f64>,
    /// The integral of (r - eta1) (s).
    pub z: f64,
}

/// numpy's sign: -1, 0 or 1.
fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

impl TipTracker {
    /// The tracker at the operating point (zero estimate and integral).
    pub fn new(design: TipTrackerDesign, limits: Limits) -> TipTracker {
        let n = design.ad.nrows();
        TipTracker { design, limits, x: DVector::zeros(n), z: 0.0 }
    }

    /// One sample: the measured (zeta1, eta1, theta1) and the set point `r` of eta1 give the
    /// field command (Ba, alpha) to hold over the next h seconds.
    pub fn update(&mut self, y: [f64; 3], r: f64) -> [f64; 2] {
        let d = &self.design;
        let n = self.x.len();
        let dy = DVector::from_row_slice(&y) - &d.y_s;
        let innovation = &dy - &d.c * &self.x;
        let e = r - y[1];
        let mut state = DVector::zeros(n + 1);
        state.rows_mut(0, n).copy_from(&self.x);
        state[n] = self.z;
        let du = -(&d.k * state);
        let u = [d.u_s[0] + du[0], d.u_s[1] + du[1]];
        let applied = [u[0].clamp(self.limits.lower[0], self.limits.upper[0]), u[1].clamp(self.limits.lower[1], self.limits.upper[1])];
        if applied == u || sign(e) != sign(self.z) {
            self.z += d.h * e;
        }
        let du_applied = DVector::from_row_slice(&[applied[0] - d.u_s[0], applied[1] - d.u_s[1]]);
        self.x = &d.ad * &self.x + &d.bd * du_applied + &d.l * innovation;
        applied
    }
}
