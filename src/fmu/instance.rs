//! One FMU instance, independent of the FMI version: its data, the check of every call against
//! the table of src/fmu/calls.rs, logging and the life cycle (set-up, initialisation, terminate,
//! reset). Values, stepping, FMU states and Model Exchange are in the files beside this one;
//! physics, caching of analyses and the integrator live in [`Simulation`].

use std::collections::HashMap;

use super::calls::Call;
use super::config::{check_model_exchange, config_of};
use super::data::{Experiment, InputRates, Inputs, Interface, Parameters, Phase, Variant};
use super::error::{FmuError, FmuResult, Outcome};
use super::logging::{Category, Level, Logger};
use super::physical::PhysicalSide;
use super::state::Snapshot;
use super::validation;
use super::variables::SHAPE_POINTS;
use crate::accuracy::{self, ErrorEstimate};
use crate::analysis::OutputAnalysis;
use crate::model::kinematics::{ShapeSampler, Tip};
use crate::model::params::Num;
use crate::model::{Discretisation, Loads};
use crate::simulation::{SimConfig, SimError, Simulation};
use crate::solver::Method;

/// Outputs of the current state, computed on first read.
#[derive(Debug, Clone, Default)]
pub(super) struct OutputCache {
    pub tip: Option<Tip>,
    pub shape: Option<([f64; SHAPE_POINTS], [f64; SHAPE_POINTS])>,
    /// (critical_velocity, stability_margin, outcome) for the loads held by the simulation.
    pub analysis: Option<(f64, f64, Outcome)>,
    /// (dv_cr/dP, dv_cr/dalpha, outcome) for the field held by the simulation.
    pub sensitivity: Option<(f64, f64, Outcome)>,
}

/// The analysis outputs that one analysis gives together (src/fmu/values.rs).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(super) struct AnalysisValues {
    pub critical_velocity: f64,
    pub stability_margin: f64,
    pub instability: i32,
}

/// Loads for which the stability analysis failed (not retried until they change).
pub(super) type LoadsKey = (f64, f64, f64);

/// Warnings given once per excursion (reset when the condition ends).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Warned {
    /// The reduced rung left its validity.
    pub rung: bool,
    /// v, P outside the validated ranges.
    pub range: (bool, bool),
    /// alpha beyond +-2 pi (degrees typed as radians?).
    pub degrees: bool,
    /// stable_equilibria read as unknown beyond the branch search's verified |P|.
    pub uncounted: bool,
}

/// One FMU instance.
#[derive(Debug)]
pub struct Instance {
    pub(crate) logger: Logger,
    /// `fmi2` or `fmi3`: the prefix of the function names in messages.
    pub(super) prefix: &'static str,
    pub(super) phase: Phase,
    pub(super) params: Parameters,
    pub(super) inputs: Inputs,
    pub(super) rates: InputRates,
    pub(super) experiment: Experiment,
    /// FMU time t (s) of the current communication point.
    pub(super) time: f64,
    pub(super) last_successful_time: f64,
    /// The FMU asks the master to stop (after a failed step).
    pub(super) terminated: bool,
    /// Built at initialisation; provisional (rebuilt on change) in initialisation mode.
    pub(super) sim: Option<Simulation>,
    /// Parameters or inputs changed since `sim` was built (before the end of initialisation).
    pub(super) sim_dirty: bool,
    pub(super) sampler: Option<ShapeSampler>,
    pub(super) cache: OutputCache,
    pub(super) analysis_failed_for: Option<LoadsKey>,
    /// The field (P, alpha) whose dvcr_dBa, dvcr_dalpha were last explained in the log (where
    /// they are 0 by definition or could not be computed), so that it is said once per field.
    pub(super) sensitivity_noted_for: Option<(f64, f64)>,
    pub(super) states: HashMap<u64, Snapshot>,
    pub(super) next_state_id: u64,
    pub(super) warned: Warned,
    /// initial_state = 1 found no stable equilibrium at these loads, and the pipe starts in the
    /// unstable one (exiting initialisation says so in logSolver).
    pub(super) initial_unstable: Option<Loads>,
    /// `target_accuracy` is not met by the N in use: the warning exiting initialisation gives.
    pub(super) accuracy_unmet: Option<String>,
    pub(super) interface: Interface,
    /// Model Exchange: derivatives of the current state for these loads.
    pub(super) derivatives: Option<(Loads, Vec<f64>)>,
    /// The discretisation error estimate for these loads (derived data, not in FMU states).
    pub(super) error_cache: Option<(Loads, ErrorEstimate, Outcome)>,
    /// The analysis outputs' trackers (src/analysis/; derived data, not in FMU states: built
    /// with the simulation, emptied when a state is restored).
    pub(super) analysis: Option<OutputAnalysis>,
    /// critical_velocity, stability_margin and instability at the loads last analysed (their
    /// unknown values where the analysis failed there).
    pub(super) analysis_values: AnalysisValues,
    /// MagPipePhysical: the pipe and the flow speed that `params` and `inputs` are mapped from
    /// (src/fmu/physical.rs); None for MagPipe.
    pub(super) physical: Option<PhysicalSide>,
}

impl Instance {
    /// A fresh instance of `variant` (state Instantiated, start values everywhere); `prefix`
    /// names the FMI version's functions in messages (`"fmi2"`).
    pub fn new(logger: Logger, interface: Interface, prefix: &'static str, variant: Variant) -> Instance {
        let mut inst = Instance {
            logger,
            prefix,
            phase: Phase::Instantiated,
            params: Parameters::default(),
            inputs: Inputs::default(),
            rates: InputRates::default(),
            experiment: Experiment::default(),
            time: 0.0,
            last_successful_time: 0.0,
            terminated: false,
            sim: None,
            sim_dirty: true,
            sampler: None,
            cache: OutputCache::default(),
            analysis_failed_for: None,
            sensitivity_noted_for: None,
            states: HashMap::new(),
            next_state_id: 1,
            warned: Warned::default(),
            initial_unstable: None,
            accuracy_unmet: None,
            interface,
            derivatives: None,
            error_cache: None,
            analysis: None,
            analysis_values: AnalysisValues::default(),
            physical: (variant == Variant::Physical).then(PhysicalSide::default),
        };
        // MagPipePhysical's groups are those of its default pipe from the start.
        inst.sync_physical();
        inst
    }

    /// The FMU this instance is (MagPipe or MagPipePhysical).
    pub fn variant(&self) -> Variant {
        if self.physical.is_some() {
            Variant::Physical
        } else {
            Variant::Regular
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

    /// Log a warning (always formatted: warnings are rare).
    pub(super) fn warn(&self, message: &str) {
        self.logger.log(Level::Warning, Category::Warning, message);
    }

    /// Called by the FMI layer when a call failed: report it and move to the state it implies
    /// (StepFailed after a failed step, Error otherwise).
    pub fn fail(&mut self, function: &str, error: &FmuError) {
        let message = self.units().fmu_error(error);
        match error {
            FmuError::StepFailed { .. } => {
                self.logger.log(Level::Discard, Category::Error, &format!("{function}: {message}"));
                self.phase = Phase::StepFailed;
                self.terminated = true;
            }
            _ => {
                self.logger.log(Level::Error, Category::Error, &format!("{function}: {message}"));
                self.phase = Phase::Error;
            }
        }
    }

    /// Called by the FMI layer after a panic inside a call (a bug): the instance is unusable.
    pub fn fail_internal(&mut self, function: &str, what: &str) {
        self.phase = Phase::Error;
        self.logger.log(
            Level::Error,
            Category::Error,
            &format!("{function}: internal error ({what}); call {}Reset or {}FreeInstance", self.prefix, self.prefix),
        );
    }

    /// A refusal in the current phase; the hint's function names get this version's prefix.
    fn illegal(&self, hint: &str) -> FmuError {
        FmuError::IllegalCall { phase: self.phase, hint: hint.replace("fmi2", self.prefix) }
    }

    /// Check a call against the table of src/fmu/calls.rs: its interface, then the phase.
    pub(super) fn begin(&self, call: Call) -> Result<(), FmuError> {
        let rule = call.rule();
        if rule.interface.is_some_and(|i| i != self.interface) {
            return Err(FmuError::WrongInterface { function: format!("{}{call:?}", self.prefix), interface: self.interface });
        }
        if rule.phases.contains(&self.phase) {
            Ok(())
        } else {
            Err(self.illegal(rule.hint))
        }
    }

    // ----- life cycle ------------------------------------------------------------------------

    /// Turn debug logging on or off for `categories` (empty: all).
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> FmuResult {
        let unknown = self.logger.set_debug_logging(on, categories);
        if unknown.is_empty() {
            Ok(Outcome::Ok)
        } else {
            self.warn(&format!("{}SetDebugLogging: unknown log categories {unknown:?} ignored", self.prefix));
            Ok(Outcome::Warning)
        }
    }

    /// The experiment: tolerance, start and stop time.
    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start_time: f64, stop_time: Option<f64>) -> FmuResult {
        self.begin(Call::SetupExperiment)?;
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

    /// Enter initialisation mode.
    pub fn enter_initialization_mode(&mut self) -> FmuResult {
        self.begin(Call::EnterInitializationMode)?;
        self.time = self.experiment.start_time;
        self.phase = Phase::InitializationMode;
        Ok(Outcome::Ok)
    }

    /// Exit initialisation mode: the simulation starts from the initial state; fmi2Warning where
    /// the results cannot be vouched for (src/fmu/plausibility.rs).
    pub fn exit_initialization_mode(&mut self) -> FmuResult {
        self.begin(Call::ExitInitializationMode)?;
        self.ensure_simulation()?;
        let outcome = self.check_at_initialisation();
        self.phase = match self.interface {
            Interface::CoSimulation => Phase::StepComplete,
            Interface::ModelExchange => Phase::EventMode,
        };
        self.last_successful_time = self.time;
        self.terminated = false;
        Ok(outcome)
    }

    /// Terminate.
    pub fn terminate(&mut self) -> FmuResult {
        self.begin(Call::Terminate)?;
        self.phase = Phase::Terminated;
        Ok(Outcome::Ok)
    }

    /// Reset: back to the state after instantiation (stored FMU states are kept); allowed in
    /// every phase.
    pub fn reset(&mut self) -> FmuResult {
        let states = std::mem::take(&mut self.states);
        let next_state_id = self.next_state_id;
        let logger = std::mem::replace(&mut self.logger, Logger::silent(""));
        *self = Instance { states, next_state_id, ..Instance::new(logger, self.interface, self.prefix, self.variant()) };
        self.logger.reset();
        Ok(Outcome::Ok)
    }

    /// Build the initial simulation if parameters or inputs changed since it was built.
    pub(super) fn ensure_simulation(&mut self) -> Result<(), FmuError> {
        if self.sim.is_some() && !self.sim_dirty {
            return Ok(());
        }
        // MagPipePhysical: the groups of the pipe, checked as a whole (src/fmu/physical.rs).
        self.apply_physical()?;
        // What depends on two values, with the final ones (a set call checks each value alone).
        validation::check_final_values(&self.inputs, &self.rates, &self.params)?;
        let mut config = config_of(&self.params, &self.experiment)?;
        if self.interface == Interface::ModelExchange {
            check_model_exchange(&self.params)?;
        }
        let init = FmuError::Initialisation;
        self.accuracy_unmet = None;
        if let Err(e) = self.choose_modes(&mut config) {
            // The analysis behind target_accuracy failed: the simulation goes on with N as set.
            let at = self.inputs_in_own_units();
            let e = self.units().sim_error(&e);
            self.warn(&format!(
                "target_accuracy = {}: the error estimate failed at {at} ({e}); N = {} is used",
                self.params.target_accuracy, config.disc.modes
            ));
        }
        let mut sim = Simulation::new(config).map_err(init)?;
        let i = self.inputs;
        sim.set_loads(i.v, self.params.p_per_ba * i.ba, i.alpha, false).map_err(init)?;
        self.initial_unstable = None;
        if self.params.initial_state == 1 && !sim.start_at_equilibrium().map_err(init)? {
            self.initial_unstable = Some(sim.state().loads);
        }
        if sim.start_substitute().is_some() {
            let at = self.inputs_in_own_units();
            let (name, _) = self.units().critical_names();
            self.log(Level::Ok, Category::Solver, || {
                format!("initial_state = 1: no static equilibrium was found at {at}; the pipe starts at rest where the stable branch ends, at {name}")
            });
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
        self.error_cache = None;
        self.analysis = None;
        self.analysis_values = AnalysisValues::default();
        self.analysis_failed_for = None;
        self.sensitivity_noted_for = None;
        Ok(())
    }

    /// `target_accuracy`: in co-simulation the N it needs at the start inputs replaces N (the
    /// default quadrature of that N); in Model Exchange (N fixed by the build) N is checked
    /// against it. Logged either way; where the N in use misses it (even the largest N that
    /// target_accuracy chooses, or the build's), exiting initialisation warns with the errors.
    fn choose_modes(&mut self, config: &mut SimConfig) -> Result<(), SimError> {
        let target = self.params.target_accuracy;
        if target <= 0.0 {
            return Ok(());
        }
        let i = self.inputs;
        let loads = Loads { v: i.v, v_rate: 0.0, p: self.params.p_per_ba * i.ba, alpha: i.alpha, ..Loads::default() };
        let units = self.units();
        let (critical, _) = units.critical_names();
        match self.interface {
            Interface::CoSimulation => {
                let choice = accuracy::modes_for_accuracy(config, &loads, target)?;
                let (n, e) = (choice.modes, choice.estimate);
                config.disc = Discretisation::for_modes(n);
                self.log(Level::Ok, Category::Solver, || {
                    format!(
                        "target_accuracy = {}: N = {n} (estimated errors: {critical} {}, tip {:.2e} L)",
                        Num(target),
                        units.speed(e.critical_velocity),
                        e.tip
                    )
                });
                if !choice.met {
                    self.accuracy_unmet = Some(format!(
                        "target_accuracy = {} cannot be met: N = {n}, the most modes target_accuracy chooses, reaches estimated relative errors of {:.2e} ({critical}) and {:.2e} (tip); the simulation runs with N = {n}",
                        Num(target),
                        choice.relative_critical_velocity_error(),
                        e.tip
                    ));
                }
            }
            Interface::ModelExchange => {
                let (x, e) = accuracy::error_estimate(config, &loads)?;
                if !e.meets(target, x.critical_velocity) {
                    self.accuracy_unmet = Some(format!(
                        "target_accuracy = {} is not met by this build's N = {} (estimated relative errors: {critical} {:.2e}, tip {:.2e}); build one with more modes: cargo xtask fmu --modes N",
                        Num(target),
                        config.disc.modes,
                        e.critical_velocity / x.critical_velocity.abs(),
                        e.tip
                    ));
                }
            }
        }
        Ok(())
    }

    /// The simulation, built provisionally in initialisation mode; refused before it.
    pub(super) fn initialised_sim(&mut self, hint: &'static str) -> Result<&mut Simulation, FmuError> {
        match self.phase {
            Phase::Instantiated => return Err(self.illegal(hint)),
            Phase::InitializationMode => self.ensure_simulation()?,
            _ => {}
        }
        let phase = self.phase;
        self.sim.as_mut().ok_or(FmuError::IllegalCall { phase, hint: "no simulation state".into() })
    }

    /// Hand the inputs to the simulation: a jump applies the flow impulse (if enabled); the
    /// derivatives become the ramps of the next step, dv/dtau = T0 dv/dt, dP/dtau = T0 P_per_Ba
    /// dBa/dt, dalpha/dtau = T0 dalpha/dt.
    pub(super) fn push_inputs(&mut self) -> Result<(), SimError> {
        let Some(sim) = self.sim.as_mut() else { return Ok(()) };
        let held = sim.state().loads;
        let i = self.inputs;
        let p = self.params.p_per_ba * i.ba;
        // A difference at the level of rounding (an input set to the end of its own ramp) is no jump.
        let near = |a: f64, b: f64| (a - b).abs() <= 64.0 * f64::EPSILON * a.abs().max(b.abs()).max(1.0);
        if !(near(held.v, i.v) && near(held.p, p) && near(held.alpha, i.alpha)) {
            // Model Exchange has no events: the flow impulse (a jump of p) is co-simulation only.
            let impulse = self.interface == Interface::CoSimulation && self.params.flow_impulse && !near(held.v, i.v);
            sim.set_loads(i.v, p, i.alpha, impulse)?;
            self.cache = OutputCache::default();
        }
        let ramps = validation::loads_of(&i, &self.rates, &self.params);
        if held.v_rate != ramps.v_rate {
            sim.set_flow_rate(ramps.v_rate)?;
        }
        if held.p_rate != ramps.p_rate || held.alpha_rate != ramps.alpha_rate {
            sim.set_field_rate(ramps.p_rate, ramps.alpha_rate)?;
        }
        Ok(())
    }
}
