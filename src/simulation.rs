//! A time simulation of the pipe: the model's equation of motion in first-order form
//! (eq. 34) advanced by an integrator, with held inputs, flow ramps and flow jumps
//! (MODEL.md, "Unsteady flow at communication points"). No FMI here: the FMU wraps this.

use nalgebra::DMatrix;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::model::kinematics::{ShapeSampler, Tip};
use crate::model::stability::{CriticalOptions, StabilityError};
use crate::model::statics::StaticsError;
use crate::model::{Discretisation, Fidelity, Loads, Model, ModelError, Params};
use crate::solver::{Integrator, IntegratorState, Method, OdeSystem, SolverError, Stats, SystemError};

/// The rung of the model ladder: how much of the dynamics a scene pays for (issue 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Reduction {
    /// The full nonlinear dynamics (exact or cubic, per `SimConfig::fidelity`).
    #[default]
    Full,
    /// Linearised about the static equilibrium of the current loads (MODEL.md "Stability"):
    /// `y' = A (y - y_s)`; exact kinematics of the outputs. A and y_s follow the loads.
    Linear,
    /// The static equilibrium of the loads at each communication point, warm-started from the
    /// last one (p = 0). Valid below v_cr for inputs slow against the first natural period.
    Quasistatic,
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
    /// Loads held over the next step (v, dv/dtau, P, alpha).
    pub loads: Loads,
    /// Integrator state (next step size, counters).
    pub integrator: IntegratorState,
    /// Cached analyses (part of the state so that a restored run continues bit-identically).
    pub analysis: AnalysisCache,
    /// The field the pipe feels now, (P, alpha): equal to the command in `loads` without a coil
    /// lag, else relaxing towards it with `SimConfig::coil_time_constant`.
    pub field: (f64, f64),
}

/// Cached results of the stability analyses, keyed by the loads they were computed for.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct AnalysisCache {
    /// (P, alpha) of `critical_velocity`.
    pub critical_key: Option<(f64, f64)>,
    pub critical_velocity: f64,
    pub stable_to_v_max: bool,
    /// (v, P, alpha) of `stability_margin` and `static_q`.
    pub margin_key: Option<(f64, f64, f64)>,
    pub stability_margin: f64,
    /// Static equilibrium of the margin's loads (warm start of the next one).
    pub static_q: Vec<f64>,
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
}

/// The right-hand side `y' = [p; -M^-1 N]` with v ramping at `loads.v_rate` from `tau0`.
struct PipeOde<'a> {
    model: &'a mut Model,
    loads: Loads,
    tau0: f64,
    lag: Option<FieldLag>,
}

/// The coil lag over one step: `x(t) = x_cmd + (x0 - x_cmd) exp(-(t - tau0) / tau_c)`, exact for
/// a command held over the step.
#[derive(Debug, Clone, Copy)]
struct FieldLag {
    tau_c: f64,
    p0: f64,
    alpha0: f64,
}

impl FieldLag {
    /// (P, alpha) after `dt` towards the commands `p`, `alpha`.
    fn at(&self, p: f64, alpha: f64, dt: f64) -> (f64, f64) {
        let decay = (-dt / self.tau_c).exp();
        (p + (self.p0 - p) * decay, alpha + (self.alpha0 - alpha) * decay)
    }
}

impl PipeOde<'_> {
    /// The loads at time t inside the step: v on its ramp, the field on its lag.
    fn loads_at(&self, t: f64) -> Loads {
        let mut loads = self.loads;
        if loads.v_rate != 0.0 {
            loads.v += loads.v_rate * (t - self.tau0);
        }
        if let Some(lag) = &self.lag {
            (loads.p, loads.alpha) = lag.at(loads.p, loads.alpha, t - self.tau0);
        }
        loads
    }

    /// Whether Radau's Newton iterations should run on the inertia residual: the exact model
    /// (the cubic one has no residual) from [`RESIDUAL_NEWTON_MIN_MODES`] on.
    fn residual_form(&self) -> bool {
        self.model.fidelity() == Fidelity::Exact && self.model.modes() >= RESIDUAL_NEWTON_MIN_MODES
    }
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
        let n = self.model.modes();
        let loads = self.loads_at(t);
        let (q, p) = y.split_at(n);
        Ok(self.model.inertia_residual(q, p, a, &loads, r)?)
    }
    fn mass_times(&mut self, _t: f64, y: &[f64], d: &[f64], out: &mut [f64]) -> Result<bool, SystemError> {
        if !self.residual_form() {
            return Ok(false);
        }
        Ok(self.model.mass_times(&y[..self.model.modes()], d, out)?)
    }
    /// Free right after the right-hand side at the same y (the model keeps its factor).
    fn mass_cholesky(&mut self, _t: f64, y: &[f64], l: &mut DMatrix<f64>) -> Result<bool, SystemError> {
        if !self.residual_form() {
            return Ok(false);
        }
        l.copy_from(&self.model.mass_cholesky(&y[..self.model.modes()])?);
        Ok(true)
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        let n = self.model.modes();
        let loads = self.loads_at(t);
        let (q, p) = y.split_at(n);
        let (dq, dp) = dy.split_at_mut(n);
        dq.copy_from_slice(p);
        self.model.acceleration(q, p, &loads, dp)?;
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
        jac.fill(0.0);
        for i in 0..n {
            jac[(i, n + i)] = 1.0;
            for k in 0..n {
                jac[(n + i, k)] = j.d_dq[(i, k)];
                jac[(n + i, n + k)] = j.d_dp[(i, k)];
            }
        }
        Ok(true)
    }
}

/// The linearised system `y' = A (y - y_s)` about a static equilibrium.
struct LinearOde<'a> {
    a: &'a DMatrix<f64>,
    y_s: &'a [f64],
}

impl OdeSystem for LinearOde<'_> {
    fn dim(&self) -> usize {
        self.y_s.len()
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Box<dyn std::error::Error + Send + Sync>> {
        let n = self.y_s.len();
        for i in 0..n {
            let mut acc = 0.0;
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
    loads: Loads,
    a: DMatrix<f64>,
    y_s: Vec<f64>,
}

/// Largest |q_i| (rad) a state may hold. Beyond it the pipe has wound round hundreds of times,
/// the quadrature (about 3.5 nodes per mode) no longer resolves sin th, and sin and cos fall
/// into their slow argument reduction: a restored state with q1 = -9.8e8 made one step of
/// 0.01 T0 run 5 s within its work limit (found by cargo fuzz).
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

/// A simulation: model, integrator and state.
#[derive(Debug, Clone)]
pub struct Simulation {
    config: SimConfig,
    model: Model,
    integrator: Integrator,
    state: SimState,
    linear: Option<LinearCache>,
}

impl Simulation {
    /// A straight pipe at rest at tau = 0 with zero loads.
    pub fn new(config: SimConfig) -> Result<Simulation, SimError> {
        crate::model::params::check_range("coil_time_constant", config.coil_time_constant, 0.0, 1e6, "[0, 1e6] tau")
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
            },
            linear: None,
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

    /// Replace the state after checking its size and that every number is finite.
    pub fn restore(&mut self, state: SimState) -> Result<(), SimError> {
        if state.y.len() != 2 * self.modes() {
            return Err(SimError::InvalidState(format!("{} state entries, expected {}", state.y.len(), 2 * self.modes())));
        }
        check_coordinates(&state.y[..self.modes()])?;
        if !state.tau.is_finite()
            || state.y.iter().any(|v| !v.is_finite())
            || !state.integrator.h_next.is_finite()
            || state.integrator.h_next < 0.0
        {
            return Err(SimError::InvalidState("non-finite values".into()));
        }
        state.loads.validate().map_err(|e| SimError::InvalidState(e.to_string()))?;
        Loads { p: state.field.0, alpha: state.field.1, ..state.loads }.validate().map_err(|e| SimError::InvalidState(e.to_string()))?;
        self.state = state;
        self.integrator.state = self.state.integrator;
        self.linear = None;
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
        self.state.integrator.h_next = 0.0;
        Ok(())
    }

    /// Start at rest in the static equilibrium of the current loads (continuation from straight).
    pub fn start_at_equilibrium(&mut self) -> Result<(), SimError> {
        self.state.field = (self.state.loads.p, self.state.loads.alpha);
        let sol = self.model.static_equilibrium(&self.state.loads, None)?;
        let zero = vec![0.0; self.modes()];
        self.set_coordinates(&sol.q, &zero)
    }

    /// Set the held loads. A jump of v applies the impulse `M dp = -sqrt(beta) dv g(q)` when
    /// `flow_impulse` is true (the exact response to a step of v); P and alpha jump freely.
    pub fn set_loads(&mut self, v: f64, p: f64, alpha: f64, flow_impulse: bool) -> Result<(), SimError> {
        let new = Loads { v, p, alpha, v_rate: self.state.loads.v_rate };
        new.validate().map_err(ModelError::from)?;
        let dv = v - self.state.loads.v;
        if flow_impulse && dv != 0.0 {
            let n = self.modes();
            let (q, p) = self.state.y.split_at_mut(n);
            self.model.apply_flow_jump(q, p, dv)?;
            self.state.integrator.h_next = 0.0;
        }
        self.state.loads = new;
        if self.lag().is_none() {
            self.state.field = (p, alpha);
        }
        Ok(())
    }

    /// Set dv/dtau for the next step (v ramps linearly inside it; its rate enters the force).
    pub fn set_flow_rate(&mut self, v_rate: f64) -> Result<(), SimError> {
        let new = Loads { v_rate, ..self.state.loads };
        new.validate().map_err(ModelError::from)?;
        self.state.loads = new;
        Ok(())
    }

    /// Advance by `dtau`; on success v has moved along its ramp. On error the state is left
    /// as it was before the call.
    pub fn advance(&mut self, dtau: f64) -> Result<Stats, SimError> {
        if !(dtau.is_finite() && dtau >= 0.0) {
            return Err(SimError::InvalidState(format!("step {dtau} must be finite and >= 0")));
        }
        let mut y = self.state.y.clone();
        let mut tau = self.state.tau;
        let t_end = tau + dtau;
        self.integrator.state = self.state.integrator;
        let limit = self.rhs_limit().unwrap_or(u64::MAX);
        let metered = |integrator: &mut Integrator, ode: &mut dyn OdeSystem, tau: &mut f64, y: &mut [f64]| {
            let mut sys = Metered { inner: ode, used: 0, limit, exceeded: false };
            let result = integrator.advance(&mut sys, tau, y, t_end);
            match result {
                Err(SolverError::System { t, .. }) if sys.exceeded => Err(SimError::WorkLimit { limit, tau: t, tau_end: t_end }),
                r => Ok(r?),
            }
        };
        let stats = match self.config.reduction {
            Reduction::Full => {
                let lag = self.lag();
                let mut ode = PipeOde { model: &mut self.model, loads: self.state.loads, tau0: tau, lag };
                metered(&mut self.integrator, &mut ode, &mut tau, &mut y)?
            }
            Reduction::Linear => {
                self.update_linearisation()?;
                let lin = self.linear.as_ref().expect("update_linearisation fills the cache");
                let mut ode = LinearOde { a: &lin.a, y_s: &lin.y_s };
                metered(&mut self.integrator, &mut ode, &mut tau, &mut y)?
            }
            Reduction::Quasistatic => {
                let n = self.modes();
                let mut loads = self.state.loads;
                loads.v += loads.v_rate * dtau;
                if let Some(lag) = self.lag() {
                    (loads.p, loads.alpha) = lag.at(loads.p, loads.alpha, dtau);
                }
                let sol = self.model.static_equilibrium(&loads, Some(&y[..n]))?;
                y[..n].copy_from_slice(&sol.q);
                y[n..].iter_mut().for_each(|p| *p = 0.0);
                Stats { rhs_calls: sol.iterations as u64, accepted: 1, ..Stats::default() }
            }
        };
        self.state.y = y;
        self.state.tau = t_end;
        self.state.integrator = self.integrator.state;
        if self.state.loads.v_rate != 0.0 {
            self.state.loads.v += self.state.loads.v_rate * dtau;
        }
        self.state.field = match self.lag() {
            Some(lag) => lag.at(self.state.loads.p, self.state.loads.alpha, dtau),
            None => (self.state.loads.p, self.state.loads.alpha),
        };
        Ok(stats)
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

    /// The static equilibrium of the current (steady) loads, cached in the state and
    /// warm-started from the previous one.
    pub fn equilibrium(&mut self) -> Result<Vec<f64>, SimError> {
        let l = self.effective_loads();
        let key = Some((l.v, l.p, l.alpha));
        let cache = &mut self.state.analysis;
        if cache.margin_key != key || cache.static_q.len() != self.model.modes() {
            let warm = if cache.static_q.len() == self.model.modes() { Some(cache.static_q.clone()) } else { None };
            let (margin, q) = self.model.stability_margin(&Loads { v_rate: 0.0, ..l }, warm.as_deref())?;
            cache.stability_margin = margin;
            cache.static_q = q;
            cache.margin_key = key;
        }
        Ok(cache.static_q.clone())
    }

    /// Recompute A and y_s of the linear rung when the loads changed.
    fn update_linearisation(&mut self) -> Result<(), SimError> {
        let loads = Loads { v_rate: 0.0, ..self.effective_loads() };
        if self.linear.as_ref().is_some_and(|c| c.loads == loads) {
            return Ok(());
        }
        let q_s = self.equilibrium()?;
        let a = self.model.linearise(&q_s, &loads)?.state_matrix()?;
        let mut y_s = q_s;
        y_s.resize(2 * self.modes(), 0.0);
        self.linear = Some(LinearCache { loads, a, y_s });
        Ok(())
    }

    /// v_cr and the stability margin for the current loads, recomputed only when P, alpha
    /// (or v, for the margin) changed since the last call.
    pub fn analysis(&mut self) -> Result<Analysis, SimError> {
        let l = self.effective_loads();
        let cache = &mut self.state.analysis;
        if cache.critical_key != Some((l.p, l.alpha)) {
            let opts = CriticalOptions::default();
            let c = self.model.critical_velocity(l.p, l.alpha, opts)?;
            cache.critical_velocity = c.v_cr.unwrap_or(opts.v_max);
            cache.stable_to_v_max = c.v_cr.is_none();
            cache.critical_key = Some((l.p, l.alpha));
        }
        self.equilibrium()?;
        let cache = &self.state.analysis;
        Ok(Analysis {
            critical_velocity: cache.critical_velocity,
            stable_to_v_max: cache.stable_to_v_max,
            stability_margin: cache.stability_margin,
        })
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
