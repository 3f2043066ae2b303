//! The safe FMU instance: the FMI 2.0 co-simulation state machine, the variables and doStep.
//! Physics, caching of analyses and the integrator live in [`Simulation`]; this file only maps
//! FMI calls onto it. Every error is an [`FmuError`]; `mod.rs` turns them into statuses.

use std::collections::HashMap;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::logging::{Category, Level, Logger};
use super::state::{self, Snapshot, StateError};
use super::variables::{lookup, start, vr, Causality, VarType, ME_MODES, SHAPE_POINTS};
use crate::model::kinematics::{ShapeSampler, Tip};
use crate::model::params::Num;
use crate::model::{basis, quadrature, Discretisation, Fidelity, Loads, Params};
use crate::simulation::{QuasistaticNote, Reduction, SimConfig, SimError, Simulation, WorkLimit};
use crate::solver::Method;

/// The FMI 2.0 co-simulation states an instance can be in (FMI 2.0.4, section 4.2.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// After fmi2Instantiate or fmi2Reset: parameters and inputs can be set.
    Instantiated,
    /// Between fmi2EnterInitializationMode and fmi2ExitInitializationMode.
    InitializationMode,
    /// Ready for fmi2DoStep.
    StepComplete,
    /// A step could not be completed (fmi2DoStep returned fmi2Discard); the FMU asks to terminate.
    StepFailed,
    /// After fmi2Terminate.
    Terminated,
    /// Model Exchange: after fmi2ExitInitializationMode or fmi2EnterEventMode (the model has no
    /// events: fmi2NewDiscreteStates reports nothing to do).
    EventMode,
    /// Model Exchange: after fmi2EnterContinuousTimeMode; the master integrates the states.
    ContinuousTimeMode,
    /// A call returned fmi2Error: only fmi2Reset, fmi2SetFMUstate, fmi2FreeInstance and
    /// diagnostic reads are accepted.
    Error,
}

/// The interface an instance was created for (fmi2Instantiate's fmuType).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Interface {
    ModelExchange,
    CoSimulation,
}

/// Phases in which a simulation state exists.
const INITIALISED: [Phase; 5] = [Phase::StepComplete, Phase::StepFailed, Phase::Terminated, Phase::EventMode, Phase::ContinuousTimeMode];

/// The flow velocities over which the model and its numerics were verified (the paper's range up
/// to v = 12, the integrator failure tests up to v = 20; docs/fmu.md, "Validated ranges").
pub const VALIDATED_V: (f64, f64) = (0.0, 20.0);

/// The largest |P| over which they were verified (the paper's P <= 15; statics, branches and
/// quadrature tests up to P = 20; docs/fmu.md, "Validated ranges").
pub const VALIDATED_P: f64 = 20.0;

/// The FMU's parameters (all `fixed`: set before initialisation).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Parameters {
    pub beta: f64,
    pub gamma: f64,
    pub mu: f64,
    pub segments: i32,
    pub modes: i32,
    pub p_per_ba: f64,
    pub t0: f64,
    pub length: f64,
    pub model: i32,
    pub solver: i32,
    pub tolerance: f64,
    pub rk4_step: f64,
    pub nodes_per_panel: i32,
    pub initial_state: i32,
    pub initial_perturbation: f64,
    pub flow_impulse: bool,
    /// Coil time constant (s); 0 = no lag.
    pub coil_time_constant: f64,
    /// Right-hand-side evaluations one fmi2DoStep may make; 0 = automatic (`WorkLimit::Auto`).
    pub max_rhs_per_step: i32,
    /// +1 or -1: the side of a symmetric branch point (`SimConfig::buckling_side`).
    pub buckling_side: i32,
}

impl Default for Parameters {
    fn default() -> Self {
        Parameters {
            beta: start::BETA,
            gamma: start::GAMMA,
            mu: start::MU,
            segments: start::S,
            modes: start::N,
            p_per_ba: start::P_PER_BA,
            t0: start::T0,
            length: start::L,
            model: start::MODEL,
            solver: start::SOLVER,
            tolerance: start::TOLERANCE,
            rk4_step: start::RK4_STEP,
            nodes_per_panel: start::NODES_PER_PANEL,
            initial_state: start::INITIAL_STATE,
            initial_perturbation: start::INITIAL_PERTURBATION,
            flow_impulse: start::FLOW_IMPULSE,
            coil_time_constant: start::COIL_TIME_CONSTANT,
            max_rhs_per_step: start::MAX_RHS_PER_STEP,
            buckling_side: start::BUCKLING_SIDE,
        }
    }
}

/// The inputs as last set, with their time derivatives (per second) for the next step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    pub v: f64,
    pub ba: f64,
    pub alpha: f64,
    pub dv_dt: f64,
    pub dba_dt: f64,
    pub dalpha_dt: f64,
}

impl Default for Inputs {
    fn default() -> Self {
        Inputs { v: start::V, ba: start::BA, alpha: start::ALPHA, dv_dt: 0.0, dba_dt: 0.0, dalpha_dt: 0.0 }
    }
}

/// What fmi2SetupExperiment said.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Experiment {
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub tolerance: Option<f64>,
}

impl Default for Experiment {
    fn default() -> Self {
        Experiment { start_time: 0.0, stop_time: None, tolerance: None }
    }
}

/// Why an FMI call failed.
#[derive(Debug, Error)]
pub enum FmuError {
    #[error("not allowed in state {phase:?}: {hint}")]
    IllegalCall { phase: Phase, hint: &'static str },
    #[error("no {ty:?} variable has value reference {vr}")]
    UnknownVariable { vr: u32, ty: VarType },
    #[error("{name} cannot be set {why}")]
    NotSettable { name: &'static str, why: &'static str },
    #[error("{name} = {value} rejected: {why}")]
    BadValue { name: &'static str, value: String, why: String },
    #[error("invalid argument: {0}")]
    BadArgument(String),
    #[error("initialisation failed: {0}")]
    Initialisation(SimError),
    /// `tau`: the simulation's dimensionless time at the start of the step (the reason counts in tau).
    #[error(
        "the step from t = {time} s (tau = {tau}) over {h} s failed: {source}{}; the FMU stays at t = {time} s and asks to terminate",
        step_hint(source)
    )]
    StepFailed { time: f64, tau: f64, h: f64, source: SimError },
    #[error(transparent)]
    State(#[from] StateError),
    #[error("{0}")]
    Unsupported(&'static str),
    #[error("{function} is not part of the interface this instance was instantiated for ({interface:?})")]
    WrongInterface { function: &'static str, interface: Interface },
}

impl FmuError {
    fn bad(name: &'static str, value: impl Shown, why: impl std::fmt::Display) -> FmuError {
        FmuError::BadValue { name, value: value.shown(), why: why.to_string() }
    }
}

/// What a failed step's message suggests beyond the reason.
fn step_hint(source: &SimError) -> &'static str {
    match source {
        SimError::WorkLimit { .. } => ": use shorter communication steps or raise the parameter max_rhs_per_step",
        _ => "",
    }
}

/// A rejected value as a message shows it (huge and tiny numbers in exponent form).
trait Shown {
    fn shown(&self) -> String;
}

impl Shown for f64 {
    fn shown(&self) -> String {
        Num(*self).to_string()
    }
}

impl Shown for &f64 {
    fn shown(&self) -> String {
        Num(**self).to_string()
    }
}

impl Shown for i32 {
    fn shown(&self) -> String {
        self.to_string()
    }
}

/// The non-error outcomes of a call.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Ok,
    /// Done, with a warning logged.
    Warning,
    /// The request cannot be answered (e.g. a status kind that is not provided); no state change.
    Discard,
}

impl Outcome {
    fn worst(self, other: Outcome) -> Outcome {
        match (self, other) {
            (Outcome::Discard, _) | (_, Outcome::Discard) => Outcome::Discard,
            (Outcome::Warning, _) | (_, Outcome::Warning) => Outcome::Warning,
            _ => Outcome::Ok,
        }
    }
}

pub type FmuResult = Result<Outcome, FmuError>;

/// Outputs of the current state, computed on first read.
#[derive(Debug, Clone, Default)]
struct OutputCache {
    tip: Option<Tip>,
    shape: Option<([f64; SHAPE_POINTS], [f64; SHAPE_POINTS])>,
    /// (critical_velocity, stability_margin, outcome) for the loads held by the simulation.
    analysis: Option<(f64, f64, Outcome)>,
}

/// Loads for which the stability analysis failed (not retried until they change).
type LoadsKey = (f64, f64, f64);

/// One FMU instance.
#[derive(Debug)]
pub struct Instance {
    pub(crate) logger: Logger,
    phase: Phase,
    params: Parameters,
    inputs: Inputs,
    experiment: Experiment,
    /// FMU time t (s) of the current communication point.
    time: f64,
    last_successful_time: f64,
    /// The FMU asks the master to stop (after a failed step).
    terminated: bool,
    /// Built at initialisation; provisional (rebuilt on change) in initialisation mode.
    sim: Option<Simulation>,
    /// Parameters or inputs changed since `sim` was built (before the end of initialisation).
    sim_dirty: bool,
    sampler: Option<ShapeSampler>,
    cache: OutputCache,
    analysis_failed_for: Option<LoadsKey>,
    states: HashMap<u64, Snapshot>,
    next_state_id: u64,
    warned_derivatives: bool,
    /// The quasistatic rung left its validity (warned once per excursion).
    warned_quasistatic: bool,
    /// initial_state = 1 found no stable equilibrium (fmi2ExitInitializationMode warns).
    initial_unstable: bool,
    /// v, P outside the validated ranges (warned once per excursion).
    warned_range: (bool, bool),
    interface: Interface,
    /// Model Exchange: derivatives of the current state for these loads.
    derivatives: Option<(Loads, Vec<f64>)>,
}

impl Instance {
    /// A fresh instance (state Instantiated, start values everywhere).
    pub fn new(logger: Logger, interface: Interface) -> Instance {
        Instance {
            logger,
            phase: Phase::Instantiated,
            params: Parameters::default(),
            inputs: Inputs::default(),
            experiment: Experiment::default(),
            time: 0.0,
            last_successful_time: 0.0,
            terminated: false,
            sim: None,
            sim_dirty: true,
            sampler: None,
            cache: OutputCache::default(),
            analysis_failed_for: None,
            states: HashMap::new(),
            next_state_id: 1,
            warned_derivatives: false,
            warned_quasistatic: false,
            initial_unstable: false,
            warned_range: (false, false),
            interface,
            derivatives: None,
        }
    }

    /// The interface this instance was created for.
    pub fn interface(&self) -> Interface {
        self.interface
    }

    /// The current phase.
    pub fn phase(&self) -> Phase {
        self.phase
    }

    /// FMU time of the current communication point (s).
    pub fn time(&self) -> f64 {
        self.time
    }

    /// The simulation, once initialisation built it.
    pub fn simulation(&self) -> Option<&Simulation> {
        self.sim.as_ref()
    }

    /// Log a message if its category is enabled (formatting only then).
    pub fn log(&self, level: Level, category: Category, message: impl FnOnce() -> String) {
        if self.logger.enabled(category) {
            self.logger.log(level, category, &message());
        }
    }

    /// Called by the shim when a call failed: report it and move to the state it implies
    /// (StepFailed after a failed step, Error otherwise).
    pub fn fail(&mut self, function: &str, error: &FmuError) {
        match error {
            FmuError::StepFailed { .. } => {
                self.logger.log(Level::Discard, Category::Error, &format!("{function}: {error}"));
                self.phase = Phase::StepFailed;
                self.terminated = true;
            }
            _ => {
                self.logger.log(Level::Error, Category::Error, &format!("{function}: {error}"));
                self.phase = Phase::Error;
            }
        }
    }

    /// Called by the shim after a panic inside a call (a bug): the instance is unusable.
    pub fn fail_internal(&mut self, function: &str, what: &str) {
        self.phase = Phase::Error;
        self.logger.log(Level::Error, Category::Error, &format!("{function}: internal error ({what}); call fmi2Reset or fmi2FreeInstance"));
    }

    fn require(&self, allowed: &[Phase], hint: &'static str) -> Result<(), FmuError> {
        if allowed.contains(&self.phase) {
            Ok(())
        } else {
            Err(FmuError::IllegalCall { phase: self.phase, hint })
        }
    }

    // ----- life cycle ------------------------------------------------------------------------

    /// fmi2SetDebugLogging.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> FmuResult {
        let unknown = self.logger.set_debug_logging(on, categories);
        if unknown.is_empty() {
            Ok(Outcome::Ok)
        } else {
            self.logger.log(Level::Warning, Category::Warning, &format!("fmi2SetDebugLogging: unknown log categories {unknown:?} ignored"));
            Ok(Outcome::Warning)
        }
    }

    /// fmi2SetupExperiment.
    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start_time: f64, stop_time: Option<f64>) -> FmuResult {
        self.require(&[Phase::Instantiated], "fmi2SetupExperiment must come after fmi2Instantiate and before fmi2EnterInitializationMode")?;
        if !start_time.is_finite() {
            return Err(FmuError::bad("startTime", start_time, "must be finite"));
        }
        if let Some(stop) = stop_time {
            if !(stop.is_finite() && stop >= start_time) {
                return Err(FmuError::bad("stopTime", stop, format!("must be finite and >= startTime = {start_time}")));
            }
        }
        if let Some(tol) = tolerance {
            Method::from_settings(2, tol, 1.0).map_err(|e| FmuError::bad("tolerance (fmi2SetupExperiment)", tol, e))?;
        }
        self.experiment = Experiment { start_time, stop_time, tolerance };
        self.time = start_time;
        self.sim_dirty = true;
        Ok(Outcome::Ok)
    }

    /// fmi2EnterInitializationMode.
    pub fn enter_initialization_mode(&mut self) -> FmuResult {
        self.require(&[Phase::Instantiated], "fmi2EnterInitializationMode must follow fmi2Instantiate (and fmi2SetupExperiment)")?;
        self.time = self.experiment.start_time;
        self.phase = Phase::InitializationMode;
        Ok(Outcome::Ok)
    }

    /// fmi2ExitInitializationMode: the simulation starts from the initial state.
    pub fn exit_initialization_mode(&mut self) -> FmuResult {
        self.require(&[Phase::InitializationMode], "fmi2ExitInitializationMode must follow fmi2EnterInitializationMode")?;
        self.ensure_simulation()?;
        self.phase = match self.interface {
            Interface::CoSimulation => Phase::StepComplete,
            Interface::ModelExchange => Phase::EventMode,
        };
        self.last_successful_time = self.time;
        self.terminated = false;
        Ok(if self.initial_unstable { Outcome::Warning } else { Outcome::Ok })
    }

    /// fmi2Terminate.
    pub fn terminate(&mut self) -> FmuResult {
        self.require(
            &[Phase::StepComplete, Phase::StepFailed, Phase::EventMode, Phase::ContinuousTimeMode],
            "fmi2Terminate ends a simulation after initialisation",
        )?;
        self.phase = Phase::Terminated;
        Ok(Outcome::Ok)
    }

    /// fmi2Reset: back to the state after fmi2Instantiate (stored FMU states are kept).
    pub fn reset(&mut self) -> FmuResult {
        self.phase = Phase::Instantiated;
        self.params = Parameters::default();
        self.inputs = Inputs::default();
        self.experiment = Experiment::default();
        self.time = 0.0;
        self.last_successful_time = 0.0;
        self.terminated = false;
        self.sim = None;
        self.sim_dirty = true;
        self.sampler = None;
        self.cache = OutputCache::default();
        self.analysis_failed_for = None;
        self.warned_derivatives = false;
        self.warned_quasistatic = false;
        self.warned_range = (false, false);
        self.derivatives = None;
        self.logger.reset();
        Ok(Outcome::Ok)
    }

    /// Build the initial simulation if parameters or inputs changed since it was built.
    fn ensure_simulation(&mut self) -> Result<(), FmuError> {
        if self.sim.is_some() && !self.sim_dirty {
            return Ok(());
        }
        let config = config_of(&self.params, &self.experiment)?;
        if self.interface == Interface::ModelExchange {
            check_model_exchange(&self.params)?;
        }
        let init = |e: SimError| FmuError::Initialisation(e);
        let mut sim = Simulation::new(config).map_err(init)?;
        let i = self.inputs;
        sim.set_loads(i.v, self.params.p_per_ba * i.ba, i.alpha, false).map_err(init)?;
        self.initial_unstable = false;
        if self.params.initial_state == 1 && !sim.start_at_equilibrium().map_err(init)? {
            self.initial_unstable = true;
            let l = sim.state().loads;
            self.logger.log(
                Level::Warning,
                Category::Warning,
                &format!(
                    "initial_state = 1: no stable static equilibrium is left at v = {}, P = {}, alpha = {} (critical_velocity is below v); the pipe starts at rest in the unstable one",
                    l.v, l.p, l.alpha
                ),
            );
        }
        if self.params.initial_perturbation != 0.0 {
            let mut q = sim.q().to_vec();
            let p = sim.p().to_vec();
            q[0] += self.params.initial_perturbation;
            sim.set_coordinates(&q, &p).map_err(init)?;
        }
        self.sampler = Some(ShapeSampler::uniform(sim.model(), SHAPE_POINTS));
        let nodes = sim.model().quadrature().len();
        self.log(Level::Ok, Category::Solver, || {
            let c = sim.config();
            format!(
                "initial state: N = {} modes, {nodes} quadrature nodes, {:?} {:?}, {:?}, at most {} right-hand sides per step, q = {:?}",
                sim.modes(),
                c.fidelity,
                c.reduction,
                c.method,
                sim.rhs_limit().map_or("unlimited".into(), |n| n.to_string()),
                sim.q()
            )
        });
        self.sim = Some(sim);
        self.sim_dirty = false;
        self.cache = OutputCache::default();
        self.derivatives = None;
        self.analysis_failed_for = None;
        Ok(())
    }

    // ----- variables -------------------------------------------------------------------------

    /// fmi2SetReal: every value is checked before any is stored (all or nothing).
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> FmuResult {
        self.require(
            &[Phase::Instantiated, Phase::InitializationMode, Phase::StepComplete, Phase::EventMode, Phase::ContinuousTimeMode],
            "values can be set from fmi2Instantiate until fmi2Terminate (parameters only before fmi2ExitInitializationMode)",
        )?;
        let (mut params, mut inputs) = (self.params, self.inputs);
        for (&r, &x) in vrs.iter().zip(values) {
            let info = lookup(r, VarType::Real).ok_or(FmuError::UnknownVariable { vr: r, ty: VarType::Real })?;
            self.check_settable(info.name, info.causality)?;
            match r {
                vr::V => inputs.v = x,
                vr::BA => inputs.ba = x,
                vr::ALPHA => inputs.alpha = x,
                vr::BETA => params.beta = x,
                vr::GAMMA => params.gamma = x,
                vr::MU => params.mu = x,
                vr::P_PER_BA => params.p_per_ba = x,
                vr::T0 => params.t0 = x,
                vr::L => params.length = x,
                vr::TOLERANCE => params.tolerance = x,
                vr::RK4_STEP => params.rk4_step = x,
                vr::INITIAL_PERTURBATION => params.initial_perturbation = x,
                vr::COIL_TIME_CONSTANT => params.coil_time_constant = x,
                _ => return Err(FmuError::UnknownVariable { vr: r, ty: VarType::Real }),
            }
            check_real(info.name, x, &params, &inputs)?;
        }
        self.commit(params, inputs);
        Ok(self.check_validated_range())
    }

    /// fmi2Warning and a message, once per excursion, when v or the magnetic load P of the inputs
    /// leave the range in which the model and its numerics were verified
    /// ([`VALIDATED_V`], [`VALIDATED_P`]) but stay meaningful (their refusal bounds are
    /// `Loads::validate`'s).
    fn check_validated_range(&mut self) -> Outcome {
        let (v, p) = (self.inputs.v, self.params.p_per_ba * self.inputs.ba);
        let mut outcome = Outcome::Ok;
        let v_out = !(VALIDATED_V.0..=VALIDATED_V.1).contains(&v);
        if v_out && !self.warned_range.0 {
            let why = if v < 0.0 { " (a negative v is an aspirating pipe, which the model has not been checked for)" } else { "" };
            self.logger.log(
                Level::Warning,
                Category::Warning,
                &format!(
                    "v = {} is outside the validated range [{}, {}]{why}; the results are computed but not verified there",
                    Num(v),
                    VALIDATED_V.0,
                    VALIDATED_V.1
                ),
            );
            outcome = Outcome::Warning;
        }
        let p_out = p.abs() > VALIDATED_P;
        if p_out && !self.warned_range.1 {
            let ba = self.inputs.ba;
            self.logger.log(
                Level::Warning,
                Category::Warning,
                &format!(
                    "Ba = {} T gives the magnetic load P = {}, outside the validated |P| <= {VALIDATED_P} (|Ba| <= {} T for P_per_Ba = {}); the results are computed but not verified there (Ba is in tesla: {} mT would be Ba = {})",
                    Num(ba),
                    Num(p),
                    Num(VALIDATED_P / self.params.p_per_ba.abs()),
                    Num(self.params.p_per_ba),
                    Num(ba),
                    Num(ba * 1e-3)
                ),
            );
            outcome = Outcome::Warning;
        }
        self.warned_range = (v_out, p_out);
        outcome
    }

    /// fmi2SetInteger.
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> FmuResult {
        self.require(&[Phase::Instantiated, Phase::InitializationMode], "parameters can only be set before fmi2ExitInitializationMode")?;
        let mut params = self.params;
        for (&r, &x) in vrs.iter().zip(values) {
            let info = lookup(r, VarType::Integer).ok_or(FmuError::UnknownVariable { vr: r, ty: VarType::Integer })?;
            self.check_settable(info.name, info.causality)?;
            match r {
                vr::S => params.segments = x,
                vr::N => params.modes = x,
                vr::MODEL => params.model = x,
                vr::SOLVER => params.solver = x,
                vr::NODES_PER_PANEL => params.nodes_per_panel = x,
                vr::INITIAL_STATE => params.initial_state = x,
                vr::MAX_RHS_PER_STEP => params.max_rhs_per_step = x,
                vr::BUCKLING_SIDE => params.buckling_side = x,
                _ => return Err(FmuError::UnknownVariable { vr: r, ty: VarType::Integer }),
            }
            check_integer(info.name, x, &params)?;
        }
        self.commit(params, self.inputs);
        Ok(Outcome::Ok)
    }

    /// fmi2SetBoolean.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> FmuResult {
        self.require(&[Phase::Instantiated, Phase::InitializationMode], "parameters can only be set before fmi2ExitInitializationMode")?;
        let mut params = self.params;
        for (&r, &x) in vrs.iter().zip(values) {
            let info = lookup(r, VarType::Boolean).ok_or(FmuError::UnknownVariable { vr: r, ty: VarType::Boolean })?;
            self.check_settable(info.name, info.causality)?;
            match r {
                vr::FLOW_IMPULSE => params.flow_impulse = x,
                _ => return Err(FmuError::UnknownVariable { vr: r, ty: VarType::Boolean }),
            }
        }
        self.commit(params, self.inputs);
        Ok(Outcome::Ok)
    }

    /// fmi2SetString: MagPipe has no String variables.
    pub fn set_string(&mut self, vrs: &[u32]) -> FmuResult {
        self.require(
            &[Phase::Instantiated, Phase::InitializationMode, Phase::StepComplete, Phase::EventMode, Phase::ContinuousTimeMode],
            "values can only be set before fmi2Terminate",
        )?;
        match vrs.first() {
            Some(&r) => Err(FmuError::UnknownVariable { vr: r, ty: VarType::String }),
            None => Ok(Outcome::Ok),
        }
    }

    fn check_settable(&self, name: &'static str, causality: Causality) -> Result<(), FmuError> {
        match causality {
            Causality::Input => Ok(()),
            Causality::Parameter if matches!(self.phase, Phase::Instantiated | Phase::InitializationMode) => Ok(()),
            Causality::Parameter => Err(FmuError::NotSettable { name, why: "after initialisation (variability fixed)" }),
            _ => Err(FmuError::NotSettable { name, why: "at all (it is an output)" }),
        }
    }

    fn commit(&mut self, params: Parameters, inputs: Inputs) {
        if params != self.params || inputs != self.inputs {
            if matches!(self.phase, Phase::Instantiated | Phase::InitializationMode) {
                self.sim_dirty = true;
            }
            self.params = params;
            self.inputs = inputs;
        }
    }

    /// fmi2SetRealInputDerivatives: first derivatives (per second) of the inputs over the next
    /// step. The ramp of `v` enters the dynamics (its dv/dtau term); those of `Ba` and `alpha`
    /// are accepted but the inputs are held over the step (fmi2Warning, logged once).
    pub fn set_real_input_derivatives(&mut self, vrs: &[u32], orders: &[i32], values: &[f64]) -> FmuResult {
        self.require_interface(Interface::CoSimulation, "fmi2SetRealInputDerivatives")?;
        self.require(
            &[Phase::Instantiated, Phase::InitializationMode, Phase::StepComplete],
            "input derivatives can be set from fmi2Instantiate until fmi2Terminate",
        )?;
        let mut inputs = self.inputs;
        let mut outcome = Outcome::Ok;
        for ((&r, &order), &x) in vrs.iter().zip(orders).zip(values) {
            let info = lookup(r, VarType::Real).ok_or(FmuError::UnknownVariable { vr: r, ty: VarType::Real })?;
            if info.causality != Causality::Input {
                return Err(FmuError::NotSettable { name: info.name, why: "with fmi2SetRealInputDerivatives (not an input)" });
            }
            if order != 1 {
                return Err(FmuError::bad("order", order, "only first derivatives are used (order 1)"));
            }
            if !x.is_finite() {
                return Err(FmuError::bad(info.name, x, "the derivative must be finite"));
            }
            match r {
                vr::V => inputs.dv_dt = x,
                vr::BA => inputs.dba_dt = x,
                _ => inputs.dalpha_dt = x,
            }
            if r != vr::V && x != 0.0 {
                outcome = Outcome::Warning;
            }
        }
        let rate = inputs.dv_dt * self.params.t0;
        loads_of(&inputs, &self.params, rate).validate().map_err(|e| FmuError::bad("dv/dt", inputs.dv_dt, e))?;
        if outcome == Outcome::Warning && !self.warned_derivatives {
            self.warned_derivatives = true;
            self.logger.log(
                Level::Warning,
                Category::Warning,
                "fmi2SetRealInputDerivatives: the derivatives of Ba and alpha are ignored (held over the step); only v ramps inside a step",
            );
        }
        self.commit(self.params, inputs);
        Ok(outcome)
    }

    /// fmi2GetReal.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> FmuResult {
        let mut outcome = Outcome::Ok;
        for (&r, o) in vrs.iter().zip(out.iter_mut()) {
            let (x, oc) = self.real(r)?;
            *o = x;
            outcome = outcome.worst(oc);
        }
        Ok(outcome)
    }

    fn real(&mut self, r: u32) -> Result<(f64, Outcome), FmuError> {
        let p = &self.params;
        let i = &self.inputs;
        let x = match r {
            vr::V => i.v,
            vr::BA => i.ba,
            vr::ALPHA => i.alpha,
            vr::BETA => p.beta,
            vr::GAMMA => p.gamma,
            vr::MU => p.mu,
            vr::P_PER_BA => p.p_per_ba,
            vr::T0 => p.t0,
            vr::L => p.length,
            vr::TOLERANCE => p.tolerance,
            vr::RK4_STEP => p.rk4_step,
            vr::INITIAL_PERTURBATION => p.initial_perturbation,
            vr::COIL_TIME_CONSTANT => p.coil_time_constant,
            _ => {
                if let Some(x) = self.state_variable(r)? {
                    return Ok((x, Outcome::Ok));
                }
                return self.output(r);
            }
        };
        Ok((x, Outcome::Ok))
    }

    fn output(&mut self, r: u32) -> Result<(f64, Outcome), FmuError> {
        let shape_x = vr::SHAPE_X_FIRST..vr::SHAPE_X_FIRST + SHAPE_POINTS as u32;
        let shape_y = vr::SHAPE_Y_FIRST..vr::SHAPE_Y_FIRST + SHAPE_POINTS as u32;
        let known = matches!(r, vr::ZETA1 | vr::ETA1 | vr::THETA1 | vr::TIP_X | vr::TIP_Y | vr::CRITICAL_VELOCITY | vr::STABILITY_MARGIN)
            || shape_x.contains(&r)
            || shape_y.contains(&r);
        if !known {
            return Err(FmuError::UnknownVariable { vr: r, ty: VarType::Real });
        }
        match self.phase {
            Phase::Instantiated => {
                return Err(FmuError::IllegalCall { phase: self.phase, hint: "outputs can be read from fmi2EnterInitializationMode on" })
            }
            Phase::InitializationMode => self.ensure_simulation()?,
            _ => {}
        }
        if r == vr::CRITICAL_VELOCITY || r == vr::STABILITY_MARGIN {
            let (vcr, margin, outcome) = self.analysis_output()?;
            // The core's margin is per tau; the output per second (t = T0 tau).
            return Ok((if r == vr::CRITICAL_VELOCITY { vcr } else { margin / self.params.t0 }, outcome));
        }
        let length = self.params.length;
        let Some(sim) = self.sim.as_mut() else {
            return Err(FmuError::IllegalCall { phase: self.phase, hint: "no simulation state to read outputs from" });
        };
        if shape_x.contains(&r) || shape_y.contains(&r) {
            let (xs, ys) = match &self.cache.shape {
                Some(s) => *s,
                None => {
                    let sampler = self.sampler.as_ref().ok_or(FmuError::Unsupported("no shape sampler before initialisation"))?;
                    let (mut xs, mut ys) = ([0.0; SHAPE_POINTS], [0.0; SHAPE_POINTS]);
                    sim.shape(sampler, &mut xs, &mut ys).map_err(|e| FmuError::BadArgument(format!("shape of the current state: {e}")))?;
                    self.cache.shape = Some((xs, ys));
                    (xs, ys)
                }
            };
            let x = if shape_x.contains(&r) { xs[(r - shape_x.start) as usize] } else { ys[(r - shape_y.start) as usize] };
            return Ok((length * x, Outcome::Ok));
        }
        let tip = match self.cache.tip {
            Some(t) => t,
            None => {
                let t = sim.tip().map_err(|e| FmuError::BadArgument(format!("tip of the current state: {e}")))?;
                self.cache.tip = Some(t);
                t
            }
        };
        let x = match r {
            vr::ZETA1 => tip.zeta1,
            vr::ETA1 => tip.eta1,
            vr::THETA1 => tip.theta1,
            vr::TIP_X => length * (1.0 + tip.zeta1),
            _ => length * tip.eta1,
        };
        Ok((x, Outcome::Ok))
    }

    /// The Integer outputs of the branch rule: `instability` (with critical_velocity) and
    /// `stable_equilibria` (the branch search at the current inputs). On failure the last
    /// value with fmi2Warning and a logged reason.
    fn branch_output(&mut self, r: u32) -> Result<(i32, Outcome), FmuError> {
        match self.phase {
            Phase::Instantiated => {
                return Err(FmuError::IllegalCall { phase: self.phase, hint: "outputs can be read from fmi2EnterInitializationMode on" })
            }
            Phase::InitializationMode => self.ensure_simulation()?,
            _ => {}
        }
        if r == vr::INSTABILITY {
            let (_, _, outcome) = self.analysis_output()?;
            let sim = self.sim.as_ref().ok_or(FmuError::Unsupported("no simulation"))?;
            return Ok((sim.state().analysis.instability, outcome));
        }
        self.push_inputs().map_err(|e| FmuError::BadArgument(format!("current inputs: {e}")))?;
        let sim = self.sim.as_mut().ok_or(FmuError::Unsupported("no simulation"))?;
        match sim.stable_equilibria() {
            Ok(k) => Ok((k, Outcome::Ok)),
            Err(e) => {
                let l = sim.state().loads;
                let last = sim.state().analysis.stable_equilibria;
                self.logger.log(
                    Level::Warning,
                    Category::Warning,
                    &format!(
                        "branch search at v = {}, P = {}, alpha = {} failed ({e}); stable_equilibria keeps its last value {last}",
                        l.v, l.p, l.alpha
                    ),
                );
                Ok((last, Outcome::Warning))
            }
        }
    }

    /// critical_velocity and stability_margin for the current inputs. If the analysis fails
    /// (no static equilibrium found, say), the last values computed are returned with
    /// fmi2Warning and a logged reason; outputs are never NaN.
    fn analysis_output(&mut self) -> Result<(f64, f64, Outcome), FmuError> {
        // The outputs depend directly on the inputs: hand them over first (as fmi2DoStep would).
        self.push_inputs().map_err(|e| FmuError::BadArgument(format!("current inputs: {e}")))?;
        if let Some(a) = self.cache.analysis {
            return Ok(a);
        }
        let sim = self.sim.as_mut().ok_or(FmuError::Unsupported("no simulation"))?;
        let l = sim.state().loads;
        let key = (l.v, l.p, l.alpha);
        let mut outcome = Outcome::Ok;
        if self.analysis_failed_for == Some(key) {
            outcome = Outcome::Warning;
        } else if let Err(e) = sim.analysis() {
            self.analysis_failed_for = Some(key);
            outcome = Outcome::Warning;
            self.logger.log(
                Level::Warning,
                Category::Warning,
                &format!(
                    "stability analysis at v = {}, P = {}, alpha = {} failed ({e}); critical_velocity and stability_margin keep their last values",
                    l.v, l.p, l.alpha
                ),
            );
        }
        let cache = &sim.state().analysis;
        let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
        let a = (finite(cache.critical_velocity), finite(cache.stability_margin), outcome);
        self.cache.analysis = Some(a);
        Ok(a)
    }

    /// fmi2GetInteger.
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> FmuResult {
        let p = self.params;
        let mut outcome = Outcome::Ok;
        for (&r, o) in vrs.iter().zip(out.iter_mut()) {
            *o = match r {
                vr::S => p.segments,
                vr::N => p.modes,
                vr::MODEL => p.model,
                vr::SOLVER => p.solver,
                vr::NODES_PER_PANEL => p.nodes_per_panel,
                vr::INITIAL_STATE => p.initial_state,
                vr::MAX_RHS_PER_STEP => p.max_rhs_per_step,
                vr::BUCKLING_SIDE => p.buckling_side,
                vr::INSTABILITY | vr::STABLE_EQUILIBRIA => {
                    let (value, o) = self.branch_output(r)?;
                    outcome = outcome.worst(o);
                    value
                }
                _ => return Err(FmuError::UnknownVariable { vr: r, ty: VarType::Integer }),
            };
        }
        Ok(outcome)
    }

    /// fmi2GetBoolean.
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> FmuResult {
        for (&r, o) in vrs.iter().zip(out.iter_mut()) {
            *o = match r {
                vr::FLOW_IMPULSE => self.params.flow_impulse,
                _ => return Err(FmuError::UnknownVariable { vr: r, ty: VarType::Boolean }),
            };
        }
        Ok(Outcome::Ok)
    }

    /// fmi2GetString: MagPipe has no String variables.
    pub fn get_string(&mut self, vrs: &[u32]) -> FmuResult {
        match vrs.first() {
            Some(&r) => Err(FmuError::UnknownVariable { vr: r, ty: VarType::String }),
            None => Ok(Outcome::Ok),
        }
    }

    // ----- stepping --------------------------------------------------------------------------

    /// Hand the inputs to the simulation: a jump of v applies the flow impulse (if enabled), the
    /// derivative of v becomes the ramp dv/dtau = T0 dv/dt of the next step.
    fn push_inputs(&mut self) -> Result<(), SimError> {
        let Some(sim) = self.sim.as_mut() else { return Ok(()) };
        let held = sim.state().loads;
        let i = self.inputs;
        let p = self.params.p_per_ba * i.ba;
        if held.v != i.v || held.p != p || held.alpha != i.alpha {
            // A difference at the level of rounding (v set to the end of its own ramp) is no jump.
            let noise = 64.0 * f64::EPSILON * held.v.abs().max(i.v.abs()).max(1.0);
            // Model Exchange has no events: the flow impulse (a jump of p) is co-simulation only.
            let impulse = self.interface == Interface::CoSimulation && self.params.flow_impulse && (i.v - held.v).abs() > noise;
            sim.set_loads(i.v, p, i.alpha, impulse)?;
            self.cache = OutputCache::default();
        }
        let rate = i.dv_dt * self.params.t0;
        if held.v_rate != rate {
            sim.set_flow_rate(rate)?;
        }
        Ok(())
    }

    /// fmi2DoStep: advance by `h` seconds (Δtau = h / T0) from `current` (which must match the
    /// FMU time up to rounding).
    pub fn do_step(&mut self, current: f64, h: f64) -> FmuResult {
        self.require(&[Phase::StepComplete], "fmi2DoStep needs a completed initialisation and a successful previous step")?;
        if !(h.is_finite() && h >= 0.0) {
            return Err(FmuError::bad("communicationStepSize", h, "must be finite and >= 0"));
        }
        let tol = 1e-9 * self.time.abs().max(current.abs()).max(h).max(self.params.t0);
        if !current.is_finite() || (current - self.time).abs() > tol {
            return Err(FmuError::bad("currentCommunicationPoint", current, format!("the FMU is at t = {} s", self.time)));
        }
        if let Some(stop) = self.experiment.stop_time {
            if current + h > stop + tol {
                return Err(FmuError::bad(
                    "currentCommunicationPoint + communicationStepSize",
                    current + h,
                    format!("beyond stopTime = {stop} s"),
                ));
            }
        }
        let dtau = h / self.params.t0;
        let result = self
            .push_inputs()
            .and_then(|()| self.sim.as_mut().ok_or_else(|| SimError::InvalidState("no simulation".into()))?.advance(dtau));
        match result {
            Ok(stats) => {
                self.time = current + h;
                self.last_successful_time = self.time;
                if let Some(sim) = &self.sim {
                    // v moved along its ramp; the derivatives were for this step only.
                    self.inputs.v = sim.state().loads.v;
                }
                self.inputs.dv_dt = 0.0;
                self.inputs.dba_dt = 0.0;
                self.inputs.dalpha_dt = 0.0;
                self.cache = OutputCache::default();
                let outcome = self.check_quasistatic_validity();
                self.log(Level::Ok, Category::Solver, || {
                    format!(
                        "step to t = {} s (tau + {dtau}): {} right-hand sides, {} accepted and {} rejected steps",
                        self.time, stats.rhs_calls, stats.accepted, stats.rejected
                    )
                });
                Ok(outcome)
            }
            Err(source) => {
                self.time = current;
                self.last_successful_time = current;
                self.cache = OutputCache::default();
                let tau = self.sim.as_ref().map_or(0.0, |s| s.state().tau);
                Err(FmuError::StepFailed { time: current, tau, h, source })
            }
        }
    }

    /// The quasistatic rung follows a stable equilibrium: log where it snapped to another one
    /// (a fold or branch point between two communication points), and warn (once per
    /// excursion, with fmi2Warning) where no stable equilibrium is left and the state is the
    /// unstable one.
    fn check_quasistatic_validity(&mut self) -> Outcome {
        let Some(sim) = self.sim.as_mut() else { return Outcome::Ok };
        let rung = match sim.config().reduction {
            Reduction::Quasistatic => "the quasistatic equilibrium",
            Reduction::Linear => "the linear model's reference equilibrium",
            Reduction::Full => return Outcome::Ok,
        };
        let advice = match sim.config().reduction {
            Reduction::Linear => "the linear model (model = 2) is linearised about the unstable one",
            _ => "the quasistatic state is the unstable equilibrium and the quasistatic model (model = 3) is not valid here",
        };
        match sim.take_quasistatic_note() {
            Some(QuasistaticNote::Jump { loads, eta1_before, eta1 }) => {
                self.warned_quasistatic = false;
                self.logger.log(
                    Level::Warning,
                    Category::Warning,
                    &format!(
                        "t = {} s: {rung} lost its branch (a fold or branch point) before v = {}, P = {}, alpha = {}; the pipe snapped from eta1 = {eta1_before:.6} to the stable equilibrium the dynamics settle on, eta1 = {eta1:.6}",
                        self.time, loads.v, loads.p, loads.alpha
                    ),
                );
                Outcome::Ok
            }
            Some(QuasistaticNote::Unstable { loads }) => self.warn_rung_once(format!(
                "t = {} s: no stable static equilibrium at v = {}, P = {}, alpha = {} (the dynamics do not come to rest): {advice}; use model = 0",
                self.time, loads.v, loads.p, loads.alpha
            )),
            None => {
                // Statically stable (the rung's own check); a Hopf crossing shows in the
                // eigenvalues at the state.
                let l = sim.effective_loads();
                let n = sim.modes();
                let q = match sim.config().reduction {
                    Reduction::Linear if sim.state().linear_reference.len() == n => sim.state().linear_reference.clone(),
                    _ => sim.q()[..n].to_vec(),
                };
                let margin = sim.model().stability_at(&q, &Loads { v_rate: 0.0, ..l }).map(|r| r.max_real);
                match margin {
                    Ok(m) if m > 0.0 => self.warn_rung_once(format!(
                        "t = {} s: {rung} at v = {}, P = {}, alpha = {} is unstable by flutter (largest real part {:.3e} per tau > 0): {advice}; use model = 0",
                        self.time, l.v, l.p, l.alpha, m
                    )),
                    Ok(_) => {
                        self.warned_quasistatic = false;
                        Outcome::Ok
                    }
                    Err(e) => {
                        self.logger.log(
                            Level::Warning,
                            Category::Warning,
                            &format!("t = {} s: stability of {rung} unknown: {e}", self.time),
                        );
                        Outcome::Ok
                    }
                }
            }
        }
    }

    /// Log `message` as a warning and return fmi2Warning, once per excursion of the reduced
    /// rung into an unstable equilibrium.
    fn warn_rung_once(&mut self, message: String) -> Outcome {
        if self.warned_quasistatic {
            return Outcome::Ok;
        }
        self.warned_quasistatic = true;
        self.logger.log(Level::Warning, Category::Warning, &message);
        Outcome::Warning
    }

    /// fmi2GetRealStatus(fmi2LastSuccessfulTime).
    pub fn last_successful_time(&self) -> Result<f64, FmuError> {
        self.require(&[Phase::StepComplete, Phase::StepFailed, Phase::Terminated], "status is available after initialisation")?;
        Ok(self.last_successful_time)
    }

    /// fmi2GetBooleanStatus(fmi2Terminated).
    pub fn terminated_status(&self) -> Result<bool, FmuError> {
        self.require(&[Phase::StepComplete, Phase::StepFailed, Phase::Terminated], "status is available after initialisation")?;
        Ok(self.terminated)
    }

    /// For status requests this FMU does not answer (fmi2Discard, no state change).
    pub fn no_status(&self, what: &str) -> FmuResult {
        self.require(&[Phase::StepComplete, Phase::StepFailed, Phase::Terminated], "status is available after initialisation")?;
        self.log(Level::Discard, Category::All, || format!("{what}: not provided (MagPipe steps synchronously)"));
        Ok(Outcome::Discard)
    }

    // ----- FMU state -------------------------------------------------------------------------

    fn snapshot(&self) -> Snapshot {
        let initialised = INITIALISED.contains(&self.phase);
        Snapshot {
            phase: self.phase,
            params: self.params,
            inputs: self.inputs,
            experiment: self.experiment,
            time: self.time,
            last_successful_time: self.last_successful_time,
            terminated: self.terminated,
            sim: if initialised { self.sim.as_ref().map(|s| s.state().clone()) } else { None },
        }
    }

    /// fmi2GetFMUstate: a new state (handle None) or an update of an existing one.
    pub fn get_state(&mut self, handle: Option<u64>) -> Result<u64, FmuError> {
        self.require(
            &[
                Phase::Instantiated,
                Phase::InitializationMode,
                Phase::StepComplete,
                Phase::StepFailed,
                Phase::Terminated,
                Phase::EventMode,
                Phase::ContinuousTimeMode,
            ],
            "an FMU state can be taken after fmi2Instantiate, but not after an error",
        )?;
        let snap = self.snapshot();
        let id = match handle {
            Some(id) if self.states.contains_key(&id) => id,
            Some(id) => return Err(FmuError::BadArgument(format!("FMU state {id:#x} was not created by this instance or was freed"))),
            None => self.new_state_id(),
        };
        self.states.insert(id, snap);
        Ok(id)
    }

    fn new_state_id(&mut self) -> u64 {
        let id = self.next_state_id;
        self.next_state_id += 1;
        id
    }

    fn stored(&self, id: u64) -> Result<&Snapshot, FmuError> {
        self.states
            .get(&id)
            .ok_or_else(|| FmuError::BadArgument(format!("FMU state {id:#x} was not created by this instance or was freed")))
    }

    /// fmi2SetFMUstate (allowed in every state: it is also the way back from an error).
    pub fn set_state(&mut self, id: u64) -> FmuResult {
        let snap = self.stored(id)?.clone();
        self.restore(snap)?;
        Ok(Outcome::Ok)
    }

    /// fmi2FreeFMUstate.
    pub fn free_state(&mut self, id: u64) -> FmuResult {
        self.states
            .remove(&id)
            .ok_or_else(|| FmuError::BadArgument(format!("FMU state {id:#x} was not created by this instance or was already freed")))?;
        Ok(Outcome::Ok)
    }

    /// fmi2SerializedFMUstateSize and fmi2SerializeFMUstate.
    pub fn serialize_state(&self, id: u64) -> Result<Vec<u8>, FmuError> {
        Ok(state::encode(self.stored(id)?)?)
    }

    /// fmi2DeSerializeFMUstate: the buffer is checked (header, length, checksum, GUID, every
    /// value) before a state is created.
    pub fn deserialize_state(&mut self, bytes: &[u8]) -> Result<u64, FmuError> {
        let snap = state::decode(bytes)?;
        self.validate_snapshot(&snap)?;
        let id = self.new_state_id();
        self.states.insert(id, snap);
        Ok(id)
    }

    fn validate_snapshot(&self, s: &Snapshot) -> Result<(), FmuError> {
        let bad = |why: String| FmuError::State(StateError::Invalid(why));
        if s.phase == Phase::Error {
            return Err(bad("a state cannot be in the error phase".into()));
        }
        check_all(&s.params, &s.inputs).map_err(|e| bad(e.to_string()))?;
        if !(s.time.is_finite() && s.last_successful_time.is_finite() && s.experiment.start_time.is_finite()) {
            return Err(bad("non-finite time".into()));
        }
        let initialised = INITIALISED.contains(&s.phase);
        let me_phase = matches!(s.phase, Phase::EventMode | Phase::ContinuousTimeMode);
        let cs_phase = matches!(s.phase, Phase::StepComplete | Phase::StepFailed);
        if (me_phase && self.interface != Interface::ModelExchange) || (cs_phase && self.interface != Interface::CoSimulation) {
            return Err(bad(format!(
                "a state in phase {:?} belongs to the other interface than this {:?} instance",
                s.phase, self.interface
            )));
        }
        if initialised != s.sim.is_some() {
            return Err(bad(format!("phase {:?} and simulation state disagree", s.phase)));
        }
        if let Some(sim) = &s.sim {
            // The checks of `Simulation::restore`, made here so that fmi2DeSerializeFMUstate
            // refuses such a buffer instead of a later fmi2SetFMUstate (found by
            // tests/fmu_fuzz_calls.rs).
            let n = usize::try_from(s.params.modes).unwrap_or(0);
            if sim.y.len() != 2 * n {
                return Err(bad(format!("{} state entries for N = {n} modes (expected {})", sim.y.len(), 2 * n)));
            }
            let i = &sim.integrator;
            let finite = sim.tau.is_finite()
                && sim.y.iter().all(|x| x.is_finite())
                && [i.h_next, i.err_prev, i.h_prev].iter().all(|x| x.is_finite() && *x >= 0.0)
                && sim.analysis.static_q.iter().all(|x| x.is_finite());
            if !finite {
                return Err(bad("non-finite or negative values in the simulation state".into()));
            }
            if !(sim.linear_reference.is_empty() || sim.linear_reference.len() == n) {
                return Err(bad(format!("a linear reference of {} entries for N = {n} modes", sim.linear_reference.len())));
            }
            crate::simulation::check_coordinates(&sim.y[..n])
                .and_then(|()| crate::simulation::check_coordinates(&sim.analysis.static_q))
                .and_then(|()| crate::simulation::check_coordinates(&sim.linear_reference))
                .map_err(|e| bad(e.to_string()))?;
            if !(sim.analysis.static_q.is_empty() || sim.analysis.static_q.len() == n) {
                return Err(bad(format!("a static equilibrium of {} entries for N = {n} modes", sim.analysis.static_q.len())));
            }
            if !(0..=2).contains(&sim.analysis.instability) || sim.analysis.stable_equilibria < 0 {
                return Err(bad(format!(
                    "instability {} (0, 1 or 2) or stable_equilibria {} (>= 0) out of range",
                    sim.analysis.instability, sim.analysis.stable_equilibria
                )));
            }
            sim.loads.validate().map_err(|e| bad(format!("held loads: {e}")))?;
            Loads { p: sim.field.0, alpha: sim.field.1, ..sim.loads }.validate().map_err(|e| bad(format!("field: {e}")))?;
        }
        Ok(())
    }

    /// Make `snap` the current state; on error nothing changes.
    fn restore(&mut self, snap: Snapshot) -> Result<(), FmuError> {
        self.validate_snapshot(&snap)?;
        let invalid = |e: SimError| FmuError::State(StateError::Invalid(e.to_string()));
        match &snap.sim {
            None => {
                self.sim = None;
                self.sampler = None;
                self.sim_dirty = true;
            }
            Some(state) => {
                let config = config_of(&snap.params, &snap.experiment)?;
                match (&mut self.sim, &self.sampler) {
                    // Same configuration: keep the model and its tables, replace the state.
                    (Some(sim), Some(_)) if *sim.config() == config => sim.restore(state.clone()).map_err(invalid)?,
                    _ => {
                        let mut sim = Simulation::new(config).map_err(invalid)?;
                        sim.restore(state.clone()).map_err(invalid)?;
                        self.sampler = Some(ShapeSampler::uniform(sim.model(), SHAPE_POINTS));
                        self.sim = Some(sim);
                    }
                }
                self.sim_dirty = false;
            }
        }
        self.phase = snap.phase;
        self.params = snap.params;
        self.inputs = snap.inputs;
        self.experiment = snap.experiment;
        self.time = snap.time;
        self.last_successful_time = snap.last_successful_time;
        self.terminated = snap.terminated;
        self.cache = OutputCache::default();
        self.derivatives = None;
        self.analysis_failed_for = None;
        Ok(())
    }
}

/// The simulation configuration that parameters and experiment describe (the core validates it).
fn config_of(p: &Parameters, experiment: &Experiment) -> Result<SimConfig, FmuError> {
    let (fidelity, reduction) = model_rung(p.model)?;
    let modes = usize::try_from(p.modes).map_err(|_| FmuError::bad("N", p.modes, "must be >= 1"))?;
    // 0 = the core's measured default for N (and S).
    let nodes = usize::try_from(p.nodes_per_panel).map_err(|_| FmuError::bad("nodes_per_panel", p.nodes_per_panel, "must be >= 0"))?;
    let tolerance = experiment.tolerance.unwrap_or(p.tolerance);
    let method = Method::from_settings(p.solver, tolerance, p.rk4_step).map_err(|e| FmuError::Initialisation(e.into()))?;
    let segments = u32::try_from(p.segments).map_err(|_| FmuError::bad("S", p.segments, "must be >= 1"))?;
    Ok(SimConfig {
        params: Params { beta: p.beta, gamma: p.gamma, mu: p.mu, segments },
        disc: Discretisation { modes, nodes_per_panel: nodes, panels_per_segment: 0 },
        fidelity,
        method,
        reduction,
        // Seconds to tau. With a lag the core's analyses (critical_velocity, stability_margin)
        // describe the field the pipe feels now, which lags the inputs.
        coil_time_constant: p.coil_time_constant / p.t0,
        work_limit: match u64::try_from(p.max_rhs_per_step) {
            Ok(0) => WorkLimit::Auto,
            Ok(n) => WorkLimit::Rhs(n),
            Err(_) => return Err(FmuError::bad("max_rhs_per_step", p.max_rhs_per_step, "must be >= 0")),
        },
        buckling_side: f64::from(p.buckling_side),
    })
}

/// Model Exchange integrates the full model's states with the master's solver: the exact or
/// cubic model, N of this build, and no coil lag (whose field would be two more states).
fn check_model_exchange(p: &Parameters) -> Result<(), FmuError> {
    if !matches!(p.model, 0 | 1) {
        return Err(FmuError::bad("model", p.model, "Model Exchange integrates the full model: model must be 0 (exact) or 1 (cubic); the linear and quasistatic rungs (2, 3) are co-simulation only"));
    }
    if usize::try_from(p.modes).ok() != Some(ME_MODES) {
        return Err(FmuError::bad(
            "N",
            p.modes,
            format!("in Model Exchange N is fixed by modelDescription.xml: this FMU has {ME_MODES} modes (2N = {} states); build another with `cargo xtask fmu --modes N`", 2 * ME_MODES),
        ));
    }
    if p.coil_time_constant != 0.0 {
        return Err(FmuError::bad(
            "coil_time_constant",
            p.coil_time_constant,
            "Model Exchange has no coil lag: it must be 0 (use co-simulation for a lagged coil)",
        ));
    }
    Ok(())
}

/// The rung of the model ladder selected by the `model` parameter.
fn model_rung(model: i32) -> Result<(Fidelity, Reduction), FmuError> {
    match model {
        0 => Ok((Fidelity::Exact, Reduction::Full)),
        1 => Ok((Fidelity::Cubic, Reduction::Full)),
        2 => Ok((Fidelity::Exact, Reduction::Linear)),
        3 => Ok((Fidelity::Exact, Reduction::Quasistatic)),
        _ => Err(FmuError::bad("model", model, "must be 0 (exact), 1 (cubic), 2 (linear) or 3 (quasistatic)")),
    }
}

fn loads_of(i: &Inputs, p: &Parameters, v_rate: f64) -> Loads {
    Loads { v: i.v, v_rate, p: p.p_per_ba * i.ba, alpha: i.alpha }
}

/// The smallest T0 (s), `min` of T0 in modelDescription.xml.
pub const T0_MIN: f64 = 1e-9;

/// Check a Real input or parameter after it was stored in `params` / `inputs`; the ranges are
/// the core's own validation where it has one.
fn check_real(name: &'static str, x: f64, params: &Parameters, inputs: &Inputs) -> Result<(), FmuError> {
    let bad = |why: String| FmuError::bad(name, x, why);
    if !x.is_finite() {
        return Err(bad("not a finite number".into()));
    }
    match name {
        "v" | "Ba" | "alpha" | "P_per_Ba" => {
            loads_of(inputs, params, inputs.dv_dt * params.t0).validate().map_err(|e| bad(e.to_string()))?;
        }
        "beta" | "gamma" | "mu" => {
            let p = Params { beta: params.beta, gamma: params.gamma, mu: params.mu, segments: params.segments.max(1) as u32 };
            p.validate().map_err(|e| bad(e.to_string()))?;
        }
        // The modelDescription's min, not enforced before: cargo fuzz crafted a state with
        // T0 = 2.9e-92 s, which fmi2DeSerializeFMUstate accepted.
        "T0" | "L" if x <= 0.0 => return Err(bad("must be > 0".into())),
        "T0" if x < T0_MIN => return Err(bad(format!("must be >= {T0_MIN} s (the modelDescription's min)"))),
        "tolerance" => {
            Method::from_settings(2, x, 1.0).map_err(|e| bad(e.to_string()))?;
        }
        "rk4_step" => {
            Method::from_settings(1, 1e-6, x).map_err(|e| bad(e.to_string()))?;
        }
        "coil_time_constant" if x < 0.0 || x / params.t0 > 1e6 => {
            return Err(bad(format!("must be >= 0 s (0 = no lag) and at most 1e6 T0 = {} s", 1e6 * params.t0)))
        }
        "initial_perturbation" if x.abs() > 10.0 => return Err(bad("|initial_perturbation| must be <= 10".into())),
        _ => {}
    }
    Ok(())
}

/// Check an Integer parameter.
fn check_integer(name: &'static str, x: i32, params: &Parameters) -> Result<(), FmuError> {
    let range = |lo: i32, hi: i32, what: &str| {
        if (lo..=hi).contains(&x) {
            Ok(())
        } else {
            Err(FmuError::bad(name, x, format!("must be in [{lo}, {hi}] ({what})")))
        }
    };
    match name {
        "S" => {
            range(1, crate::model::params::MAX_SEGMENTS as i32, "number of magnetised segments")?;
            let p = Params { beta: params.beta, gamma: params.gamma, mu: params.mu, segments: x as u32 };
            p.validate().map_err(|e| FmuError::bad(name, x, e))
        }
        "N" => range(1, basis::MAX_MODES as i32, "number of Galerkin modes"),
        "model" => model_rung(x).map(|_| ()),
        "solver" => range(0, 4, "0 auto, 1 rk4, 2 dopri5, 3 radau5, 4 dop853"),
        "nodes_per_panel" => range(0, quadrature::MAX_NODES_PER_PANEL as i32, "0 selects the default for N"),
        "initial_state" => range(0, 1, "0 straight at rest, 1 static equilibrium"),
        "max_rhs_per_step" => range(0, i32::MAX, "0 selects the automatic work limit"),
        "buckling_side" if x != 1 && x != -1 => {
            Err(FmuError::bad(name, x, "must be +1 or -1 (the side of eta1 at a symmetric branch point)"))
        }
        _ => Ok(()),
    }
}

/// Check every parameter and input (a deserialised state).
fn check_all(p: &Parameters, i: &Inputs) -> Result<(), FmuError> {
    for (name, x) in [
        ("beta", p.beta),
        ("gamma", p.gamma),
        ("mu", p.mu),
        ("P_per_Ba", p.p_per_ba),
        ("T0", p.t0),
        ("L", p.length),
        ("tolerance", p.tolerance),
        ("rk4_step", p.rk4_step),
        ("initial_perturbation", p.initial_perturbation),
        ("coil_time_constant", p.coil_time_constant),
        ("v", i.v),
        ("Ba", i.ba),
        ("alpha", i.alpha),
    ] {
        check_real(name, x, p, i)?;
    }
    for (name, x) in [
        ("S", p.segments),
        ("N", p.modes),
        ("model", p.model),
        ("solver", p.solver),
        ("nodes_per_panel", p.nodes_per_panel),
        ("initial_state", p.initial_state),
        ("max_rhs_per_step", p.max_rhs_per_step),
        ("buckling_side", p.buckling_side),
    ] {
        check_integer(name, x, p)?;
    }
    for (name, x) in [("dv/dt", i.dv_dt), ("dBa/dt", i.dba_dt), ("dalpha/dt", i.dalpha_dt)] {
        if !x.is_finite() {
            return Err(FmuError::bad(name, x, "not a finite number"));
        }
    }
    Ok(())
}

// ----- Model Exchange ------------------------------------------------------------------------
//
// The continuous states are x = (q, p) of the core (p = dq/dtau); the master's time is the FMU
// time t = T0 tau, so dx/dt = (p, a(q, p)) / T0 with a = Model::acceleration. The model has no
// events: no event indicators, no time events, fmi2NewDiscreteStates has nothing to do.

/// What a value reference of a directional derivative names.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Seed {
    /// x[j] (q then p), j < 2N.
    State(usize),
    /// v, Ba or alpha (0, 1, 2).
    Input(usize),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Unknown {
    /// dx[i]/dt, i < 2N.
    Derivative(usize),
    /// zeta1, eta1, theta1, tip_x, tip_y (0..5).
    Tip(usize),
}

impl Instance {
    fn require_interface(&self, interface: Interface, function: &'static str) -> Result<(), FmuError> {
        if self.interface == interface {
            Ok(())
        } else {
            Err(FmuError::WrongInterface { function, interface: self.interface })
        }
    }

    fn require_me(&self, function: &'static str, allowed: &[Phase], hint: &'static str) -> Result<(), FmuError> {
        self.require_interface(Interface::ModelExchange, function)?;
        self.require(allowed, hint)
    }

    /// The simulation for reading the state (built provisionally in initialisation mode).
    fn state_sim(&mut self) -> Result<&mut Simulation, FmuError> {
        match self.phase {
            Phase::Instantiated => {
                return Err(FmuError::IllegalCall { phase: self.phase, hint: "states exist from fmi2EnterInitializationMode on" })
            }
            Phase::InitializationMode => self.ensure_simulation()?,
            _ => {}
        }
        self.sim.as_mut().ok_or(FmuError::IllegalCall { phase: self.phase, hint: "no simulation state" })
    }

    fn n_states(&self) -> usize {
        2 * self.sim.as_ref().map_or(ME_MODES, |s| s.modes())
    }

    fn check_len(&self, what: &str, n: usize) -> Result<(), FmuError> {
        let expected = self.n_states();
        if n != expected {
            return Err(FmuError::BadArgument(format!("{what}: {n} values, but this FMU has {expected} continuous states (2N)")));
        }
        Ok(())
    }

    /// fmi2EnterEventMode (nothing happens at an event of this model).
    pub fn enter_event_mode(&mut self) -> FmuResult {
        self.require_me(
            "fmi2EnterEventMode",
            &[Phase::EventMode, Phase::ContinuousTimeMode],
            "fmi2EnterEventMode follows initialisation or continuous-time mode",
        )?;
        self.phase = Phase::EventMode;
        Ok(Outcome::Ok)
    }

    /// fmi2NewDiscreteStates: no discrete states, no next time event.
    pub fn new_discrete_states(&mut self) -> FmuResult {
        self.require_me("fmi2NewDiscreteStates", &[Phase::EventMode], "fmi2NewDiscreteStates is called in event mode")?;
        Ok(Outcome::Ok)
    }

    /// fmi2EnterContinuousTimeMode.
    pub fn enter_continuous_time_mode(&mut self) -> FmuResult {
        self.require_me("fmi2EnterContinuousTimeMode", &[Phase::EventMode], "fmi2EnterContinuousTimeMode follows event mode")?;
        self.phase = Phase::ContinuousTimeMode;
        Ok(Outcome::Ok)
    }

    /// fmi2CompletedIntegratorStep: never asks for an event or to terminate.
    pub fn completed_integrator_step(&mut self) -> FmuResult {
        self.require_me(
            "fmi2CompletedIntegratorStep",
            &[Phase::ContinuousTimeMode],
            "fmi2CompletedIntegratorStep is called in continuous-time mode",
        )?;
        self.last_successful_time = self.time;
        Ok(Outcome::Ok)
    }

    /// fmi2SetTime (s). The model is autonomous: time only labels the state.
    pub fn set_time(&mut self, t: f64) -> FmuResult {
        self.require_me(
            "fmi2SetTime",
            &[Phase::EventMode, Phase::ContinuousTimeMode],
            "fmi2SetTime is called in event or continuous-time mode",
        )?;
        if !t.is_finite() {
            return Err(FmuError::bad("time", t, "must be finite"));
        }
        self.time = t;
        Ok(Outcome::Ok)
    }

    /// fmi2SetContinuousStates: x = (q, p); all or nothing.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> FmuResult {
        self.require_me(
            "fmi2SetContinuousStates",
            &[Phase::ContinuousTimeMode],
            "fmi2SetContinuousStates is called in continuous-time mode",
        )?;
        self.check_len("fmi2SetContinuousStates", x.len())?;
        if let Some(k) = x.iter().position(|v| !v.is_finite()) {
            return Err(FmuError::bad("x", x[k], format!("state {k} is not a finite number")));
        }
        let n = x.len() / 2;
        let sim = self.sim.as_mut().ok_or(FmuError::Unsupported("no simulation"))?;
        if sim.state().y != x {
            sim.set_coordinates(&x[..n], &x[n..]).map_err(|e| FmuError::BadArgument(e.to_string()))?;
            self.cache.tip = None;
            self.cache.shape = None;
            self.derivatives = None;
        }
        Ok(Outcome::Ok)
    }

    /// fmi2GetContinuousStates.
    pub fn get_continuous_states(&mut self, out: &mut [f64]) -> FmuResult {
        self.require_me(
            "fmi2GetContinuousStates",
            &[Phase::InitializationMode, Phase::EventMode, Phase::ContinuousTimeMode, Phase::Terminated],
            "states can be read from fmi2EnterInitializationMode on",
        )?;
        let y = self.state_sim()?.state().y.clone();
        self.check_len("fmi2GetContinuousStates", out.len())?;
        out.copy_from_slice(&y);
        Ok(Outcome::Ok)
    }

    /// fmi2GetNominalsOfContinuousStates: q and p are O(1) (angles in radians, per tau).
    pub fn get_nominals(&mut self, out: &mut [f64]) -> FmuResult {
        self.require_interface(Interface::ModelExchange, "fmi2GetNominalsOfContinuousStates")?;
        self.require(
            &[Phase::Instantiated, Phase::InitializationMode, Phase::EventMode, Phase::ContinuousTimeMode, Phase::Terminated],
            "nominals can be read after fmi2Instantiate",
        )?;
        self.check_len("fmi2GetNominalsOfContinuousStates", out.len())?;
        out.iter_mut().for_each(|x| *x = 1.0);
        Ok(Outcome::Ok)
    }

    /// fmi2GetEventIndicators: the model has none.
    pub fn get_event_indicators(&mut self, n: usize) -> FmuResult {
        self.require_me(
            "fmi2GetEventIndicators",
            &[Phase::InitializationMode, Phase::EventMode, Phase::ContinuousTimeMode, Phase::Terminated],
            "event indicators can be read from fmi2EnterInitializationMode on",
        )?;
        if n != 0 {
            return Err(FmuError::BadArgument(format!("{n} event indicators requested; numberOfEventIndicators = 0")));
        }
        Ok(Outcome::Ok)
    }

    /// fmi2GetDerivatives: dx/dt = (p, a) / T0.
    pub fn get_derivatives(&mut self, out: &mut [f64]) -> FmuResult {
        self.require_me(
            "fmi2GetDerivatives",
            &[Phase::InitializationMode, Phase::EventMode, Phase::ContinuousTimeMode, Phase::Terminated],
            "derivatives can be read from fmi2EnterInitializationMode on",
        )?;
        self.check_len("fmi2GetDerivatives", out.len())?;
        let d = self.derivative_vector()?;
        out.copy_from_slice(d);
        Ok(Outcome::Ok)
    }

    /// The loads of the right-hand side: the inputs as handed to the simulation, as the pipe
    /// feels them (with a coil lag in co-simulation: the lagged field), without the ramp of v.
    fn rhs_loads(&mut self) -> Result<Loads, FmuError> {
        self.state_sim()?;
        self.push_inputs().map_err(|e| FmuError::BadArgument(format!("current inputs: {e}")))?;
        let sim = self.sim.as_ref().ok_or(FmuError::Unsupported("no simulation"))?;
        Ok(Loads { v_rate: 0.0, ..sim.effective_loads() })
    }

    fn derivative_vector(&mut self) -> Result<&[f64], FmuError> {
        let loads = self.rhs_loads()?;
        if !self.derivatives.as_ref().is_some_and(|(l, _)| *l == loads) {
            let t0 = self.params.t0;
            let sim = self.sim.as_mut().ok_or(FmuError::Unsupported("no simulation"))?;
            let n = sim.modes();
            let y = sim.state().y.clone();
            let mut d = vec![0.0; 2 * n];
            sim.model()
                .acceleration(&y[..n], &y[n..], &loads, &mut d[n..])
                .map_err(|e| FmuError::BadArgument(format!("derivatives at t = {} s: {e}", self.time)))?;
            d[..n].copy_from_slice(&y[n..]);
            d.iter_mut().for_each(|x| *x /= t0);
            self.derivatives = Some((loads, d));
        }
        Ok(&self.derivatives.as_ref().expect("filled above").1)
    }

    /// q[i], p[i], der(q[i]), der(p[i]) by value reference (None: not a state variable).
    fn state_variable(&mut self, r: u32) -> Result<Option<f64>, FmuError> {
        let n = ME_MODES as u32;
        let at = |first: u32| (first..first + n).contains(&r).then(|| (r - first) as usize);
        if let Some(k) = at(vr::Q_FIRST).or(at(vr::P_FIRST).map(|k| k + ME_MODES)) {
            let sim = self.state_sim()?;
            return sim
                .state()
                .y
                .get(k)
                .copied()
                .map(Some)
                .ok_or_else(|| FmuError::BadArgument(format!("state {k} of N = {} modes", sim.modes())));
        }
        if let Some(k) = at(vr::DER_Q_FIRST).or(at(vr::DER_P_FIRST).map(|k| k + ME_MODES)) {
            self.state_sim()?;
            if self.n_states() != 2 * ME_MODES {
                return Err(FmuError::BadArgument(format!(
                    "derivatives of this build's N = {ME_MODES} modes, but the instance has N = {}",
                    self.params.modes
                )));
            }
            return Ok(Some(self.derivative_vector()?[k]));
        }
        Ok(None)
    }

    fn seed(&self, r: u32) -> Result<Seed, FmuError> {
        let n = self.n_states() / 2;
        let at = |first: u32| (first..first + n as u32).contains(&r).then(|| (r - first) as usize);
        match r {
            vr::V => Ok(Seed::Input(0)),
            vr::BA => Ok(Seed::Input(1)),
            vr::ALPHA => Ok(Seed::Input(2)),
            _ => at(vr::Q_FIRST).or(at(vr::P_FIRST).map(|k| k + n)).map(Seed::State).ok_or_else(|| {
                FmuError::BadArgument(format!(
                    "value reference {r}: directional derivatives are taken with respect to the states q, p and the inputs v, Ba, alpha"
                ))
            }),
        }
    }

    fn unknown(&self, r: u32) -> Result<Unknown, FmuError> {
        let n = self.n_states() / 2;
        let at = |first: u32| (first..first + n as u32).contains(&r).then(|| (r - first) as usize);
        let tip = [vr::ZETA1, vr::ETA1, vr::THETA1, vr::TIP_X, vr::TIP_Y];
        if let Some(k) = tip.iter().position(|&t| t == r) {
            return Ok(Unknown::Tip(k));
        }
        at(vr::DER_Q_FIRST).or(at(vr::DER_P_FIRST).map(|k| k + n)).map(Unknown::Derivative).ok_or_else(|| {
            FmuError::BadArgument(format!(
                "value reference {r}: directional derivatives are provided for der(q), der(p) and the tip outputs zeta1, eta1, theta1, tip_x, tip_y"
            ))
        })
    }

    /// fmi2GetDirectionalDerivative: `dvUnknown = J dvKnown` with J the exact Jacobian of the
    /// derivatives with respect to states and inputs (analytic for the exact model, central
    /// differences of the acceleration for the cubic one) and of the tip outputs with respect
    /// to the states (analytic).
    pub fn directional_derivative(&mut self, unknowns: &[u32], knowns: &[u32], dv: &[f64], out: &mut [f64]) -> FmuResult {
        self.require(
            &[Phase::InitializationMode, Phase::EventMode, Phase::ContinuousTimeMode, Phase::StepComplete, Phase::Terminated],
            "directional derivatives are available from fmi2EnterInitializationMode on",
        )?;
        self.state_sim()?;
        let seeds = knowns.iter().map(|&r| self.seed(r)).collect::<Result<Vec<_>, _>>()?;
        let rows = unknowns.iter().map(|&r| self.unknown(r)).collect::<Result<Vec<_>, _>>()?;
        if let Some(x) = dv.iter().find(|x| !x.is_finite()) {
            return Err(FmuError::bad("dvKnown", x, "must be finite"));
        }
        let n = self.n_states() / 2;
        let jf = if rows.iter().any(|u| matches!(u, Unknown::Derivative(_))) { Some(self.derivative_jacobian()?) } else { None };
        let jy = if rows.iter().any(|u| matches!(u, Unknown::Tip(_))) {
            let sim = self.sim.as_mut().ok_or(FmuError::Unsupported("no simulation"))?;
            let q = sim.q().to_vec();
            Some(sim.model().output_jacobian(&q).map_err(|e| FmuError::BadArgument(format!("output Jacobian: {e}")))?.0)
        } else {
            None
        };
        let length = self.params.length;
        for (o, u) in out.iter_mut().zip(&rows) {
            let mut acc = 0.0;
            for (s, &d) in seeds.iter().zip(dv) {
                let col = match *s {
                    Seed::State(j) => j,
                    Seed::Input(k) => 2 * n + k,
                };
                acc += d * match *u {
                    Unknown::Derivative(i) => jf.as_ref().map_or(0.0, |j| j[(i, col)]),
                    Unknown::Tip(k) => match (*s, &jy) {
                        (Seed::State(j), Some(c)) if j < n => {
                            let row = if k >= 3 { k - 3 } else { k };
                            c[(row, j)] * if k >= 3 { length } else { 1.0 }
                        }
                        _ => 0.0,
                    },
                };
            }
            *o = acc;
        }
        Ok(Outcome::Ok)
    }

    /// d(dx/dt)/d(x, v, Ba, alpha): 2N x (2N + 3), per second.
    fn derivative_jacobian(&mut self) -> Result<nalgebra::DMatrix<f64>, FmuError> {
        let loads = self.rhs_loads()?;
        let (t0, p_per_ba, time) = (self.params.t0, self.params.p_per_ba, self.time);
        let sim = self.sim.as_mut().ok_or(FmuError::Unsupported("no simulation"))?;
        let n = sim.modes();
        let y = sim.state().y.clone();
        let (q, p) = (&y[..n], &y[n..]);
        let model = sim.model();
        let err = |e: crate::model::ModelError| FmuError::BadArgument(format!("Jacobian at t = {time} s: {e}"));
        let mut j = nalgebra::DMatrix::zeros(2 * n, 2 * n + 3);
        for i in 0..n {
            j[(i, n + i)] = 1.0;
        }
        match model.acceleration_jacobian(q, p, &loads).map_err(err)? {
            Some(aj) => {
                j.view_mut((n, 0), (n, n)).copy_from(&aj.d_dq);
                j.view_mut((n, n), (n, n)).copy_from(&aj.d_dp);
            }
            None => {
                // Cubic model: central differences of the acceleration (relative step 1e-6).
                let (mut plus, mut minus) = (vec![0.0; n], vec![0.0; n]);
                for c in 0..2 * n {
                    let h = 1e-6 * y[c].abs().max(1.0);
                    let mut yp = y.clone();
                    yp[c] += h;
                    model.acceleration(&yp[..n], &yp[n..], &loads, &mut plus).map_err(err)?;
                    yp[c] -= 2.0 * h;
                    model.acceleration(&yp[..n], &yp[n..], &loads, &mut minus).map_err(err)?;
                    for i in 0..n {
                        j[(n + i, c)] = (plus[i] - minus[i]) / (2.0 * h);
                    }
                }
            }
        }
        // Inputs, as in Model::state_space but at the current (q, p): N is quadratic in v
        // (central difference of step 1 is exact), affine in P (exact difference); alpha by a
        // central difference of step 1e-5. da/du = -M^-1 dN/du.
        let mut force = |l: Loads| model.generalized_forces(q, p, &l).map_err(err);
        let dn_dv = (force(Loads { v: loads.v + 1.0, ..loads })? - force(Loads { v: loads.v - 1.0, ..loads })?) * 0.5;
        let dn_dp = force(Loads { p: loads.p + 1.0, ..loads })? - force(loads)?;
        let h = 1e-5;
        let dn_da = (force(Loads { alpha: loads.alpha + h, ..loads })? - force(Loads { alpha: loads.alpha - h, ..loads })?) / (2.0 * h);
        let chol = model
            .mass_matrix(q)
            .map_err(err)?
            .cholesky()
            .ok_or_else(|| FmuError::BadArgument(format!("Jacobian at t = {time} s: mass matrix not positive definite")))?;
        for (k, (dn, scale)) in [(dn_dv, 1.0), (dn_dp, p_per_ba), (dn_da, 1.0)].into_iter().enumerate() {
            let da = chol.solve(&dn);
            for i in 0..n {
                j[(n + i, 2 * n + k)] = -da[i] * scale;
            }
        }
        Ok(j / t0)
    }
}
