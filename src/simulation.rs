//! A time simulation of the pipe: the model's equation of motion in first-order form
//! (eq. 34) advanced by an integrator, with held inputs, flow ramps and flow jumps
//! (docs/model.md, M26-M27). No FMI here: the FMU wraps this.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::model::branches::{BranchError, FlowPath, Instability, PathOptions, Settle};
use crate::model::kinematics::{ShapeSampler, Tip};
use crate::model::sensitivity::{CriticalSensitivity, DesignParameter, SensitivityError};
use crate::model::stability::{CriticalOptions, StabilityError};
use crate::model::statics::StaticsError;
use crate::model::{Discretisation, Fidelity, Loads, Model, ModelError, Params};
use crate::solver::{Integrator, IntegratorState, Method, OdeSystem, SolverError, Stats, SystemError};

mod ladder;
pub use ladder::{
    AnalysisKey, AutoState, Estimates, NonlinearMemo, Reason, Switch, ADIABATIC, DEFAULT_MODEL_TOLERANCE, ENTRY_SHARE, REUSE_CHANGE,
    REUSE_DISTANCE, STALE_PER_DISTANCE,
};

/// The rung of the model ladder: how much of the dynamics a scene pays for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Reduction {
    /// The full nonlinear dynamics (exact or cubic, per `SimConfig::fidelity`).
    #[default]
    Full,
    /// Linearised about the static equilibrium of the current loads (docs/model.md, M22):
    /// `y' = A (y - y_s)`; exact kinematics of the outputs. A and y_s follow the loads.
    Linear,
    /// The static equilibrium of the loads at each communication point, warm-started from the
    /// last one (p = 0). Valid below v_cr for inputs slow against the first natural period.
    Quasistatic,
    /// At each communication step the cheapest of the three above (the exact model for Full)
    /// whose tip error stays within [`SimConfig::model_tolerance`] (src/simulation/ladder.rs,
    /// docs/model_auto.md).
    Auto,
}

/// Everything that fixes a simulation before it starts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimConfig {
    pub params: Params,
    pub disc: Discretisation,
    pub fidelity: Fidelity,
    pub method: Method,
    pub reduction: Reduction,
    /// Time constant (tau units) of the coil: the applied field (P, alpha) follows its command
    /// as a first-order lag; 0 = no lag (the field jumps with the command).
    pub coil_time_constant: f64,
    /// The most work one [`Simulation::advance`] may do (bounds the time of one FMI call).
    pub work_limit: WorkLimit,
    /// +1 or -1: at a symmetric branch point of the equilibria with two stable sides, the side
    /// whose tip displacement eta1 has this sign (src/model/branches/, [`PathOptions::side`]).
    pub buckling_side: f64,
    /// The tip error (relative to L) that [`Reduction::Auto`] allows a reduced rung to add.
    pub model_tolerance: f64,
}

/// A deterministic bound on the work of one [`Simulation::advance`], counted in right-hand-side
/// evaluations (an analytic Jacobian counts as [`JACOBIAN_COST`] of them). Beyond it the call
/// fails with [`SimError::WorkLimit`] and leaves the state as it was.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum WorkLimit {
    /// No bound beyond the integrators' own step limit (`solver::MAX_STEPS_PER_CALL`).
    #[default]
    Unlimited,
    /// [`AUTO_WORK`] / (N Q) evaluations for N modes and Q quadrature nodes: the cost of one
    /// right-hand side grows like N Q, so this is about the same time at every size (1-3.5 s
    /// on the 2-core development machine, docs/hardening.md).
    Auto,
    /// At most this many evaluations.
    Rhs(u64),
}

/// Mode-node products (N Q per right-hand side) that [`WorkLimit::Auto`] allows one advance.
pub const AUTO_WORK: u64 = 50_000_000;

/// What one analytic Jacobian counts in the work limit, in right-hand sides (measured: 4 to 11
/// right-hand sides from N = 1 to 32; the margin also covers Radau's LU factorisations, which
/// the count does not see).
pub const JACOBIAN_COST: u64 = 20;

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            params: Params::PAPER,
            disc: Discretisation::for_modes(3),
            fidelity: Fidelity::Exact,
            method: DEFAULT_METHOD,
            reduction: Reduction::Full,
            coil_time_constant: 0.0,
            work_limit: WorkLimit::Unlimited,
            buckling_side: 1.0,
            model_tolerance: DEFAULT_MODEL_TOLERANCE,
        }
    }
}

/// The default integrator (see docs/integrators.md for the measurements behind it).
pub const DEFAULT_METHOD: Method = Method::Auto { rtol: 1e-3, atol: 1e-5 };

/// Why a simulation step failed.
#[derive(Debug, Error)]
pub enum SimError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Statics(#[from] StaticsError),
    #[error(transparent)]
    Solver(#[from] SolverError),
    #[error(transparent)]
    Stability(#[from] StabilityError),
    #[error(transparent)]
    Branch(#[from] BranchError),
    #[error(transparent)]
    Sensitivity(#[from] SensitivityError),
    #[error("invalid state: {0}")]
    InvalidState(String),
    #[error("work limit reached at tau = {tau} on the way to tau = {tau_end}: more than {limit} right-hand-side evaluations in one step (an analytic Jacobian counts as {JACOBIAN_COST})")]
    WorkLimit { limit: u64, tau: f64, tau_end: f64 },
}

/// The evolving state: plain data, serialisable, restored bit-identically.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SimState {
    /// Dimensionless time tau.
    pub tau: f64,
    /// Generalised coordinates q and velocities p, stacked: y = [q; p].
    pub y: Vec<f64>,
    /// Loads now (v, P, alpha) and their rates over the next step (dv/dtau, dP/dtau,
    /// dalpha/dtau).
    pub loads: Loads,
    /// Integrator state: kept warm across steps (its last step, which may end past tau, with
    /// the continuous output; step-size memory; Radau's Jacobian; counters).
    pub integrator: IntegratorState,
    /// Cached analyses (part of the state so that a restored run continues bit-identically).
    pub analysis: AnalysisCache,
    /// The field the pipe feels now, (P, alpha): equal to the command in `loads` without a coil
    /// lag, else following it with `SimConfig::coil_time_constant` (docs/model.md M27a).
    pub field: (f64, f64),
    /// The quasistatic rung is on an unstable equilibrium with no stable one found (its next
    /// steps follow it by Newton alone until it is stable again).
    pub quasistatic_unstable: bool,
    /// The equilibrium the linear rung is linearised about (empty until its first step).
    pub linear_reference: Vec<f64>,
    /// [`Reduction::Auto`]: the active rung, the reason of its last switch, the inputs' jumps
    /// since the last step and where the criterion's analysis was made.
    pub auto: AutoState,
}

impl SimState {
    /// Whether this state can belong to a simulation of `modes` modes: sizes, finite numbers,
    /// coordinates within [`MAX_COORDINATE`], loads the model accepts, analysis outputs in range.
    pub fn validate(&self, modes: usize) -> Result<(), SimError> {
        let bad = |why: String| Err(SimError::InvalidState(why));
        let n = modes;
        if self.y.len() != 2 * n {
            return bad(format!("{} state entries for N = {n} modes (expected {})", self.y.len(), 2 * n));
        }
        for (what, v) in [("linear reference", &self.linear_reference), ("static equilibrium", &self.analysis.static_q)] {
            if !(v.is_empty() || v.len() == n) {
                return bad(format!("a {what} of {} entries for N = {n} modes", v.len()));
            }
        }
        let i = &self.integrator;
        let finite = self.tau.is_finite()
            && self.y.iter().all(|x| x.is_finite())
            && [i.h_next, i.err_prev, i.h_prev].iter().all(|x| x.is_finite() && *x >= 0.0)
            && self.analysis.static_q.iter().all(|x| x.is_finite());
        if !finite {
            return bad("non-finite or negative values in the simulation state".into());
        }
        check_coordinates(&self.y[..n])?;
        check_coordinates(&self.analysis.static_q)?;
        check_coordinates(&self.linear_reference)?;
        if !(0..=2).contains(&self.analysis.instability) || self.analysis.stable_equilibria < 0 {
            return bad(format!(
                "instability {} (0, 1 or 2) or stable_equilibria {} (>= 0) out of range",
                self.analysis.instability, self.analysis.stable_equilibria
            ));
        }
        self.loads.validate().map_err(|e| SimError::InvalidState(format!("held loads: {e}")))?;
        Loads { p: self.field.0, alpha: self.field.1, ..self.loads }
            .validate()
            .map_err(|e| SimError::InvalidState(format!("field: {e}")))?;
        check_warm(&self.integrator, 2 * n)?;
        if !self.auto.is_valid(n) {
            return bad("model = auto: a rung, jump or analysis key out of range or of the wrong size".into());
        }
        Ok(())
    }
}

/// Cached results of the stability analyses, keyed by the loads they were computed for. Each
/// is a function of its key and the configuration only (the branch rule of
/// src/model/branches/), never of the history that led to the key.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AnalysisCache {
    /// (P, alpha) of `critical_velocity` and `instability`.
    pub critical_key: Option<(f64, f64)>,
    pub critical_velocity: f64,
    pub stable_to_v_max: bool,
    /// How the path loses stability at v_cr ([`Instability::code`]: 0 none, 1 flutter, 2
    /// divergence or fold).
    pub instability: i32,
    /// (v, P, alpha) of `stability_margin`, `static_q` and `equilibrium_stable`.
    pub margin_key: Option<(f64, f64, f64)>,
    pub stability_margin: f64,
    /// The branch rule's equilibrium at the margin's loads.
    pub static_q: Vec<f64>,
    /// Whether `static_q` is stable (false: no stable equilibrium is left on the path).
    pub equilibrium_stable: bool,
    /// (v, P, alpha) of `stable_equilibria`.
    pub equilibria_key: Option<(f64, f64, f64)>,
    /// Stable equilibria the branch search found at `equilibria_key`.
    pub stable_equilibria: i32,
}

/// The stability outputs for the current loads.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Analysis {
    /// v_cr at the current P and alpha (`v_max` of the scan if none was found).
    pub critical_velocity: f64,
    /// True when no loss of stability was found up to `v_max`.
    pub stable_to_v_max: bool,
    /// Largest real part of the eigenvalues at the static equilibrium of the current loads.
    pub stability_margin: f64,
    /// How stability is lost at v_cr.
    pub instability: Instability,
}

/// The right-hand side `y' = [p; -M^-1 N]` with the loads ramping at their rates from their
/// values at `tau0`, the field following them through the coil lag.
struct PipeOde<'a> {
    model: &'a mut Model,
    loads: Loads,
    tau0: f64,
    lag: Option<FieldLag>,
}

/// The coil lag `tau_c x' = c - x` of the field x = (P, alpha) behind its command c, from
/// (p0, alpha0) at the step's start, exact for a command that ramps linearly over the step,
/// `c(s) = c0 + r s` (docs/model.md M27a):
/// `x(s) = c0 + r s + (x0 - c0) exp(-s / tau_c) - r tau_c (1 - exp(-s / tau_c))`.
#[derive(Debug, Clone, Copy)]
struct FieldLag {
    tau_c: f64,
    p0: f64,
    alpha0: f64,
}

impl FieldLag {
    /// (P, alpha) after `dt`, following the commands `cmd.p`, `cmd.alpha` (at the start) and
    /// their rates.
    fn at(&self, cmd: &Loads, dt: f64) -> (f64, f64) {
        let x = -dt / self.tau_c;
        let (decay, decay_m1) = (x.exp(), x.exp_m1());
        let follow = |x0: f64, c0: f64, r: f64| c0 + r * dt + (x0 - c0) * decay + r * self.tau_c * decay_m1;
        (follow(self.p0, cmd.p, cmd.p_rate), follow(self.alpha0, cmd.alpha, cmd.alpha_rate))
    }
}

impl PipeOde<'_> {
    /// The loads at time t inside the step: v, P and alpha on their ramps, the field on its lag.
    fn loads_at(&self, t: f64) -> Loads {
        let dt = t - self.tau0;
        let mut loads = self.loads.after(dt);
        if let Some(lag) = &self.lag {
            (loads.p, loads.alpha) = lag.at(&self.loads, dt);
        }
        loads
    }

    /// Whether Radau's Newton iterations should run on the inertia residual: the exact model
    /// (the cubic one has no residual) from [`RESIDUAL_NEWTON_MIN_MODES`] on.
    fn residual_form(&self) -> bool {
        self.model.fidelity() == Fidelity::Exact && self.model.modes() >= RESIDUAL_NEWTON_MIN_MODES
    }
}

/// A non-finite result of the model (a trial stage of a too long step, far outside the physical
/// range) as NaN values, which the integrators reject for a shorter step, instead of an error
/// that would end the integration; other errors pass.
fn rejectable(result: Result<(), ModelError>, out: &mut [f64]) -> Result<(), ModelError> {
    match result {
        Err(ModelError::NonFinite { .. }) => {
            out.iter_mut().for_each(|x| *x = f64::NAN);
            Ok(())
        }
        r => r,
    }
}

/// NaN into `out` if the stage `y` is not finite (a trial stage that overflowed): the model is
/// not evaluated there and the integrators reject the step.
fn non_finite_stage(y: &[f64], out: &mut [f64]) -> bool {
    let bad = y.iter().any(|x| !x.is_finite());
    if bad {
        out.iter_mut().for_each(|x| *x = f64::NAN);
    }
    bad
}

/// Smallest N at which Radau's Newton iterations use the inertia residual (two per stage) instead
/// of the right-hand side: callgrind on examples/scene_run.rs (radau5, rtol 1e-3) counted
/// +31 % instructions at N = 3 (rtol 1e-6), +19 % / -4.5 % / -18 % at N = 4 / 6 / 8 (rtol 1e-3).
pub const RESIDUAL_NEWTON_MIN_MODES: usize = 6;

impl OdeSystem for PipeOde<'_> {
    fn dim(&self) -> usize {
        2 * self.model.modes()
    }
    /// `y = (q, p)` with `dq/dtau = p` (the first-order form of eq. 34).
    fn second_order(&self) -> bool {
        true
    }
    /// `M(q) a + N(q, p)` of the exact model (src/model/residual.rs); not for the cubic one.
    fn inertia_residual(&mut self, t: f64, y: &[f64], a: &[f64], r: &mut [f64]) -> Result<bool, SystemError> {
        if !self.residual_form() {
            return Ok(false);
        }
        if non_finite_stage(y, r) {
            return Ok(true);
        }
        let n = self.model.modes();
        let loads = self.loads_at(t);
        let (q, p) = y.split_at(n);
        rejectable(self.model.inertia_residual(q, p, a, &loads, r).map(|_| ()), r)?;
        Ok(true)
    }
    fn mass_times(&mut self, _t: f64, y: &[f64], d: &[f64], out: &mut [f64]) -> Result<bool, SystemError> {
        if !self.residual_form() {
            return Ok(false);
        }
        if non_finite_stage(y, out) {
            return Ok(true);
        }
        rejectable(self.model.mass_times(&y[..self.model.modes()], d, out).map(|_| ()), out)?;
        Ok(true)
    }
    /// Free right after the right-hand side at the same y (the model keeps its factor).
    fn mass_cholesky(&mut self, _t: f64, y: &[f64], l: &mut DMatrix<f64>) -> Result<bool, SystemError> {
        if !self.residual_form() {
            return Ok(false);
        }
        l.copy_from(&self.model.mass_cholesky(&y[..self.model.modes()])?);
        Ok(true)
    }
    /// A non-finite stage, or a non-finite acceleration, gives NaN (a rejected step), not an
    /// error.
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        if non_finite_stage(y, dy) {
            return Ok(());
        }
        let n = self.model.modes();
        let loads = self.loads_at(t);
        let (q, p) = y.split_at(n);
        let (dq, dp) = dy.split_at_mut(n);
        dq.copy_from_slice(p);
        rejectable(self.model.acceleration(q, p, &loads, dp), dp)?;
        Ok(())
    }
    /// `[[0, I], [da/dq, da/dp]]` from the analytic Jacobian (exact model); the cubic model
    /// returns false so that the solver differentiates numerically.
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut DMatrix<f64>) -> Result<bool, Box<dyn std::error::Error + Send + Sync>> {
        let n = self.model.modes();
        let loads = self.loads_at(t);
        let (q, p) = y.split_at(n);
        let Some(j) = self.model.acceleration_jacobian(q, p, &loads)? else {
            return Ok(false);
        };
        crate::model::jacobian::fill_first_order(&j.d_dq, &j.d_dp, jac);
        Ok(true)
    }
}

/// The jumps of the branch rule (src/model/branches/): the exact dynamics at steady loads,
/// integrated from rest until they are at rest at a stable equilibrium
/// ([`Model::rest_point`], checked every [`SETTLE_CHUNK`] tau) or `budget` tau have passed.
#[derive(Debug, Clone, Copy)]
pub struct DynamicSettle {
    /// Longest integration, tau.
    pub budget: f64,
    /// Most right-hand-side evaluations (as counted by the work limit); beyond them the
    /// motion counts as not coming to rest.
    pub max_rhs: u64,
}

/// Interval (tau) between the rest checks of [`DynamicSettle`].
pub const SETTLE_CHUNK: f64 = 10.0;

impl Default for DynamicSettle {
    /// 3000 tau: the slowest decay at v = 0 with the paper's mu = 5e-3 is about 0.015 per tau
    /// (the first mode), so a jump of order one is at rest to 1e-3 after some 500 tau.
    fn default() -> Self {
        DynamicSettle { budget: 3000.0, max_rhs: 400_000 }
    }
}

impl Settle for DynamicSettle {
    fn settle(&mut self, model: &mut Model, loads: &Loads, q0: &[f64]) -> Result<Option<Vec<f64>>, String> {
        let n = model.modes();
        let mut y = q0.to_vec();
        y.resize(2 * n, 0.0);
        let mut integrator = Integrator::new(Method::Auto { rtol: 1e-5, atol: 1e-7 }, 2 * n).map_err(|e| e.to_string())?;
        let loads = Loads { v_rate: 0.0, ..*loads };
        let mut tau = 0.0;
        // Largest |p| over each chunk: motion that has not decayed by 5 % over the last
        // SETTLE_WINDOW chunks is not coming to rest (a limit cycle).
        let mut peaks: Vec<f64> = Vec::new();
        let mut used = 0u64;
        while tau < self.budget {
            let t_end = tau + SETTLE_CHUNK;
            let mut peak = 0.0f64;
            while tau < t_end {
                let step_end = (tau + 1.0).min(t_end);
                let mut ode = PipeOde { model: &mut *model, loads, tau0: 0.0, lag: None };
                let mut metered = Metered { inner: &mut ode, used, limit: self.max_rhs, exceeded: false };
                let result = integrator.advance(&mut metered, &mut tau, &mut y, step_end);
                used = metered.used;
                if metered.exceeded {
                    return Ok(None);
                }
                result.map_err(|e| e.to_string())?;
                peak = y[n..].iter().fold(peak, |m, p| m.max(p.abs()));
            }
            if let Some(q) = model.rest_point(&loads, &y[..n], &y[n..]).map_err(|e| e.to_string())? {
                return Ok(Some(q));
            }
            peaks.push(peak);
            let k = peaks.len();
            if tau >= SETTLE_MIN && k > SETTLE_WINDOW && peak > 0.95 * peaks[k - 1 - SETTLE_WINDOW] && peak > 1e-3 {
                return Ok(None);
            }
        }
        Ok(None)
    }
}

/// Chunks of [`DynamicSettle`] over which the motion must decay by 5 % (a decay rate of 1e-3
/// per tau, ten times slower than the first mode's at v = 0 with the paper's mu).
pub const SETTLE_WINDOW: usize = 5;

/// Time (tau) before [`DynamicSettle`] may decide that the motion does not come to rest.
pub const SETTLE_MIN: f64 = 100.0;

/// The linearised system `y' = A (y - y_s)` about a static equilibrium.
struct LinearOde<'a> {
    a: &'a DMatrix<f64>,
    y_s: &'a [f64],
    /// The affine terms of the linearisation about (y_s, u_0) along the inputs' ramps:
    /// `y' = A (y - y_s) + c + b (t - t0)`, c = f(y_s, u_0) (the ramp of v's own force; zero for
    /// held inputs) and b = B du/dtau (the inputs' first-order effect).
    forcing: &'a [f64],
    forcing_rate: &'a [f64],
    t0: f64,
}

impl OdeSystem for LinearOde<'_> {
    fn dim(&self) -> usize {
        self.y_s.len()
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        let n = self.y_s.len();
        let dt = t - self.t0;
        for i in 0..n {
            let mut acc = self.forcing[i] + self.forcing_rate[i] * dt;
            for j in 0..n {
                acc += self.a[(i, j)] * (y[j] - self.y_s[j]);
            }
            dy[i] = acc;
        }
        Ok(())
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], jac: &mut DMatrix<f64>) -> Result<bool, Box<dyn std::error::Error + Send + Sync>> {
        jac.copy_from(self.a);
        Ok(true)
    }
}

/// Another system with its work counted against a limit: once an evaluation would exceed it,
/// the evaluation fails (and `exceeded` tells `advance` why the integrator stopped).
struct Metered<'a> {
    inner: &'a mut dyn OdeSystem,
    used: u64,
    limit: u64,
    exceeded: bool,
}

impl Metered<'_> {
    fn charge(&mut self, cost: u64) -> Result<(), SystemError> {
        if self.used.saturating_add(cost) > self.limit {
            self.exceeded = true;
            return Err(format!("work limit of {} right-hand-side evaluations reached", self.limit).into());
        }
        self.used += cost;
        Ok(())
    }
}

impl OdeSystem for Metered<'_> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }
    fn second_order(&self) -> bool {
        self.inner.second_order()
    }
    fn inertia_residual(&mut self, t: f64, y: &[f64], a: &[f64], r: &mut [f64]) -> Result<bool, SystemError> {
        self.charge(1)?;
        self.inner.inertia_residual(t, y, a, r)
    }
    fn mass_cholesky(&mut self, t: f64, y: &[f64], l: &mut DMatrix<f64>) -> Result<bool, SystemError> {
        self.inner.mass_cholesky(t, y, l)
    }
    /// Not charged: Radau calls it once per inertia residual (charged as one evaluation), and
    /// the pair costs less than one right-hand side from N = 6 on (`cargo bench --bench core`).
    fn mass_times(&mut self, t: f64, y: &[f64], d: &[f64], out: &mut [f64]) -> Result<bool, SystemError> {
        self.inner.mass_times(t, y, d, out)
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SystemError> {
        self.charge(1)?;
        self.inner.rhs(t, y, dy)
    }
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut DMatrix<f64>) -> Result<bool, SystemError> {
        self.charge(JACOBIAN_COST)?;
        let provided = self.inner.jacobian(t, y, jac)?;
        if !provided {
            // The solver differentiates numerically: those evaluations are counted one by one.
            self.used -= JACOBIAN_COST;
        }
        Ok(provided)
    }
}

/// State matrix and equilibrium of the linear rung, derived from the loads (not state: it is
/// recomputed deterministically from `loads` and the cached static equilibrium).
#[derive(Debug, Clone)]
struct LinearCache {
    /// The loads of the step's start (v's ramp included) and the mean rates of v, P and alpha
    /// over the step (the field's through the coil lag).
    loads: Loads,
    rates: [f64; 3],
    a: DMatrix<f64>,
    y_s: Vec<f64>,
    forcing: Vec<f64>,
    forcing_rate: Vec<f64>,
}

/// Largest |q_i| (rad) a state may hold. Beyond it the pipe has wound round hundreds of times,
/// the quadrature (about 3.5 nodes per mode) no longer resolves sin th, and sin and cos fall
/// into their slow argument reduction: a restored state with q1 = -9.8e8 makes one step of
/// 0.01 T0 run 5 s within its work limit.
pub const MAX_COORDINATE: f64 = 1e4;

/// `InvalidState` unless every |q_i| <= [`MAX_COORDINATE`] (NaN included).
pub fn check_coordinates(q: &[f64]) -> Result<(), SimError> {
    match q.iter().find(|x| x.is_nan() || x.abs() > MAX_COORDINATE) {
        Some(x) => Err(SimError::InvalidState(format!(
            "generalised coordinate {} outside [-{MAX_COORDINATE:e}, {MAX_COORDINATE:e}] rad",
            crate::model::params::Num(*x)
        ))),
        None => Ok(()),
    }
}

/// `InvalidState` unless the integrator's warm data (its last step, Radau's Newton memory) fits
/// a system of dimension `dim` and is finite (a restored state; an inconsistent but finite one
/// is harmless: the integrator then starts afresh).
pub fn check_warm(state: &IntegratorState, dim: usize) -> Result<(), SimError> {
    if !state.fits(dim) {
        return Err(SimError::InvalidState(format!("integrator data of the wrong size for {dim} state entries")));
    }
    if !state.is_finite() {
        return Err(SimError::InvalidState("non-finite integrator data".into()));
    }
    if let Some(step) = &state.step {
        check_coordinates(&step.y[..dim / 2])?;
        // The continuous output is bounded by |y0| + sum |c_k| inside the step.
        if let Some(d) = &step.dense {
            let bound = (0..dim / 2).map(|i| d.y0[i].abs() + d.coef.iter().map(|c| c[i].abs()).sum::<f64>()).fold(0.0, f64::max);
            if bound > 4.0 * MAX_COORDINATE {
                return Err(SimError::InvalidState(format!("continuous output of the last step reaching {bound:e} rad")));
            }
        }
    }
    Ok(())
}

/// Whether `e` says that Newton's method found no equilibrium (rather than that the model
/// failed: a mass matrix that is not positive definite, say).
fn no_equilibrium_found(e: &SimError) -> bool {
    matches!(
        e,
        SimError::Statics(StaticsError::NoConvergence { .. })
            | SimError::Branch(BranchError::Statics(StaticsError::NoConvergence { .. }))
            | SimError::Branch(BranchError::NoEquilibrium { .. })
    )
}

/// A simulation: model, integrator and state.
#[derive(Debug, Clone)]
pub struct Simulation {
    config: SimConfig,
    model: Model,
    integrator: Integrator,
    state: SimState,
    linear: Option<LinearCache>,
    /// The branch rule's path in v at the current field (derived data: recomputed, never
    /// saved, since it is a function of the field and the configuration).
    path: Option<FlowPath>,
    /// `dv_cr/d(P, alpha)` at the field of `path`, or why not (derived data like the path,
    /// never saved).
    critical_sensitivity: Option<Result<CriticalSensitivity, SensitivityError>>,
    /// What the last quasistatic step met (a jump, or no stable equilibrium).
    quasistatic_note: Option<QuasistaticNote>,
    /// See [`Simulation::start_substitute`].
    start_substitute: Option<f64>,
    /// Scratch for the solution served from the integrator's last step.
    scratch: Vec<f64>,
    /// [`Reduction::Auto`]'s linearised pipe at `state.auto.analysis` (derived data: recomputed
    /// from that key after a restore).
    criterion: Option<ladder::Criterion>,
    /// The switches of [`Reduction::Auto`] since they were last taken (for the FMU's log).
    switches: Vec<Switch>,
}

/// What a quasistatic step met on its way, for the FMU to log.
#[derive(Debug, Clone, PartialEq)]
pub enum QuasistaticNote {
    /// The warm-started branch was lost (a fold or branch point between the last loads and
    /// these): the pipe snapped to the stable equilibrium with tip displacement `eta1`.
    Jump { loads: Loads, eta1_before: f64, eta1: f64 },
    /// No stable equilibrium at these loads: the state is the unstable one.
    Unstable { loads: Loads },
}

impl Simulation {
    /// A straight pipe at rest at tau = 0 with zero loads.
    pub fn new(config: SimConfig) -> Result<Simulation, SimError> {
        crate::model::params::check_range("coil_time_constant", config.coil_time_constant, 0.0, 1e6, "[0, 1e6] tau")
            .map_err(ModelError::from)?;
        if config.buckling_side != 1.0 && config.buckling_side != -1.0 {
            return Err(SimError::InvalidState(format!("buckling_side {} must be +1 or -1", config.buckling_side)));
        }
        crate::model::params::check_range("model_tolerance", config.model_tolerance, 1e-9, 0.1, "[1e-9, 0.1] L")
            .map_err(ModelError::from)?;
        let model = Model::new(config.params, config.disc, config.fidelity)?;
        let n = model.modes();
        let integrator = Integrator::new(config.method, 2 * n)?;
        Ok(Simulation {
            config,
            model,
            integrator,
            state: SimState {
                tau: 0.0,
                y: vec![0.0; 2 * n],
                loads: Loads::default(),
                integrator: IntegratorState::default(),
                analysis: AnalysisCache::default(),
                field: (0.0, 0.0),
                quasistatic_unstable: false,
                linear_reference: Vec::new(),
                auto: AutoState::default(),
            },
            linear: None,
            path: None,
            critical_sensitivity: None,
            quasistatic_note: None,
            start_substitute: None,
            scratch: Vec::new(),
            criterion: None,
            switches: Vec::new(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SimConfig {
        &self.config
    }

    /// The right-hand-side evaluations one [`Simulation::advance`] may make (None: unlimited),
    /// with [`WorkLimit::Auto`] resolved for this model's N and quadrature.
    pub fn rhs_limit(&self) -> Option<u64> {
        match self.config.work_limit {
            WorkLimit::Unlimited => None,
            WorkLimit::Auto => Some((AUTO_WORK / (self.model.modes() * self.model.quadrature().len()).max(1) as u64).max(1)),
            WorkLimit::Rhs(n) => Some(n),
        }
    }

    /// The model (for analyses at the current state).
    pub fn model(&mut self) -> &mut Model {
        &mut self.model
    }

    /// The current state.
    pub fn state(&self) -> &SimState {
        &self.state
    }

    /// Number of Galerkin modes.
    pub fn modes(&self) -> usize {
        self.model.modes()
    }

    /// q (first N entries of y).
    pub fn q(&self) -> &[f64] {
        &self.state.y[..self.modes()]
    }

    /// p = dq/dtau.
    pub fn p(&self) -> &[f64] {
        &self.state.y[self.modes()..]
    }

    /// Replace the state after checking it ([`SimState::validate`]).
    pub fn restore(&mut self, state: SimState) -> Result<(), SimError> {
        state.validate(self.modes())?;
        let mut state = state;
        // Warm data that does not give the state's own y at its tau (an edited state) is dropped:
        // the integrator then starts afresh there.
        let mut scratch = vec![0.0; state.y.len()];
        if !state.integrator.continues_at(state.tau, &state.y, &mut scratch) {
            state.integrator.restart();
        }
        self.state = state;
        self.integrator.state.clone_from(&self.state.integrator);
        self.linear = None;
        self.criterion = None;
        self.switches.clear();
        Ok(())
    }

    /// Set q and p directly (tau and loads unchanged).
    pub fn set_coordinates(&mut self, q: &[f64], p: &[f64]) -> Result<(), SimError> {
        let n = self.modes();
        if q.len() != n || p.len() != n || q.iter().chain(p).any(|v| !v.is_finite()) {
            return Err(SimError::InvalidState("q, p must have N finite entries".into()));
        }
        check_coordinates(q)?;
        self.state.y[..n].copy_from_slice(q);
        self.state.y[n..].copy_from_slice(p);
        self.state.integrator.restart();
        // Auto: a state set from outside may carry any transient; the criterion looks at it
        // from the exact model. The inputs' jumps before it are behind it.
        self.state.auto.active = Reduction::Full;
        self.state.auto.jump = [0.0; 3];
        Ok(())
    }

    /// Start at rest in the branch rule's equilibrium of the current loads
    /// (src/model/branches/); returns whether it is stable (false: none is left). Where no
    /// equilibrium is found at the loads, at rest in the path's last stable equilibrium (at v_cr:
    /// [`Simulation::start_substitute`]).
    pub fn start_at_equilibrium(&mut self) -> Result<bool, SimError> {
        self.state.field = (self.state.loads.p, self.state.loads.alpha);
        self.start_substitute = None;
        let q = match self.equilibrium() {
            Ok(q) => q,
            Err(e) if no_equilibrium_found(&e) => {
                // No equilibrium at the loads (past v_cr the unstable branch ends at a fold and the
                // branch search finds none): the pipe starts at rest where the path's stable
                // branch ends, the nearest state of rest the branch rule knows.
                let Ok(path) = self.flow_path() else { return Err(e) };
                let Some((v_end, q)) = path.knots.last().cloned() else { return Err(e) };
                self.start_substitute = Some(v_end);
                self.state.analysis.equilibrium_stable = false;
                q
            }
            Err(e) => return Err(e),
        };
        let stable = self.state.analysis.equilibrium_stable;
        let zero = vec![0.0; self.modes()];
        self.set_coordinates(&q, &zero)?;
        Ok(stable)
    }

    /// The options of the branch rule for this configuration.
    pub fn path_options(&self) -> PathOptions {
        PathOptions { side: self.config.buckling_side, ..PathOptions::default() }
    }

    /// The branch rule's path in v at the current (actual) field, computed when the field
    /// changed.
    fn flow_path(&mut self) -> Result<&FlowPath, SimError> {
        let l = self.effective_loads();
        if !self.path.as_ref().is_some_and(|p| p.p == l.p && p.alpha == l.alpha) {
            let opts = self.path_options();
            let v_max = CriticalOptions::default().v_max;
            self.path = Some(self.model.flow_path(l.p, l.alpha, v_max, &opts, &mut DynamicSettle::default())?);
            self.critical_sensitivity = None;
        }
        Ok(self.path.as_ref().expect("just computed"))
    }

    /// The v of the path's equilibrium [`Simulation::start_at_equilibrium`] started at because no
    /// equilibrium was found at the loads (None: it started at the loads' own).
    pub fn start_substitute(&self) -> Option<f64> {
        self.start_substitute
    }

    /// What the last quasistatic step met, if anything (taken: the next call returns None).
    pub fn take_quasistatic_note(&mut self) -> Option<QuasistaticNote> {
        self.quasistatic_note.take()
    }

    /// Set the held loads (their rates unchanged). A jump of v applies the impulse
    /// `M dp = -sqrt(beta) dv g(q)` when `flow_impulse` is true (the exact response to a step
    /// of v); P and alpha jump freely. A jump restarts the integrator (keeping its step size as
    /// the first guess); the same values again change nothing.
    pub fn set_loads(&mut self, v: f64, p: f64, alpha: f64, flow_impulse: bool) -> Result<(), SimError> {
        let new = Loads { v, p, alpha, ..self.state.loads };
        new.validate().map_err(ModelError::from)?;
        let field = if self.lag().is_none() { (p, alpha) } else { self.state.field };
        if new == self.state.loads && field == self.state.field {
            return Ok(());
        }
        let dv = v - self.state.loads.v;
        if flow_impulse && dv != 0.0 {
            let n = self.modes();
            let (q, p) = self.state.y.split_at_mut(n);
            self.model.apply_flow_jump(q, p, dv)?;
        }
        if self.config.reduction == Reduction::Auto {
            let j = &mut self.state.auto.jump;
            j[0] += v - self.state.loads.v;
            j[1] += p - self.state.loads.p;
            j[2] += alpha - self.state.loads.alpha;
        }
        self.state.loads = new;
        self.state.field = field;
        self.state.integrator.restart();
        Ok(())
    }

    /// Set dv/dtau from now on (v ramps linearly inside the steps; its rate enters the force).
    /// A new rate changes the equation of motion from the current point on: the integrator
    /// goes back to it (dropping the part of its last step past it) but keeps its step size and
    /// Jacobian; the same rate again changes nothing.
    pub fn set_flow_rate(&mut self, v_rate: f64) -> Result<(), SimError> {
        self.set_rates(Loads { v_rate, ..self.state.loads })
    }

    /// Set dP/dtau and dalpha/dtau from now on: P and alpha ramp linearly inside the steps
    /// (the field follows through the coil lag, if any), like v with [`Simulation::set_flow_rate`].
    pub fn set_field_rate(&mut self, p_rate: f64, alpha_rate: f64) -> Result<(), SimError> {
        self.set_rates(Loads { p_rate, alpha_rate, ..self.state.loads })
    }

    /// New rates of the loads: validated, then the integrator goes back to the current point.
    fn set_rates(&mut self, new: Loads) -> Result<(), SimError> {
        new.validate().map_err(ModelError::from)?;
        if new != self.state.loads {
            self.state.loads = new;
            self.state.integrator.rewind();
        }
        Ok(())
    }

    /// Advance by `dtau`; on success v, P and alpha have moved along their ramps. The
    /// integrator stays warm across calls (its last step may end past the new tau, which is
    /// then served by its continuous output). On error the state is left as it was before the
    /// call.
    pub fn advance(&mut self, dtau: f64) -> Result<Stats, SimError> {
        if !(dtau.is_finite() && dtau >= 0.0) {
            return Err(SimError::InvalidState(format!("step {dtau} must be finite and >= 0")));
        }
        match self.config.reduction {
            Reduction::Auto => self.advance_auto(dtau),
            rung => self.advance_rung(rung, dtau),
        }
    }

    /// One step of `dtau` with one rung (Full, Linear or Quasistatic).
    fn advance_rung(&mut self, rung: Reduction, dtau: f64) -> Result<Stats, SimError> {
        let mut tau = self.state.tau;
        let t_end = tau + dtau;
        // The linear system is that of the loads at the step's start: it changes from one step
        // to the next while they move (ramps, or a field still lagging behind its command), and
        // the integrator must not run on with the last one's.
        let new_linear_system = rung == Reduction::Linear && dtau > 0.0 && self.inputs_move();
        if rung != Reduction::Quasistatic && dtau > 0.0 && !new_linear_system {
            // A target inside the integrator's last step: its continuous output, no stepping.
            self.scratch.resize(self.state.y.len(), 0.0);
            let ig = &self.state.integrator;
            if ig.fits(self.scratch.len()) && ig.serve(t_end, &mut self.scratch) && self.scratch.iter().all(|x| x.is_finite()) {
                self.state.y.copy_from_slice(&self.scratch);
                self.finish_step(dtau);
                return Ok(Stats::default());
            }
        }
        let mut y = self.state.y.clone();
        self.integrator.state.clone_from(&self.state.integrator);
        if new_linear_system {
            self.integrator.state.rewind();
        }
        let limit = self.rhs_limit().unwrap_or(u64::MAX);
        let metered = |integrator: &mut Integrator, ode: &mut dyn OdeSystem, tau: &mut f64, y: &mut [f64]| {
            let mut sys = Metered { inner: ode, used: 0, limit, exceeded: false };
            let result = integrator.continue_to(&mut sys, tau, y, t_end);
            match result {
                Err(SolverError::System { t, .. }) if sys.exceeded => Err(SimError::WorkLimit { limit, tau: t, tau_end: t_end }),
                r => Ok(r?),
            }
        };
        let stats = match rung {
            Reduction::Full | Reduction::Auto => {
                let lag = self.lag();
                let mut ode = PipeOde { model: &mut self.model, loads: self.state.loads, tau0: tau, lag };
                metered(&mut self.integrator, &mut ode, &mut tau, &mut y)?
            }
            Reduction::Linear => {
                self.update_linearisation(dtau)?;
                let lin = self.linear.as_ref().expect("update_linearisation fills the cache");
                let (forcing, forcing_rate) = (&lin.forcing[..], &lin.forcing_rate[..]);
                let mut ode = LinearOde { a: &lin.a, y_s: &lin.y_s, forcing, forcing_rate, t0: tau };
                metered(&mut self.integrator, &mut ode, &mut tau, &mut y)?
            }
            Reduction::Quasistatic => {
                let n = self.modes();
                let mut loads = self.state.loads.after(dtau);
                if let Some(lag) = self.lag() {
                    (loads.p, loads.alpha) = lag.at(&self.state.loads, dtau);
                }
                let (q, iterations) = self.quasistatic_step(&loads, &y[..n])?;
                y[..n].copy_from_slice(&q);
                y[n..].iter_mut().for_each(|p| *p = 0.0);
                Stats { rhs_calls: iterations, accepted: 1, ..Stats::default() }
            }
        };
        self.state.y = y;
        std::mem::swap(&mut self.state.integrator, &mut self.integrator.state);
        self.finish_step(dtau);
        Ok(stats)
    }

    /// The end of a successful step of `dtau`: tau, and the loads and field along their ramps.
    fn finish_step(&mut self, dtau: f64) {
        self.state.tau += dtau;
        self.state.field = match self.lag() {
            Some(lag) => lag.at(&self.state.loads, dtau),
            None => {
                let l = self.state.loads.after(dtau);
                (l.p, l.alpha)
            }
        };
        self.state.loads = self.state.loads.after(dtau);
    }

    /// Whether the loads the pipe feels move during the next step: a ramp, or a field still
    /// lagging behind its command.
    fn inputs_move(&self) -> bool {
        self.state.loads.ramps() || (self.lag().is_some() && self.state.field != (self.state.loads.p, self.state.loads.alpha))
    }

    /// One quasistatic step to `loads` from the equilibrium `q_prev`: Newton warm-started from
    /// it; where that loses the stable branch (no convergence, or an unstable equilibrium: a
    /// fold or branch point was passed), the stable equilibrium the dynamics settle on from
    /// `q_prev` (nudged to the `buckling_side` along the least stable mode, for a symmetric
    /// start); where there is none, the unstable equilibrium, noted for the FMU's warning.
    fn quasistatic_step(&mut self, loads: &Loads, q_prev: &[f64]) -> Result<(Vec<f64>, u64), SimError> {
        let steady = Loads { v_rate: 0.0, ..*loads };
        let newton = self.model.newton_static(&steady, q_prev, Default::default());
        if let Ok(sol) = &newton {
            // The branch is kept while det K_q > 0 (necessary for stability: the eigenvalues of
            // the linearisation multiply to det(M^-1 K_q)); a fold or branch point between the
            // two loads flips it. A Hopf crossing keeps it: the FMU checks the eigenvalues.
            if Model::statically_stable(&sol.stiffness, steady.v) {
                self.state.quasistatic_unstable = false;
                return Ok((sol.q.clone(), sol.iterations as u64));
            }
            if self.state.quasistatic_unstable {
                self.quasistatic_note = Some(QuasistaticNote::Unstable { loads: steady });
                return Ok((sol.q.clone(), sol.iterations as u64));
            }
        }
        let start = self.model.nudged_towards(q_prev, &steady, self.config.buckling_side)?;
        let eta1_before = self.model.tip_displacement(q_prev)?.eta1;
        match DynamicSettle::default()
            .settle(&mut self.model, &steady, &start)
            .map_err(|reason| SimError::Branch(BranchError::Settle { parameter: "the inputs", at: self.state.tau, reason }))?
        {
            Some(q) => {
                let eta1 = self.model.tip_displacement(&q)?.eta1;
                self.state.quasistatic_unstable = false;
                self.quasistatic_note = Some(QuasistaticNote::Jump { loads: steady, eta1_before, eta1 });
                Ok((q, 0))
            }
            None => {
                // Newton's equilibrium, else the least unstable one the branch search finds.
                let (q, iterations) = match newton {
                    Ok(sol) => (sol.q, sol.iterations as u64),
                    Err(e) => (self.model.least_unstable_equilibrium(&steady, &[q_prev.to_vec()])?.ok_or(e)?, 0),
                };
                self.state.quasistatic_unstable = true;
                self.quasistatic_note = Some(QuasistaticNote::Unstable { loads: steady });
                Ok((q, iterations))
            }
        }
    }

    /// The coil lag of the next step, if the configuration has one.
    fn lag(&self) -> Option<FieldLag> {
        (self.config.coil_time_constant > 0.0).then_some(FieldLag {
            tau_c: self.config.coil_time_constant,
            p0: self.state.field.0,
            alpha0: self.state.field.1,
        })
    }

    /// The loads the pipe feels now: the held flow and the actual (lagged) field.
    pub fn effective_loads(&self) -> Loads {
        Loads { p: self.state.field.0, alpha: self.state.field.1, ..self.state.loads }
    }

    /// The loads of the right-hand side now: the held flow without its ramp and the field the
    /// pipe feels (Model Exchange's view: the master integrates, the inputs are held).
    fn rhs_loads(&self) -> Loads {
        Loads { v_rate: 0.0, ..self.effective_loads() }
    }

    /// `dy/dtau = (p, a(q, p))` at the current state under [`Simulation::effective_loads`]
    /// without the ramp of v (eq. 34 in first-order form, the right-hand side the integrators use).
    pub fn derivatives(&mut self, out: &mut [f64]) -> Result<(), SimError> {
        let loads = self.rhs_loads();
        let tau = self.state.tau;
        let y = self.state.y.clone();
        let mut ode = PipeOde { model: &mut self.model, loads, tau0: tau, lag: None };
        ode.rhs(tau, &y, out).map_err(|e| SimError::InvalidState(format!("right-hand side at tau = {tau}: {e}")))
    }

    /// `d(dy/dtau)/d(y, v, P, alpha)` at the current state (2N x (2N + 3)): the first-order
    /// block `[[0, I], [da/dq, da/dp]]` ([`Model::acceleration_derivatives`]) beside the input
    /// columns `[0; da/du]` ([`Model::input_jacobian`]), under the loads of [`Simulation::derivatives`].
    pub fn jacobian(&mut self) -> Result<DMatrix<f64>, SimError> {
        let loads = self.rhs_loads();
        let n = self.modes();
        let (q, p) = self.state.y.split_at(n);
        let (da_dq, da_dp) = self.model.acceleration_derivatives(q, p, &loads)?;
        let inputs = self.model.input_jacobian(q, p, &loads)?;
        let mut j = DMatrix::zeros(2 * n, 2 * n + 3);
        crate::model::jacobian::fill_first_order(&da_dq, &da_dp, &mut j);
        j.view_mut((n, 2 * n), (n, 3)).copy_from(&inputs);
        Ok(j)
    }

    /// The branch rule's equilibrium of the current (steady) loads (src/model/branches/),
    /// with its stability margin, cached in the state.
    pub fn equilibrium(&mut self) -> Result<Vec<f64>, SimError> {
        let l = self.effective_loads();
        let key = Some((l.v, l.p, l.alpha));
        if self.state.analysis.margin_key != key || self.state.analysis.static_q.len() != self.model.modes() {
            let opts = self.path_options();
            let eq = match self.flow_path() {
                Ok(_) => {
                    let path = self.path.as_ref().expect("computed");
                    self.model.equilibrium_on_path(path, l.v, &opts, &mut DynamicSettle::default())?
                }
                // The path's scan up to v_max failed beyond the loads' v: the rule's path up to v
                // alone gives the same equilibrium.
                Err(_) => self.model.path_equilibrium(&l, &opts, &mut DynamicSettle::default())?,
            };
            let steady = Loads { v_rate: 0.0, ..l };
            let margin = self.model.stability_at(&eq.q, &steady)?.max_real;
            let cache = &mut self.state.analysis;
            cache.stability_margin = margin;
            cache.static_q = eq.q;
            cache.equilibrium_stable = eq.stable;
            cache.margin_key = key;
        }
        Ok(self.state.analysis.static_q.clone())
    }

    /// How many stable equilibria the branch search finds at the current loads (2 or more:
    /// the pipe is bistable and can snap), cached in the state; an error beyond
    /// [`crate::model::branches::SEARCH_VERIFIED_P`].
    pub fn stable_equilibria(&mut self) -> Result<i32, SimError> {
        let l = self.effective_loads();
        let key = Some((l.v, l.p, l.alpha));
        if self.state.analysis.equilibria_key != key {
            let q = self.equilibrium()?;
            let count = self.model.stable_equilibrium_count(&Loads { v_rate: 0.0, ..l }, &[q])?;
            let cache = &mut self.state.analysis;
            cache.stable_equilibria = count;
            cache.equilibria_key = key;
        }
        Ok(self.state.analysis.stable_equilibria)
    }

    /// Recompute A, y_s and the ramps' forcing of the linear rung when the loads or their rates
    /// changed. The reference follows the inputs as the quasistatic rung does (the branch rule
    /// applied along the input history: warm-started, snapping where its branch is lost), from the
    /// branch rule's equilibrium at the first step; it is part of the state, so a restored run
    /// continues bit-identically. Inputs that ramp over the step (mean rates over `dtau`, the
    /// field's through its lag) enter at first order, `B du/dtau (t - t0)`, with v's own ramp
    /// force `f(y_s, u_0)`: the linearisation about the start of the step along its inputs
    /// (docs/model.md M22), so a ramped sweep is no staircase of references.
    fn update_linearisation(&mut self, dtau: f64) -> Result<(), SimError> {
        let moving = self.effective_loads();
        let loads = Loads { v_rate: 0.0, ..moving };
        let rates = if dtau > 0.0 && self.inputs_move() {
            let (p1, alpha1) = match self.lag() {
                Some(lag) => lag.at(&self.state.loads, dtau),
                None => {
                    let l = self.state.loads.after(dtau);
                    (l.p, l.alpha)
                }
            };
            [moving.v_rate, (p1 - loads.p) / dtau, (alpha1 - loads.alpha) / dtau]
        } else {
            [moving.v_rate, 0.0, 0.0]
        };
        let n = self.modes();
        if self.linear.as_ref().is_some_and(|c| c.loads == loads && c.rates == rates) && self.state.linear_reference.len() == n {
            return Ok(());
        }
        let q_s = if self.state.linear_reference.len() == n {
            let previous = self.state.linear_reference.clone();
            self.quasistatic_step(&loads, &previous)?.0
        } else {
            let q = self.equilibrium()?;
            if !self.state.analysis.equilibrium_stable {
                self.state.quasistatic_unstable = true;
                self.quasistatic_note = Some(QuasistaticNote::Unstable { loads });
            }
            q
        };
        self.state.linear_reference = q_s.clone();
        let a = self.model.linearise(&q_s, &loads)?.state_matrix()?;
        let mut forcing = vec![0.0; 2 * n];
        let mut forcing_rate = vec![0.0; 2 * n];
        let zero = vec![0.0; n];
        if rates[0] != 0.0 {
            self.model.acceleration(&q_s, &zero, &moving, &mut forcing[n..])?;
        }
        if rates.iter().any(|&r| r != 0.0) {
            let b = self.model.input_jacobian(&q_s, &zero, &loads)?;
            for i in 0..n {
                forcing_rate[n + i] = (0..3).map(|k| b[(i, k)] * rates[k]).sum();
            }
        }
        let mut y_s = q_s;
        y_s.resize(2 * n, 0.0);
        self.linear = Some(LinearCache { loads, rates, a, y_s, forcing, forcing_rate });
        Ok(())
    }

    /// v_cr and the stability margin for the current loads, recomputed only when P, alpha
    /// (or v, for the margin) changed since the last call.
    pub fn analysis(&mut self) -> Result<Analysis, SimError> {
        let l = self.effective_loads();
        if self.state.analysis.critical_key != Some((l.p, l.alpha)) {
            let v_max = CriticalOptions::default().v_max;
            let c = self.flow_path()?.critical.clone();
            let cache = &mut self.state.analysis;
            cache.critical_velocity = c.v_cr.unwrap_or(v_max);
            cache.stable_to_v_max = c.v_cr.is_none();
            cache.instability = c.kind.code();
            cache.critical_key = Some((l.p, l.alpha));
        }
        self.equilibrium()?;
        let cache = &self.state.analysis;
        Ok(Analysis {
            critical_velocity: cache.critical_velocity,
            stable_to_v_max: cache.stable_to_v_max,
            stability_margin: cache.stability_margin,
            instability: match cache.instability {
                1 => Instability::Flutter,
                2 => Instability::Divergence,
                _ => Instability::None,
            },
        })
    }

    /// `dv_cr/dP` and `dv_cr/dalpha` at the field the pipe feels (the FMU's `dvcr_dBa` over
    /// `P_per_Ba` and `dvcr_dalpha`; docs/model.md M36), from the branch rule's path of
    /// [`Simulation::analysis`]: implicit derivatives at the crossing, 0 where v_cr is constant
    /// nearby ([`Model::critical_velocity_sensitivity`]); cached with the path.
    pub fn critical_velocity_sensitivity(&mut self) -> Result<CriticalSensitivity, SimError> {
        self.flow_path()?;
        if self.critical_sensitivity.is_none() {
            let path = self.path.as_ref().expect("computed");
            let pars = [DesignParameter::MagneticLoad, DesignParameter::FieldAngle];
            self.critical_sensitivity = Some(self.model.critical_velocity_sensitivity(path, &pars));
        }
        Ok(self.critical_sensitivity.clone().expect("computed")?)
    }

    /// Tip displacements of the current state.
    pub fn tip(&mut self) -> Result<Tip, SimError> {
        let n = self.modes();
        let q = self.state.y[..n].to_vec();
        Ok(self.model.tip_displacement(&q)?)
    }

    /// Centreline at the sampler's points.
    pub fn shape(&mut self, sampler: &ShapeSampler, x: &mut [f64], y: &mut [f64]) -> Result<(), SimError> {
        let n = self.modes();
        let q = self.state.y[..n].to_vec();
        Ok(sampler.sample(&mut self.model, &q, x, y)?)
    }
}
