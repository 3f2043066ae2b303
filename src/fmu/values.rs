//! Getting and setting variables: each value reference becomes a typed variable of the list
//! (src/fmu/variables.rs) once, every value is checked before any is stored (all or nothing),
//! and outputs are computed from the simulation on first read and cached.

use super::calls::Call;
use super::data::{Inputs, Parameters, Phase};
use super::error::{FmuError, FmuResult, Outcome};
use super::instance::{Instance, OutputCache};
use super::logging::{Category, Level};
use super::validation::{check_input_alone, check_inputs, check_integer_parameter, check_real_parameter_alone};
use super::variables::{BooleanParameter, IntegerOutput, IntegerVariable, RealOutput, RealVariable, VarType, SHAPE_POINTS};
use crate::accuracy::ErrorEstimate;
use crate::analysis::{AnalysisError, OutputAnalysis};
use crate::model::branches::{BranchError, Instability};
use crate::model::params::Num;
use crate::model::Loads;

/// What an analysis output that could not be computed at the current inputs reads: -1, outside
/// the range of every one of them that has a bound (critical_velocity and the error estimates
/// are >= 0, instability is 0..2, stable_equilibria >= 0); stability_margin, dvcr_dBa and
/// dvcr_dalpha read 0 then, with instability = -1 (docs/fmu.md, "Analysis outputs").
pub const UNKNOWN: f64 = -1.0;

/// The Integer outputs' unknown value ([`UNKNOWN`]).
pub const UNKNOWN_INTEGER: i32 = -1;

impl Instance {
    /// Set Real variables.
    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> FmuResult {
        self.begin(Call::SetReal)?;
        let (mut params, mut inputs, mut physical, mut rates) = (self.params, self.inputs, self.physical, self.rates);
        for (&r, &x) in vrs.iter().zip(values) {
            if let Some(side) = physical.as_mut() {
                if self.set_physical_real(side, r, x)? {
                    continue;
                }
            }
            match RealVariable::from_vr(r).ok_or(FmuError::UnknownVariable { vr: r, ty: VarType::Real })? {
                RealVariable::Input(var) => {
                    inputs.set_real(var, x);
                    // Until the parameters are final, the loads they give with the inputs are
                    // checked at initialisation (src/fmu/validation.rs); MagPipePhysical's by
                    // its mapping below, in its units.
                    if self.parameters_final() && physical.is_none() {
                        check_inputs(var.name(), x, &inputs, &self.rates, &params)?;
                    } else {
                        check_input_alone(var, x)?;
                    }
                }
                RealVariable::Parameter(var) => {
                    self.check_parameter_settable(var.name())?;
                    params.set_real(var, x);
                    check_real_parameter_alone(var, x)?;
                }
                other => return Err(FmuError::NotSettable { name: other.name(), why: "at all (it is an output)" }),
            }
        }
        if let Some(side) = &physical {
            // MagPipePhysical: the groups and v of the pipe and U. While the parameters may still
            // change, a pipe that does not map yet is no error: the first call that needs it says why.
            match super::physical::map(side, &params, &inputs, &rates) {
                Ok(m) => (params, inputs, rates) = (m.params, m.inputs, m.rates),
                Err(e) if !matches!(self.phase, Phase::Instantiated | Phase::InitializationMode) => return Err(e),
                Err(_) => {}
            }
        }
        self.commit(params, inputs);
        if physical != self.physical || rates != self.rates {
            (self.physical, self.rates) = (physical, rates);
            if matches!(self.phase, Phase::Instantiated | Phase::InitializationMode) {
                self.sim_dirty = true;
            }
        }
        // Warnings for results the FMU cannot vouch for come where the values are used, with the
        // values in use (src/fmu/plausibility.rs): a set call only refuses.
        Ok(Outcome::Ok)
    }

    /// Set Integer (and Enumeration) parameters.
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> FmuResult {
        self.begin(Call::SetInteger)?;
        let mut params = self.params;
        for (&r, &x) in vrs.iter().zip(values) {
            match IntegerVariable::from_vr(r).ok_or(FmuError::UnknownVariable { vr: r, ty: VarType::Integer })? {
                IntegerVariable::Parameter(var) => {
                    self.check_parameter_settable(var.name())?;
                    params.set_integer(var, x);
                    check_integer_parameter(var, x)?;
                }
                IntegerVariable::Output(var) => return Err(FmuError::NotSettable { name: var.name(), why: "at all (it is an output)" }),
            }
        }
        self.commit(params, self.inputs);
        Ok(Outcome::Ok)
    }

    /// Set Boolean parameters.
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> FmuResult {
        self.begin(Call::SetBoolean)?;
        let mut params = self.params;
        for (&r, &x) in vrs.iter().zip(values) {
            let var = BooleanParameter::from_vr(r).ok_or(FmuError::UnknownVariable { vr: r, ty: VarType::Boolean })?;
            self.check_parameter_settable(var.name())?;
            params.set_boolean(var, x);
        }
        self.commit(params, self.inputs);
        Ok(Outcome::Ok)
    }

    /// Set String variables: MagPipe has none.
    pub fn set_string(&mut self, vrs: &[u32]) -> FmuResult {
        self.begin(Call::SetString)?;
        match vrs.first() {
            Some(&r) => Err(FmuError::UnknownVariable { vr: r, ty: VarType::String }),
            None => Ok(Outcome::Ok),
        }
    }

    /// Whether the parameters are fixed (initialisation is over).
    pub(super) fn parameters_final(&self) -> bool {
        !matches!(self.phase, Phase::Instantiated | Phase::InitializationMode)
    }

    pub(super) fn check_parameter_settable(&self, name: &'static str) -> Result<(), FmuError> {
        match self.phase {
            Phase::Instantiated | Phase::InitializationMode => Ok(()),
            _ => Err(FmuError::NotSettable { name, why: "after initialisation (variability fixed)" }),
        }
    }

    pub(super) fn commit(&mut self, params: Parameters, inputs: Inputs) {
        if params != self.params || inputs != self.inputs {
            if matches!(self.phase, Phase::Instantiated | Phase::InitializationMode) {
                self.sim_dirty = true;
            }
            self.params = params;
            self.inputs = inputs;
        }
    }

    /// Get Real variables.
    pub fn get_real(&mut self, vrs: &[u32], out: &mut [f64]) -> FmuResult {
        let mut outcome = Outcome::Ok;
        for (&r, o) in vrs.iter().zip(out.iter_mut()) {
            if let Some((x, oc)) = self.get_physical_real(r)? {
                *o = x;
                outcome = outcome.worst(oc);
                continue;
            }
            let (x, oc) = match RealVariable::from_vr(r).ok_or(FmuError::UnknownVariable { vr: r, ty: VarType::Real })? {
                RealVariable::Input(var) => (self.inputs.real(var), Outcome::Ok),
                RealVariable::Parameter(var) => (self.params.real(var), Outcome::Ok),
                RealVariable::Output(var) => self.output(var)?,
                RealVariable::State(k) => (self.state_value(k)?, Outcome::Ok),
                RealVariable::Derivative(k) => (self.derivative_value(k)?, Outcome::Ok),
                RealVariable::Time => (self.time, Outcome::Ok),
            };
            *o = x;
            outcome = outcome.worst(oc);
        }
        Ok(outcome)
    }

    pub(super) fn output(&mut self, var: RealOutput) -> Result<(f64, Outcome), FmuError> {
        self.initialised_sim("outputs can be read from fmi2EnterInitializationMode on")?;
        let length = self.params.length;
        match var {
            RealOutput::CriticalVelocity => self.analysis_output().map(|(vcr, _, o)| (vcr, o)),
            // The core's margin is per tau; the output per second (t = T0 tau).
            RealOutput::StabilityMargin => self.analysis_output().map(|(_, margin, o)| (margin / self.params.t0, o)),
            // dv_cr/dBa = P_per_Ba dv_cr/dP (P = P_per_Ba Ba).
            RealOutput::DvcrDba => self.sensitivity_output().map(|(d, _, o)| (d * self.params.p_per_ba, o)),
            RealOutput::DvcrDalpha => self.sensitivity_output().map(|(_, d, o)| (d, o)),
            RealOutput::CriticalVelocityError => self.error_estimate().map(|(e, o)| (e.critical_velocity, o)),
            RealOutput::TipError => self.error_estimate().map(|(e, o)| (if e.tip == UNKNOWN { UNKNOWN } else { length * e.tip }, o)),
            RealOutput::ShapeX(k) => Ok((length * self.shape()?.0[k], Outcome::Ok)),
            RealOutput::ShapeY(k) => Ok((length * self.shape()?.1[k], Outcome::Ok)),
            RealOutput::Zeta1 => Ok((self.tip()?.zeta1, Outcome::Ok)),
            RealOutput::Eta1 => Ok((self.tip()?.eta1, Outcome::Ok)),
            RealOutput::Theta1 => Ok((self.tip()?.theta1, Outcome::Ok)),
            RealOutput::TipX => Ok((length * (1.0 + self.tip()?.zeta1), Outcome::Ok)),
            RealOutput::TipY => Ok((length * self.tip()?.eta1, Outcome::Ok)),
        }
    }

    fn tip(&mut self) -> Result<crate::model::kinematics::Tip, FmuError> {
        if let Some(t) = self.cache.tip {
            return Ok(t);
        }
        let units = self.units();
        let sim = self.sim.as_mut().ok_or(FmuError::Unsupported("no simulation"))?;
        let t = sim.tip().map_err(|e| FmuError::BadArgument(format!("tip of the current state: {}", units.sim_error(&e))))?;
        self.cache.tip = Some(t);
        Ok(t)
    }

    fn shape(&mut self) -> Result<([f64; SHAPE_POINTS], [f64; SHAPE_POINTS]), FmuError> {
        if let Some(s) = self.cache.shape {
            return Ok(s);
        }
        let units = self.units();
        let sim = self.sim.as_mut().ok_or(FmuError::Unsupported("no simulation"))?;
        let sampler = self.sampler.as_ref().ok_or(FmuError::Unsupported("no shape sampler before initialisation"))?;
        let (mut xs, mut ys) = ([0.0; SHAPE_POINTS], [0.0; SHAPE_POINTS]);
        sim.shape(sampler, &mut xs, &mut ys)
            .map_err(|e| FmuError::BadArgument(format!("shape of the current state: {}", units.sim_error(&e))))?;
        self.cache.shape = Some((xs, ys));
        Ok((xs, ys))
    }

    /// The Integer outputs of the branch rule: `instability` (with critical_velocity) and
    /// `stable_equilibria` (the branch search at the current inputs). On failure
    /// [`UNKNOWN_INTEGER`] with fmi2Warning and a logged reason; beyond the |P| where the search
    /// is complete [`UNKNOWN_INTEGER`] with fmi2OK and a logSolver line once per excursion.
    fn integer_output(&mut self, var: IntegerOutput) -> Result<(i32, Outcome), FmuError> {
        self.initialised_sim("outputs can be read from fmi2EnterInitializationMode on")?;
        match var {
            IntegerOutput::ModesUsed => Ok((self.sim.as_ref().map_or(0, |s| s.modes() as i32), Outcome::Ok)),
            IntegerOutput::ActiveModel => {
                let sim = self.sim.as_ref().ok_or(FmuError::Unsupported("no simulation"))?;
                Ok((super::config::model_code(sim.active_rung(), sim.config().fidelity), Outcome::Ok))
            }
            IntegerOutput::Instability => {
                let (_, _, outcome) = self.analysis_output()?;
                Ok((self.analysis_values.instability, outcome))
            }
            IntegerOutput::StableEquilibria => {
                let loads = self.output_analysis()?;
                let result = self.trackers().stable_equilibria(&loads);
                self.log_analysis_notes();
                match result {
                    Ok(k) => {
                        self.warned.uncounted = false;
                        Ok((k, Outcome::Ok))
                    }
                    // By design, not a failure: the value -1 says it, once per excursion.
                    Err(e @ AnalysisError::Branch(BranchError::SearchUnverified { .. })) => {
                        if !self.warned.uncounted {
                            let at = self.inputs_in_own_units();
                            let e = self.units().analysis_error(&e);
                            self.log(Level::Ok, Category::Solver, || format!("stable_equilibria reads -1 (unknown) at {at}: {e}"));
                            self.warned.uncounted = true;
                        }
                        Ok((UNKNOWN_INTEGER, Outcome::Ok))
                    }
                    Err(e) => {
                        let at = self.inputs_in_own_units();
                        let e = self.units().analysis_error(&e);
                        self.warn(&format!(
                            "stable_equilibria could not be computed at {at} (the branch search failed: {e}); it reads -1 (unknown)"
                        ));
                        Ok((UNKNOWN_INTEGER, Outcome::Warning))
                    }
                }
            }
        }
    }

    /// The trackers of the analysis outputs (built on first use) and the steady loads the pipe
    /// feels now, with the inputs handed to the simulation first (as a step would).
    fn output_analysis(&mut self) -> Result<Loads, FmuError> {
        let units = self.units();
        self.push_inputs().map_err(|e| FmuError::BadArgument(format!("current inputs: {}", units.sim_error(&e))))?;
        let sim = self.sim.as_ref().ok_or(FmuError::Unsupported("no simulation"))?;
        let loads = sim.effective_loads().held();
        if self.analysis.is_none() {
            self.analysis =
                Some(OutputAnalysis::new(sim.config()).map_err(|e| FmuError::BadArgument(format!("analysis: {}", units.model_error(&e))))?);
        }
        Ok(loads)
    }

    /// The trackers, after [`Instance::output_analysis`] built them.
    fn trackers(&mut self) -> &mut OutputAnalysis {
        self.analysis.as_mut().expect("built by output_analysis")
    }

    /// The current inputs as this FMU names them, in its units: `v = .., Ba = .. T, alpha = ..
    /// rad` (MagPipePhysical: `U = .. m/s` for v).
    pub(super) fn inputs_in_own_units(&self) -> String {
        let i = &self.inputs;
        let flow = match &self.physical {
            Some(side) => format!("U = {} m/s", Num(side.u)),
            None => format!("v = {}", Num(i.v)),
        };
        format!("{flow}, Ba = {} T, alpha = {} rad", Num(i.ba), Num(i.alpha))
    }

    /// Log (logSolver) why trackers fell back to the full search since the last call, in this
    /// FMU's names.
    fn log_analysis_notes(&mut self) {
        let notes = self.analysis.as_mut().map(|a| a.take_notes()).unwrap_or_default();
        if notes.is_empty() {
            return;
        }
        let units = self.units();
        for note in notes {
            self.log(Level::Ok, Category::Solver, || units.note(&note));
        }
    }

    /// critical_velocity and stability_margin for the current inputs. Where the analysis fails
    /// (no static equilibrium found, say) they read [`UNKNOWN`] (critical_velocity, instability)
    /// and 0 (stability_margin), with fmi2Warning and one logged reason; never NaN.
    fn analysis_output(&mut self) -> Result<(f64, f64, Outcome), FmuError> {
        let loads = self.output_analysis()?;
        if let Some(a) = self.cache.analysis {
            return Ok(a);
        }
        let key = (loads.v, loads.p, loads.alpha);
        let mut outcome = Outcome::Ok;
        let mut failure = None;
        if self.analysis_failed_for == Some(key) {
            outcome = Outcome::Warning;
        } else {
            let analysis = self.trackers();
            let critical = analysis.critical(&loads);
            let equilibrium = analysis.equilibrium(&loads);
            let finite = |x: f64| if x.is_finite() { Some(x) } else { None };
            let last = &mut self.analysis_values;
            match critical.as_ref().ok().and_then(|c| finite(c.critical_velocity).map(|v| (v, c.instability))) {
                Some((v, kind)) => (last.critical_velocity, last.instability) = (v, kind),
                None => (last.critical_velocity, last.instability) = (UNKNOWN, UNKNOWN_INTEGER),
            }
            last.stability_margin = equilibrium.as_ref().ok().and_then(|e| finite(e.margin)).unwrap_or(0.0);
            let units = self.units();
            let (critical_name, _) = units.critical_names();
            if let Err(e) = critical.as_ref() {
                failure = Some((format!("{critical_name} and instability read -1 (unknown)"), units.analysis_error(e)));
            } else if let Err(e) = equilibrium.as_ref() {
                failure = Some(("stability_margin reads 0 (unknown)".to_string(), units.analysis_error(e)));
            }
            if failure.is_some() {
                outcome = Outcome::Warning;
            }
        }
        self.log_analysis_notes();
        let last = self.analysis_values;
        let a = (last.critical_velocity, last.stability_margin, outcome);
        if let Some((what, e)) = failure {
            self.analysis_failed_for = Some(key);
            let at = self.inputs_in_own_units();
            self.warn(&format!("the stability analysis failed at {at} ({e}); {what}"));
        } else if self.analysis_failed_for == Some(key) {
            let last = &mut self.analysis_values;
            (last.critical_velocity, last.instability, last.stability_margin) = (UNKNOWN, UNKNOWN_INTEGER, 0.0);
        }
        self.cache.analysis = Some(a);
        Ok(a)
    }

    /// `(dv_cr/dP, dv_cr/dalpha)` for the current field ([`OutputAnalysis::critical_velocity_sensitivity`],
    /// docs/sensitivity.md), cached with the outputs. Never NaN: 0 where critical_velocity is
    /// constant nearby (stable up to v = 30, or no stable equilibrium at rest) and at a kink of a
    /// mirror-symmetric field (the mean of the one-sided derivatives), said once per field in the
    /// log (logSolver); 0 with fmi2Warning and a logged reason where it has no derivative (a loss
    /// at a branch point) or the analysis failed.
    fn sensitivity_output(&mut self) -> Result<(f64, f64, Outcome), FmuError> {
        let (_, _, analysis) = self.analysis_output()?;
        if let Some(s) = self.cache.sensitivity {
            return Ok(s);
        }
        let held = self.output_analysis()?;
        let (key, loads) = ((held.p, held.alpha), (held.v, held.p, held.alpha));
        let first = self.sensitivity_noted_for != Some(key);
        let units = self.units();
        let result = if self.analysis_failed_for == Some(loads) {
            Err("the stability analysis failed (see the warning above)".to_string())
        } else {
            self.trackers().critical_velocity_sensitivity(&held).map_err(|e| units.analysis_error(&e))
        };
        let where_ = format!("Ba = {} T, alpha = {} rad", Num(self.inputs.ba), Num(self.inputs.alpha));
        let (d_ba, d_alpha) = units.derivative_names();
        let (critical, _) = units.critical_names();
        let value = match result {
            Ok(c) if c.kind == Instability::None || c.at_rest => {
                if first {
                    let why = if c.at_rest {
                        format!("no stable equilibrium is left at rest ({})", units.critical(0.0))
                    } else {
                        let end = crate::model::stability::CriticalOptions::default().v_max;
                        format!("the pipe is stable up to {} ({})", units.flow(end), units.critical(end))
                    };
                    self.log(Level::Ok, Category::Solver, || format!("at {where_} {why}: {d_ba} and {d_alpha} are 0"));
                }
                (0.0, 0.0, analysis)
            }
            Ok(c) => {
                let kinked = |k: usize| c.kink[k].then_some(c.derivatives[k]);
                let per = match units.physical {
                    Some(_) => "(in m/s per tesla of Ba or per rad)",
                    None => "(per unit of P or rad)",
                };
                for (k, (name, one_sided)) in [("Ba", kinked(0)), ("alpha", kinked(1))].into_iter().enumerate() {
                    if let (Some(d), true) = (one_sided, first) {
                        // MagPipe's dP of the core per tesla of Ba, per rad of alpha; MagPipePhysical's in m/s.
                        let d = match units.physical {
                            Some(s) if k == 0 => d * s.p_per_ba * s.u_per_v,
                            Some(s) => d * s.u_per_v,
                            None => d,
                        };
                        let derivative = if k == 0 { d_ba } else { d_alpha };
                        self.log(Level::Ok, Category::Solver, || {
                            format!(
                                "at {where_} {critical} has a kink in {name}: the field is mirror-symmetric and the path took the buckling_side branch, the mirror image takes over on the other side; one-sided derivatives +-{d:e} {per}, {derivative} is their mean 0"
                            )
                        });
                    }
                }
                let value = |k: usize| if c.kink[k] { 0.0 } else { c.derivatives[k] };
                (value(0), value(1), analysis)
            }
            Err(e) => {
                if first {
                    self.warn(&format!("{d_ba} and {d_alpha} at {where_} read 0 (unknown): {e}"));
                }
                (0.0, 0.0, Outcome::Warning)
            }
        };
        let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
        let value = (finite(value.0), finite(value.1), value.2);
        self.sensitivity_noted_for = Some(key);
        self.cache.sensitivity = Some(value);
        Ok(value)
    }

    /// The estimated discretisation errors at the current inputs (src/accuracy.rs) from the
    /// trackers at N and 2N + 2 (src/analysis/accuracy.rs): that of critical_velocity depends
    /// on the field only, that of the tip on the loads; an estimate that fails reads [`UNKNOWN`]
    /// (never 0, which would claim an exact result), with fmi2Warning and a logged reason.
    fn error_estimate(&mut self) -> Result<(ErrorEstimate, Outcome), FmuError> {
        let loads = self.output_analysis()?;
        if let Some((key, e, o)) = self.error_cache {
            if key == loads {
                return Ok((e, o));
            }
        }
        let analysis = self.trackers();
        let critical = analysis.critical_velocity_error(&loads);
        let tip = analysis.tip_error(&loads);
        self.log_analysis_notes();
        let units = self.units();
        let (_, critical_name) = units.critical_names();
        let mut failed = Vec::new();
        let mut value = |r: Result<f64, crate::analysis::AnalysisError>, name: &str| match r {
            Ok(x) if x.is_finite() => x,
            Ok(_) => {
                failed.push(format!("{name} (not finite)"));
                UNKNOWN
            }
            Err(e) => {
                failed.push(format!("{name} ({})", units.analysis_error(&e)));
                UNKNOWN
            }
        };
        let e = ErrorEstimate { critical_velocity: value(critical, critical_name), tip: value(tip, "tip_error") };
        let o = if failed.is_empty() { Outcome::Ok } else { Outcome::Warning };
        if !failed.is_empty() {
            let at = self.inputs_in_own_units();
            self.warn(&format!("the discretisation error estimate failed at {at}: {}; it reads -1 (unknown)", failed.join(", ")));
        }
        self.error_cache = Some((loads, e, o));
        Ok((e, o))
    }

    /// Get Integer (and Enumeration) variables.
    pub fn get_integer(&mut self, vrs: &[u32], out: &mut [i32]) -> FmuResult {
        let mut outcome = Outcome::Ok;
        for (&r, o) in vrs.iter().zip(out.iter_mut()) {
            *o = match IntegerVariable::from_vr(r).ok_or(FmuError::UnknownVariable { vr: r, ty: VarType::Integer })? {
                IntegerVariable::Parameter(var) => self.params.integer(var),
                IntegerVariable::Output(var) => {
                    let (value, oc) = self.integer_output(var)?;
                    outcome = outcome.worst(oc);
                    value
                }
            };
        }
        Ok(outcome)
    }

    /// Get Boolean variables.
    pub fn get_boolean(&mut self, vrs: &[u32], out: &mut [bool]) -> FmuResult {
        for (&r, o) in vrs.iter().zip(out.iter_mut()) {
            *o = self.params.boolean(BooleanParameter::from_vr(r).ok_or(FmuError::UnknownVariable { vr: r, ty: VarType::Boolean })?);
        }
        Ok(Outcome::Ok)
    }

    /// Get String variables: MagPipe has none.
    pub fn get_string(&mut self, vrs: &[u32]) -> FmuResult {
        match vrs.first() {
            Some(&r) => Err(FmuError::UnknownVariable { vr: r, ty: VarType::String }),
            None => Ok(Outcome::Ok),
        }
    }

    /// Drop every cached output (the state or the inputs changed).
    pub(super) fn invalidate_outputs(&mut self) {
        self.cache = OutputCache::default();
    }
}
