//! Time integrators over a small [`OdeSystem`] trait; their state is plain, serializable data
//! so that an FMU state restores bit-identically. The solvers know nothing of the pipe.

pub mod dopri5;
pub mod rk4;

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A first-order system `y' = f(t, y)`.
pub trait OdeSystem {
    /// Dimension of y.
    fn dim(&self) -> usize;
    /// Evaluate `dy = f(t, y)`; an error stops the integration.
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Box<dyn std::error::Error + Send + Sync>>;
}

/// Why an integration stopped early.
#[derive(Debug, Error)]
pub enum SolverError {
    /// The right-hand side failed (its message is kept).
    #[error("right-hand side failed at t = {t}: {source}")]
    System { t: f64, source: Box<dyn std::error::Error + Send + Sync> },
    /// The adaptive step fell below the resolution of t.
    #[error("step size underflow at t = {t} (h = {h:.3e}): the problem is too stiff or singular for this method")]
    StepUnderflow { t: f64, h: f64 },
    /// The step budget of one call was exhausted.
    #[error("more than {max_steps} steps needed at t = {t}: the problem is too stiff for this method or the tolerance too tight")]
    TooManySteps { t: f64, max_steps: u64 },
    /// The solution became NaN or infinite.
    #[error("the solution became non-finite at t = {t}")]
    NonFinite { t: f64 },
    /// A tolerance or step outside what the method can honour.
    #[error("invalid solver setting: {0}")]
    InvalidSetting(&'static str),
}

/// A method and its accuracy setting.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Method {
    /// Classical fourth-order Runge-Kutta with a fixed maximal step (the paper's method).
    Rk4 { step: f64 },
    /// Dormand-Prince 5(4) with error control.
    Dopri5 { rtol: f64, atol: f64 },
}

impl Method {
    /// The method selected by the FMU's `solver` parameter: 0 = auto (the measured default,
    /// see docs/integrators.md), 1 = RK4 with `fixed_step`, 2 = DOPRI5 with rtol = `tolerance`
    /// and atol = `tolerance` / 100.
    pub fn from_settings(solver: i32, tolerance: f64, fixed_step: f64) -> Result<Method, SolverError> {
        let m = match solver {
            0 | 2 => Method::Dopri5 { rtol: tolerance, atol: tolerance * 1e-2 },
            1 => Method::Rk4 { step: fixed_step },
            _ => return Err(SolverError::InvalidSetting("solver must be 0 (auto), 1 (rk4) or 2 (dopri5)")),
        };
        Integrator::new(m, 1)?;
        Ok(m)
    }
}

/// Counters of the work done.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    pub rhs_calls: u64,
    pub accepted: u64,
    pub rejected: u64,
}

/// The integrator's state between calls (next step size, counters): plain data.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct IntegratorState {
    /// Step size proposed for the next step (0 = choose one).
    pub h_next: f64,
    pub stats: Stats,
}

/// Largest number of steps one `advance` call may take (bounds the time of one FMI call).
pub const MAX_STEPS_PER_CALL: u64 = 5_000_000;

/// A method plus its state and scratch buffers.
#[derive(Debug, Clone)]
pub struct Integrator {
    pub method: Method,
    pub state: IntegratorState,
    buf: Vec<Vec<f64>>,
}

impl Integrator {
    /// An integrator for systems of dimension `dim`, validating the settings.
    pub fn new(method: Method, dim: usize) -> Result<Integrator, SolverError> {
        match method {
            Method::Rk4 { step } if !(step.is_finite() && step > 0.0) => {
                return Err(SolverError::InvalidSetting("RK4 step must be finite and > 0"))
            }
            Method::Dopri5 { rtol, atol }
                if !(rtol.is_finite() && atol.is_finite() && rtol >= 1e-14 && atol.is_finite() && rtol <= 1.0 && atol > 0.0) =>
            {
                return Err(SolverError::InvalidSetting(
                    "rtol must lie in [1e-14, 1] (tighter than double precision can honour) and atol must be > 0",
                ))
            }
            _ => {}
        }
        Ok(Integrator { method, state: IntegratorState::default(), buf: vec![vec![0.0; dim]; 10] })
    }

    /// Advance `y` from `t` to `t_end` (updates both); returns the work done in this call.
    pub fn advance(&mut self, sys: &mut dyn OdeSystem, t: &mut f64, y: &mut [f64], t_end: f64) -> Result<Stats, SolverError> {
        let before = self.state.stats;
        let r = match self.method {
            Method::Rk4 { step } => rk4::advance(sys, t, y, t_end, step, &mut self.buf, &mut self.state),
            Method::Dopri5 { rtol, atol } => dopri5::advance(sys, t, y, t_end, rtol, atol, &mut self.buf, &mut self.state),
        };
        r?;
        if y.iter().any(|v| !v.is_finite()) {
            return Err(SolverError::NonFinite { t: *t });
        }
        let s = self.state.stats;
        Ok(Stats {
            rhs_calls: s.rhs_calls - before.rhs_calls,
            accepted: s.accepted - before.accepted,
            rejected: s.rejected - before.rejected,
        })
    }
}

/// Call the right-hand side, mapping its error.
pub(crate) fn eval(sys: &mut dyn OdeSystem, t: f64, y: &[f64], dy: &mut [f64], state: &mut IntegratorState) -> Result<(), SolverError> {
    state.stats.rhs_calls += 1;
    sys.rhs(t, y, dy).map_err(|source| SolverError::System { t, source })
}
