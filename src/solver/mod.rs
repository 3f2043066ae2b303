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
//! [`IntegratorState`], plain serialisable data, so that a restored state continues exactly
//! like the original run. The integrators stay warm across calls: their steps never depend on
//! where the calls end (a call's end inside a step is served by the step's continuous output,
//! [`DenseOutput`]), the last step's end, first stage and controller memory carry over, and so
//! do Radau's Jacobian, the step size of its LU factors and its contraction estimate.
//! [`IntegratorState::restart`] (a jump of the system) and [`IntegratorState::rewind`] (a
//! continuous change of the right-hand side from the current point on) tell an integrator
//! what it may reuse. Scratch memory (stage vectors, the LU factors themselves) lives in
//! [`Integrator`]; the factors are made again, bit-identically, from the saved Jacobian and
//! step size when the integrator does not hold them.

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
    /// The integrator's state does not fit the call (an inconsistent restored state).
    #[error("invalid integrator state: {0}")]
    InvalidState(&'static str),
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

/// The work of several calls added up.
impl std::ops::AddAssign<&Stats> for Stats {
    fn add_assign(&mut self, s: &Stats) {
        self.rhs_calls += s.rhs_calls;
        self.accepted += s.accepted;
        self.rejected += s.rejected;
        self.jacobians += s.jacobians;
        self.factorizations += s.factorizations;
    }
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
/// (`clone_from` reuses the memory of the vectors.)
///
/// It keeps the integrator warm from one `advance` call to the next: the last accepted step
/// (whose end may lie ahead of the caller's time, which is then served from its continuous
/// output), the step-size controller's memory and, for Radau IIA, the Jacobian, the step size
/// of its LU factors and the Newton contraction estimate. [`IntegratorState::restart`] and
/// [`IntegratorState::rewind`] tell it that the system jumped or changed.
#[derive(Debug, Default, PartialEq, Serialize, Deserialize)]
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
    /// The last accepted step, where the next call continues (None: it starts from the
    /// caller's point with a new first stage).
    pub step: Option<LastStep>,
    /// Radau IIA's Newton memory (None: a new Jacobian at the next start).
    pub newton: Option<radau5::NewtonMemory>,
}

/// The last accepted step of an integrator: its end (the integrator's own time, at or ahead
/// of the caller's) and the continuous output over it.
#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub struct LastStep {
    /// Time at the end of the step.
    pub t: f64,
    /// The solution there.
    pub y: Vec<f64>,
    /// `f(t, y)`: the first stage of the next step.
    pub f: Vec<f64>,
    /// The continuous output over the step; formed only when the target of the call that took
    /// the step fell inside it (None: the step ended at that target).
    pub dense: Option<DenseOutput>,
}

/// The continuous output of one step over `[t0, t0 + h]` in Hairer's nested form (the DOPRI5
/// and DOP853 codes): with `s = (t - t0) / h`,
/// `y(t) = y0 + s (c_0 + (1 - s) (c_1 + s (c_2 + (1 - s) (c_3 + ...))))`.
#[derive(Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DenseOutput {
    /// Start and length of the step.
    pub t0: f64,
    pub h: f64,
    /// The solution at t0.
    pub y0: Vec<f64>,
    /// The coefficients c_k (at least one).
    pub coef: Vec<Vec<f64>>,
}

impl Clone for IntegratorState {
    fn clone(&self) -> Self {
        let mut c = IntegratorState::default();
        c.clone_from(self);
        c
    }
    fn clone_from(&mut self, src: &Self) {
        let IntegratorState { h_next, stats, err_prev, h_prev, stiff_hits, stiff, step, newton } = src;
        (self.h_next, self.stats, self.err_prev, self.h_prev, self.stiff_hits, self.stiff) =
            (*h_next, *stats, *err_prev, *h_prev, *stiff_hits, *stiff);
        self.step.clone_from(step);
        self.newton.clone_from(newton);
    }
}

impl Clone for LastStep {
    fn clone(&self) -> Self {
        LastStep { t: self.t, y: self.y.clone(), f: self.f.clone(), dense: self.dense.clone() }
    }
    fn clone_from(&mut self, src: &Self) {
        self.t = src.t;
        self.y.clone_from(&src.y);
        self.f.clone_from(&src.f);
        self.dense.clone_from(&src.dense);
    }
}

impl Clone for DenseOutput {
    fn clone(&self) -> Self {
        DenseOutput { t0: self.t0, h: self.h, y0: self.y0.clone(), coef: self.coef.clone() }
    }
    fn clone_from(&mut self, src: &Self) {
        (self.t0, self.h) = (src.t0, src.h);
        self.y0.clone_from(&src.y0);
        self.coef.clone_from(&src.coef);
    }
}

impl DenseOutput {
    /// The interpolant at t into `out`.
    pub fn eval(&self, t: f64, out: &mut [f64]) {
        let s = (t - self.t0) / self.h;
        let s1 = 1.0 - s;
        let m = self.coef.len();
        out.copy_from_slice(&self.coef[m - 1]);
        for k in (0..m - 1).rev() {
            let mult = if k % 2 == 0 { s1 } else { s };
            for (o, c) in out.iter_mut().zip(&self.coef[k]) {
                *o = c + mult * *o;
            }
        }
        for (o, y0) in out.iter_mut().zip(&self.y0) {
            *o = y0 + s * *o;
        }
    }

    /// Start filling the output of a step from (t0, y0) of length h with m coefficients
    /// (reusing the memory); the coefficients are then written by the method.
    pub(crate) fn reset(&mut self, t0: f64, h: f64, y0: &[f64], m: usize) {
        (self.t0, self.h) = (t0, h);
        self.y0.clear();
        self.y0.extend_from_slice(y0);
        self.coef.resize_with(m, Vec::new);
        for c in &mut self.coef {
            c.resize(y0.len(), 0.0);
        }
    }

    /// Whether every vector has length n (and there is a coefficient).
    fn fits(&self, n: usize) -> bool {
        self.y0.len() == n && !self.coef.is_empty() && self.coef.iter().all(|c| c.len() == n)
    }
}

impl LastStep {
    /// The solution at `t` into `out`: the step's end, or its continuous output inside it;
    /// false when the step cannot serve t.
    pub fn solution_at(&self, t: f64, out: &mut [f64]) -> bool {
        if same_time(t, self.t) {
            out.copy_from_slice(&self.y);
            return true;
        }
        match &self.dense {
            Some(d) if t >= d.t0 && t < self.t => {
                d.eval(t, out);
                true
            }
            _ => false,
        }
    }

    /// Whether every vector has length n.
    fn fits(&self, n: usize) -> bool {
        self.y.len() == n && self.f.len() == n && self.dense.as_ref().is_none_or(|d| d.fits(n))
    }

    /// Every number finite.
    pub fn is_finite(&self) -> bool {
        let d = self.dense.as_ref();
        self.t.is_finite()
            && self.y.iter().chain(&self.f).all(|x| x.is_finite())
            && d.is_none_or(|d| d.t0.is_finite() && d.h.is_finite() && d.y0.iter().chain(d.coef.iter().flatten()).all(|x| x.is_finite()))
    }
}

impl IntegratorState {
    /// A jump of the system (of its inputs or of the state itself): the next call starts at
    /// the caller's point with a new first stage, a new Jacobian and no controller memory; the
    /// proposed step size is kept as the first guess.
    pub fn restart(&mut self) {
        self.step = None;
        self.newton = None;
        self.err_prev = 0.0;
        self.h_prev = 0.0;
    }

    /// The right-hand side changes, continuously, from the caller's current point on (a new
    /// ramp of an input): the part of the last step past that point is dropped and the next
    /// call starts there with a new first stage, keeping the step size, the controller memory
    /// and Radau's Jacobian.
    pub fn rewind(&mut self) {
        self.step = None;
        if let Some(m) = &mut self.newton {
            m.predictor = None;
        }
    }

    /// Whether the warm data is consistent with the caller's (t, y): the last step serves t
    /// and gives exactly y there (bit for bit). No last step counts as consistent.
    pub fn continues_at(&self, t: f64, y: &[f64], scratch: &mut [f64]) -> bool {
        match &self.step {
            None => true,
            Some(last) => {
                last.fits(y.len()) && last.solution_at(t, scratch) && scratch.iter().zip(y).all(|(a, b)| a.to_bits() == b.to_bits())
            }
        }
    }

    /// The solution at `t_end` into `out` from the last step, if that step reaches `t_end`
    /// (no stepping: its end, or its continuous output inside it); false otherwise.
    pub fn serve(&self, t_end: f64, out: &mut [f64]) -> bool {
        self.step.as_ref().is_some_and(|last| reaches(last.t, t_end) && last.solution_at(t_end, out))
    }

    /// Whether the sizes of the warm data fit a system of dimension n.
    pub fn fits(&self, n: usize) -> bool {
        self.step.as_ref().is_none_or(|s| s.fits(n)) && self.newton.as_ref().is_none_or(|m| m.fits(n))
    }

    /// Every number of the warm data finite (for checking a restored state).
    pub fn is_finite(&self) -> bool {
        [self.h_next, self.err_prev, self.h_prev].iter().all(|x| x.is_finite())
            && self.step.as_ref().is_none_or(LastStep::is_finite)
            && self.newton.as_ref().is_none_or(radau5::NewtonMemory::is_finite)
    }
}

/// Whether two times are the same up to rounding (relative 1e-14): a step ending there
/// reaches the target, and its end value is reported there.
#[inline]
pub(crate) fn same_time(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-14 * a.abs().max(b.abs()).max(1.0)
}

/// Whether a step ending at `t1` reaches `t_end` (at or past it, up to rounding).
#[inline]
pub(crate) fn reaches(t1: f64, t_end: f64) -> bool {
    t1 >= t_end || same_time(t1, t_end)
}

/// Whether a step ending at `t1` that reaches `t_end` needs its continuous output there.
#[inline]
pub(crate) fn needs_dense(t1: f64, t_end: f64) -> bool {
    t1 > t_end && !same_time(t1, t_end)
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

    /// Advance from the caller's (t, y) to `t_end` (updates both); returns the work done in
    /// this call. The integrator stays warm across calls: it continues from its last step
    /// (which may end past `t_end`: y is then its continuous output at `t_end`) as long as the
    /// caller's (t, y) is what the previous call returned, bit for bit; other values, or a
    /// [`IntegratorState::restart`], start afresh at (t, y). On error t and y are unchanged.
    pub fn advance(&mut self, sys: &mut dyn OdeSystem, t: &mut f64, y: &mut [f64], t_end: f64) -> Result<Stats, SolverError> {
        if t_end.is_nan() || t_end <= *t {
            return Ok(Stats::default());
        }
        self.fit(y.len());
        if !self.state.continues_at(*t, y, &mut self.buf[0]) {
            self.state.restart();
        }
        self.continue_to(sys, t, y, t_end)
    }

    /// [`Integrator::advance`] for a caller that keeps the (t, y) each call returns and tells
    /// the integrator of every other change ([`IntegratorState::restart`],
    /// [`IntegratorState::rewind`]): (t, y) is not checked against the last step.
    pub fn continue_to(&mut self, sys: &mut dyn OdeSystem, t: &mut f64, y: &mut [f64], t_end: f64) -> Result<Stats, SolverError> {
        let before = self.state.stats;
        if t_end.is_nan() || t_end <= *t {
            return Ok(Stats::default());
        }
        self.fit(y.len());
        if !self.state.fits(y.len()) {
            self.state.restart();
        }
        if !self.state.serve(t_end, &mut self.buf[0]) {
            self.step_to(sys, *t, y, t_end)?;
            // A step that reaches t_end serves it (its end, or its continuous output inside it).
            if !self.state.serve(t_end, &mut self.buf[0]) {
                return Err(SolverError::InvalidState("the last step does not cover the target time"));
            }
        }
        let out = &self.buf[0];
        if out.iter().any(|v| !v.is_finite()) {
            return Err(SolverError::NonFinite { t: t_end });
        }
        y.copy_from_slice(out);
        *t = t_end;
        Ok(self.state.stats.since(&before))
    }

    /// Scratch memory for a system of dimension n.
    fn fit(&mut self, n: usize) {
        if self.buf[0].len() != n {
            self.buf = vec![vec![0.0; n]; BUFFERS];
            if self.radau.is_some() {
                self.radau = Some(radau5::Workspace::new(n));
            }
        }
    }

    /// Take steps, from the last one or from (t, y), until one reaches `t_end`.
    fn step_to(&mut self, sys: &mut dyn OdeSystem, t: f64, y: &[f64], t_end: f64) -> Result<(), SolverError> {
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
                let reached = self.state.step.as_ref().is_some_and(|last| reaches(last.t, t_end));
                if self.state.stiff && !reached {
                    // Radau continues from the explicit method's last step.
                    radau5::advance(sys, t, y, t_end, rtol, atol, self.radau.as_mut().expect("workspace"), &mut self.state)?;
                }
            }
        }
        Ok(())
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
