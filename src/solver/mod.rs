//! Time integrators over a small [`OdeSystem`] trait; their state is plain, serializable data
//! so that an FMU state restores bit-identically. The solvers know nothing of the pipe.
//!
//! Methods (one file each, docs/integrators.md has the measurements behind the choices):
//! - [`rk4`]: classical fixed-step Runge-Kutta 4 (the paper's method), with a stability check;
//! - [`dopri5`]: Dormand-Prince 5(4), PI step control, Hairer's stiffness detection;
//! - [`dop853`]: Dormand-Prince 8(5,3) for tight tolerances (both pairs share the step loop
//!   and PI controller of [`explicit`]);
//! - [`radau5`]: Radau IIA order 5 (implicit, L-stable) with simplified Newton iterations on
//!   an analytic or finite-difference Jacobian, LU reused across steps;
//! - `Auto`: DOP853 until its steps are found limited by stability
//!   (`h rho(J)` from a power-iteration estimate, [`stiffness_check`]), then Radau IIA for
//!   the rest of the run.
//!
//! Everything an integrator remembers from one `advance` call to the next is in
//! [`IntegratorState`] (plain `Copy` data). Scratch memory (stage vectors, Jacobian, LU
//! factors) is rebuilt at the start of every call, so a restored state continues exactly like
//! the original run.

pub mod dop853;
pub mod dopri5;
pub mod explicit;
pub mod radau5;
pub mod rk4;

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Boxed error of a right-hand side.
pub type SystemError = Box<dyn std::error::Error + Send + Sync>;

/// A first-order system `y' = f(t, y)`.
pub trait OdeSystem {
    /// Dimension of y.
    fn dim(&self) -> usize;
    /// Evaluate `dy = f(t, y)`; an error stops the integration.
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SystemError>;
    /// The Jacobian `df/dy` at (t, y) into `jac` (dim x dim). Return `Ok(false)` when the
    /// system does not provide one: the implicit solver then uses forward differences.
    fn jacobian(&mut self, _t: f64, _y: &[f64], _jac: &mut DMatrix<f64>) -> Result<bool, SystemError> {
        Ok(false)
    }
    /// Whether `y = (q, p)` with `q' = p` exactly (first half of f = second half of y): the
    /// implicit solver then factors matrices of half the dimension (Hairer's M1 = n/2).
    fn second_order(&self) -> bool {
        false
    }
    /// For a second-order system `M(q) q'' + N(q, q') = 0`, `y = (q, p)`: the residual
    /// `M(q) a + N(q, p)` into `r` (length n/2), cheaper to evaluate than the right-hand side
    /// when M(q) is expensive to form. `Ok(false)`: not provided.
    fn inertia_residual(&mut self, _t: f64, _y: &[f64], _a: &[f64], _r: &mut [f64]) -> Result<bool, SystemError> {
        Ok(false)
    }
    /// `out = M(q) d` for such a system (the inertia residual's change when a changes by d),
    /// at the y of the last `inertia_residual` call as a rule. `Ok(false)`: not provided.
    fn mass_times(&mut self, _t: f64, _y: &[f64], _d: &[f64], _out: &mut [f64]) -> Result<bool, SystemError> {
        Ok(false)
    }
    /// The lower Cholesky factor L of such a system's mass matrix `M(q) = L L^T` at y
    /// (n/2 x n/2, upper triangle unspecified) into `l`. `Ok(false)`: not provided.
    fn mass_cholesky(&mut self, _t: f64, _y: &[f64], _l: &mut DMatrix<f64>) -> Result<bool, SystemError> {
        Ok(false)
    }
}

/// Why an integration stopped early.
#[derive(Debug, Error)]
pub enum SolverError {
    /// The right-hand side failed (its message is kept).
    #[error("right-hand side failed at t = {t}: {source}")]
    System { t: f64, source: SystemError },
    /// The adaptive step fell below the resolution of t.
    #[error("step size underflow at t = {t} (h = {h:.3e}): the problem is too stiff or singular for this method")]
    StepUnderflow { t: f64, h: f64 },
    /// The step budget of one call was exhausted.
    #[error("more than {max_steps} steps needed at t = {t}: the problem is too stiff for this method or the tolerance too tight")]
    TooManySteps { t: f64, max_steps: u64 },
    /// The solution became NaN or infinite.
    #[error("the solution became non-finite at t = {t}")]
    NonFinite { t: f64 },
    /// A fixed-step explicit method is past its stability limit (h times the estimated
    /// spectral radius of the Jacobian exceeds the method's stability interval).
    #[error("fixed step h = {h:.3e} is past the stability limit at t = {t} (h * rho(J) ~ {h_rho:.3e} > {limit}): use a step below {h_max:.3e} or an implicit method (solver = 3)")]
    Unstable { t: f64, h: f64, h_rho: f64, limit: f64, h_max: f64 },
    /// The Newton iteration of the implicit method failed repeatedly, even with a fresh
    /// Jacobian and a step halved many times.
    #[error("Newton iteration of the implicit method did not converge at t = {t} (last h = {h:.3e})")]
    NewtonFailure { t: f64, h: f64 },
    /// The iteration matrix of the implicit method is singular.
    #[error("singular iteration matrix in the implicit method at t = {t} (h = {h:.3e})")]
    SingularMatrix { t: f64, h: f64 },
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
    /// Dormand-Prince 8(5,3) with error control (high order, for tight tolerances).
    Dop853 { rtol: f64, atol: f64 },
    /// Radau IIA of order 5 (implicit, for stiff problems).
    Radau5 { rtol: f64, atol: f64 },
    /// DOP853 (DOPRI5 when rtol >= [`AUTO_DOP853_BELOW`]) until it detects stiffness (its
    /// step limited by stability, [`stiffness_check`]), then Radau IIA 5 for the rest of the
    /// run (the switch is kept in the state).
    Auto { rtol: f64, atol: f64 },
}

/// `Auto` uses DOP853 instead of DOPRI5 for its explicit phase when rtol is below this. On
/// the limit cycle (scene b) DOP853 reaches a given error with fewer right-hand-side calls
/// than DOPRI5 at every tolerance measured (1e-3 to 1e-10; 2-3x fewer at 1e-6), and the
/// same number in the static scene, so the bound admits every accepted rtol.
pub const AUTO_DOP853_BELOW: f64 = 1.0 + f64::EPSILON;

/// Smallest relative tolerance accepted (tighter cannot be honoured in double precision).
pub const MIN_RTOL: f64 = 1e-14;

impl Method {
    /// The method selected by the FMU's `solver` parameter:
    /// - 0 = auto (the measured default, docs/integrators.md): DOP853, switching to
    ///   Radau IIA 5 when its steps are found limited by stability (stiffness);
    /// - 1 = RK4 with the fixed step `fixed_step`;
    /// - 2 = DOPRI5;
    /// - 3 = Radau IIA 5 (implicit; for stiff scenes, large N);
    /// - 4 = DOP853 (tight tolerances).
    ///
    /// The adaptive methods use rtol = `tolerance` and atol = `tolerance` / 100.
    pub fn from_settings(solver: i32, tolerance: f64, fixed_step: f64) -> Result<Method, SolverError> {
        let (rtol, atol) = (tolerance, tolerance * 1e-2);
        let m = match solver {
            0 => Method::Auto { rtol, atol },
            1 => Method::Rk4 { step: fixed_step },
            2 => Method::Dopri5 { rtol, atol },
            3 => Method::Radau5 { rtol, atol },
            4 => Method::Dop853 { rtol, atol },
            _ => return Err(SolverError::InvalidSetting("solver must be 0 (auto), 1 (rk4), 2 (dopri5), 3 (radau5) or 4 (dop853)")),
        };
        m.validate()?;
        Ok(m)
    }

    /// Check the settings.
    pub fn validate(&self) -> Result<(), SolverError> {
        match *self {
            Method::Rk4 { step } => {
                if !(step.is_finite() && step > 0.0) {
                    return Err(SolverError::InvalidSetting("RK4 step must be finite and > 0"));
                }
            }
            Method::Dopri5 { rtol, atol } | Method::Dop853 { rtol, atol } | Method::Radau5 { rtol, atol } | Method::Auto { rtol, atol } => {
                if !(rtol.is_finite() && atol.is_finite() && (MIN_RTOL..=1.0).contains(&rtol) && atol > 0.0) {
                    return Err(SolverError::InvalidSetting(
                        "rtol must lie in [1e-14, 1] (tighter than double precision can honour) and atol must be finite and > 0",
                    ));
                }
            }
        }
        Ok(())
    }

    /// A short name for tables.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Rk4 { .. } => "rk4",
            Method::Dopri5 { .. } => "dopri5",
            Method::Dop853 { .. } => "dop853",
            Method::Radau5 { .. } => "radau5",
            Method::Auto { .. } => "auto",
        }
    }
}

/// Counters of the work done.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Right-hand-side evaluations (including those of finite-difference Jacobians and the
    /// implicit method's inertia residuals, which cost a fraction of one at large N).
    pub rhs_calls: u64,
    pub accepted: u64,
    pub rejected: u64,
    /// Jacobian evaluations (analytic or finite-difference).
    pub jacobians: u64,
    /// LU factorisations (a real and a complex one count as one).
    pub factorizations: u64,
}

impl Stats {
    fn since(&self, before: &Stats) -> Stats {
        Stats {
            rhs_calls: self.rhs_calls - before.rhs_calls,
            accepted: self.accepted - before.accepted,
            rejected: self.rejected - before.rejected,
            jacobians: self.jacobians - before.jacobians,
            factorizations: self.factorizations - before.factorizations,
        }
    }
}

/// The integrator's state between calls: plain data, so a saved state restores bit-identically.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct IntegratorState {
    /// Step size proposed for the next step (0 = choose one).
    pub h_next: f64,
    pub stats: Stats,
    /// Error norm of the last accepted step (step-size controller memory; 0 = none).
    pub err_prev: f64,
    /// Size of the last accepted step (Radau's predictive controller; 0 = none).
    pub h_prev: f64,
    /// Consecutive positive stiffness checks of `Auto`'s explicit phase.
    pub stiff_hits: u32,
    /// `Auto` has switched to the implicit method.
    pub stiff: bool,
}

/// Scratch vectors of the explicit methods.
const BUFFERS: usize = 19;

/// Accepted steps between two stiffness checks of `Auto`'s explicit phase.
pub const STIFF_CHECK_EVERY: u64 = 50;
/// Consecutive positive checks that switch `Auto` to the implicit method.
pub const STIFF_CHECKS: u32 = 2;

/// Stiffness check of `Auto`'s explicit phase, every [`STIFF_CHECK_EVERY`] accepted steps:
/// the spectral radius of the Jacobian at (t, y) is estimated by power iteration
/// ([`rk4::spectral_radius`], 8 right-hand-side calls) and the last step `h` counts as limited
/// by stability when `h rho > limit`; [`STIFF_CHECKS`] consecutive hits declare the problem
/// stiff. `f = f(t, y)`; `scratch` needs 3 vectors. The counters live in the state.
#[allow(clippy::too_many_arguments)]
pub(crate) fn stiffness_check(
    sys: &mut dyn OdeSystem,
    t: f64,
    y: &[f64],
    f: &[f64],
    h: f64,
    limit: f64,
    scratch: &mut [Vec<f64>],
    state: &mut IntegratorState,
) -> Result<bool, SolverError> {
    if !state.stats.accepted.is_multiple_of(STIFF_CHECK_EVERY) {
        return Ok(false);
    }
    let rho = rk4::spectral_radius(sys, t, y, f, scratch, state)?;
    if h * rho > limit {
        state.stiff_hits += 1;
    } else {
        state.stiff_hits = 0;
    }
    Ok(state.stiff_hits >= STIFF_CHECKS)
}

/// Largest number of steps one `advance` call may take (bounds the time of one FMI call).
pub const MAX_STEPS_PER_CALL: u64 = 5_000_000;

/// A method plus its state and scratch buffers.
#[derive(Debug, Clone)]
pub struct Integrator {
    pub method: Method,
    pub state: IntegratorState,
    buf: Vec<Vec<f64>>,
    radau: Option<radau5::Workspace>,
}

impl Integrator {
    /// An integrator for systems of dimension `dim`, validating the settings.
    pub fn new(method: Method, dim: usize) -> Result<Integrator, SolverError> {
        method.validate()?;
        let radau = match method {
            Method::Radau5 { .. } | Method::Auto { .. } => Some(radau5::Workspace::new(dim)),
            _ => None,
        };
        Ok(Integrator { method, state: IntegratorState::default(), buf: vec![vec![0.0; dim]; BUFFERS], radau })
    }

    /// Advance `y` from `t` to `t_end` (updates both); returns the work done in this call.
    pub fn advance(&mut self, sys: &mut dyn OdeSystem, t: &mut f64, y: &mut [f64], t_end: f64) -> Result<Stats, SolverError> {
        let before = self.state.stats;
        if self.buf[0].len() != y.len() {
            self.buf = vec![vec![0.0; y.len()]; BUFFERS];
            if self.radau.is_some() {
                self.radau = Some(radau5::Workspace::new(y.len()));
            }
        }
        match self.method {
            Method::Rk4 { step } => rk4::advance(sys, t, y, t_end, step, &mut self.buf, &mut self.state)?,
            Method::Dopri5 { rtol, atol } => {
                explicit::advance::<dopri5::Dopri5>(sys, t, y, t_end, rtol, atol, false, &mut self.buf, &mut self.state)?;
            }
            Method::Dop853 { rtol, atol } => {
                explicit::advance::<dop853::Dop853>(sys, t, y, t_end, rtol, atol, false, &mut self.buf, &mut self.state)?;
            }
            Method::Radau5 { rtol, atol } => {
                radau5::advance(sys, t, y, t_end, rtol, atol, self.radau.as_mut().expect("workspace"), &mut self.state)?
            }
            Method::Auto { rtol, atol } => {
                if !self.state.stiff {
                    let outcome = if rtol < AUTO_DOP853_BELOW {
                        explicit::advance::<dop853::Dop853>(sys, t, y, t_end, rtol, atol, true, &mut self.buf, &mut self.state)?
                    } else {
                        explicit::advance::<dopri5::Dopri5>(sys, t, y, t_end, rtol, atol, true, &mut self.buf, &mut self.state)?
                    };
                    if outcome == explicit::Outcome::Stiff {
                        self.state.stiff = true;
                    }
                }
                if self.state.stiff && *t < t_end {
                    radau5::advance(sys, t, y, t_end, rtol, atol, self.radau.as_mut().expect("workspace"), &mut self.state)?;
                }
            }
        }
        if y.iter().any(|v| !v.is_finite()) {
            return Err(SolverError::NonFinite { t: *t });
        }
        Ok(self.state.stats.since(&before))
    }
}

/// Call the right-hand side, mapping its error.
pub(crate) fn eval(sys: &mut dyn OdeSystem, t: f64, y: &[f64], dy: &mut [f64], state: &mut IntegratorState) -> Result<(), SolverError> {
    state.stats.rhs_calls += 1;
    sys.rhs(t, y, dy).map_err(|source| SolverError::System { t, source })
}

/// Hairer's starting-step heuristic (Solving ODEs I, II.4) for a method of error order
/// `order`: `h0 = 0.01 |y| / |f|`, refined with one explicit Euler step and a second
/// derivative estimate; one extra right-hand-side call, into `scratch` (two vectors).
#[allow(clippy::too_many_arguments)]
pub(crate) fn initial_step(
    sys: &mut dyn OdeSystem,
    t: f64,
    y: &[f64],
    f: &[f64],
    order: f64,
    rtol: f64,
    atol: f64,
    scratch: &mut [Vec<f64>],
    state: &mut IntegratorState,
) -> Result<f64, SolverError> {
    let n = y.len() as f64;
    let (mut d0, mut d1) = (0.0, 0.0);
    for i in 0..y.len() {
        let sc = atol + rtol * y[i].abs();
        d0 += (y[i] / sc).powi(2);
        d1 += (f[i] / sc).powi(2);
    }
    let (d0, d1) = ((d0 / n).sqrt(), (d1 / n).sqrt());
    let h0 = if d0 < 1e-5 || d1 < 1e-5 { 1e-6 } else { 0.01 * d0 / d1 };
    let (y1, f1) = scratch.split_at_mut(1);
    for i in 0..y.len() {
        y1[0][i] = y[i] + h0 * f[i];
    }
    eval(sys, t + h0, &y1[0], &mut f1[0], state)?;
    let mut d2 = 0.0;
    for i in 0..y.len() {
        let sc = atol + rtol * y[i].abs();
        d2 += ((f1[0][i] - f[i]) / sc).powi(2);
    }
    let d2 = (d2 / n).sqrt() / h0;
    let h1 = if d1.max(d2) <= 1e-15 { (h0 * 1e-3).max(1e-6) } else { (0.01 / d1.max(d2)).powf(1.0 / (order + 1.0)) };
    Ok((100.0 * h0).min(h1))
}

/// RMS norm of `e / (atol + rtol max(|y|, |y_new|))`.
#[inline]
pub(crate) fn error_norm(e: &[f64], y: &[f64], y_new: &[f64], rtol: f64, atol: f64) -> f64 {
    let mut s = 0.0;
    for i in 0..e.len() {
        let sc = atol + rtol * y[i].abs().max(y_new[i].abs());
        s += (e[i] / sc).powi(2);
    }
    (s / e.len() as f64).sqrt()
}

/// Where the step that ends a call at `t_end` must be cut: returns (h, hits_end). A step
/// that would end just short of `t_end` is stretched to it; one that would end a little
/// past is split into two equal halves so that the last step is not tiny.
pub(crate) fn clip_step(h: f64, remaining: f64) -> (f64, bool) {
    if h >= remaining * (1.0 - 1e-12) || remaining - h < 1e-3 * h {
        (remaining, true)
    } else if h < remaining && remaining < 1.5 * h {
        (0.5 * remaining, false)
    } else {
        (h, false)
    }
}

/// True when `remaining` is negligible against `t_end`.
#[inline]
pub(crate) fn at_end(remaining: f64, t_end: f64) -> bool {
    remaining <= 1e-14 * t_end.abs().max(1.0)
}
