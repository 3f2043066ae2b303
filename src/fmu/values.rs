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
use crate::analysis::OutputAnalysis;
use crate::model::branches::Instability;
use crate::model::Loads;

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
                    // checked at initialisation (src/fmu/validation.rs).
                    if self.parameters_final() {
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
            RealOutput::TipError => self.error_estimate().map(|(e, o)| (length * e.tip, o)),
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
        let sim = self.sim.as_mut().ok_or(FmuError::Unsupported("no simulation"))?;
        let t = sim.tip().map_err(|e| FmuError::BadArgument(format!("tip of the current state: {e}")))?;
        self.cache.tip = Some(t);
        Ok(t)
    }

    fn shape(&mut self) -> Result<([f64; SHAPE_POINTS], [f64; SHAPE_POINTS]), FmuError> {
        if let Some(s) = self.cache.shape {
            return Ok(s);
        }
        let sim = self.sim.as_mut().ok_or(FmuError::Unsupported("no simulation"))?;
        let sampler = self.sampler.as_ref().ok_or(FmuError::Unsupported("no shape sampler before initialisation"))?;
        let (mut xs, mut ys) = ([0.0; SHAPE_POINTS], [0.0; SHAPE_POINTS]);
        sim.shape(sampler, &mut xs, &mut ys).map_err(|e| FmuError::BadArgument(format!("shape of the current state: {e}")))?;
        self.cache.shape = Some((xs, ys));
        Ok((xs, ys))
    }

    /// The Integer outputs of the branch rule: `instability` (with critical_velocity) and
    /// `stable_equilibria` (the branch search at the current inputs). On failure the last
    /// value with fmi2Warning and a logged reason.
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
                Ok((self.analysis_last.instability, outcome))
            }
            IntegerOutput::StableEquilibria => {
                let loads = self.output_analysis()?;
                let result = self.trackers().stable_equilibria(&loads);
                self.log_analysis_notes();
                match result {
                    Ok(k) => {
                        self.analysis_last.stable_equilibria = k;
                        Ok((k, Outcome::Ok))
                    }
                    Err(e) => {
                        let last = self.analysis_last.stable_equilibria;
                        self.warn(&format!(
                            "branch search at v = {}, P = {}, alpha = {} failed ({e}); stable_equilibria keeps its last value {last}",
                            loads.v, loads.p, loads.alpha
                        ));
                        Ok((last, Outcome::Warning))
                    }
                }
            }
        }
    }

    /// The trackers of the analysis outputs (built on first use) and the steady loads the pipe
    /// feels now, with the inputs handed to the simulation first (as a step would).
    fn output_analysis(&mut self) -> Result<Loads, FmuError> {
        self.push_inputs().map_err(|e| FmuError::BadArgument(format!("current inputs: {e}")))?;
        let sim = self.sim.as_ref().ok_or(FmuError::Unsupported("no simulation"))?;
        let loads = sim.effective_loads().held();
        if self.analysis.is_none() {
            self.analysis = Some(OutputAnalysis::new(sim.config()).map_err(|e| FmuError::BadArgument(format!("analysis: {e}")))?);
        }
        Ok(loads)
    }

    /// The trackers, after [`Instance::output_analysis`] built them.
    fn trackers(&mut self) -> &mut OutputAnalysis {
        self.analysis.as_mut().expect("built by output_analysis")
    }

    /// Log (logSolver) why trackers fell back to the full search since the last call.
    fn log_analysis_notes(&mut self) {
        let notes = self.analysis.as_mut().map(|a| a.take_notes()).unwrap_or_default();
        for note in notes {
            self.log(Level::Ok, Category::Solver, || note);
        }
    }

    /// critical_velocity and stability_margin for the current inputs. If the analysis fails
    /// (no static equilibrium found, say), the last values computed are returned with
    /// fmi2Warning and a logged reason; outputs are never NaN.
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
            match analysis.critical(&loads).and_then(|c| Ok((c, analysis.equilibrium(&loads)?))) {
                Ok((c, eq)) => {
                    let finite = |x: f64, last: f64| if x.is_finite() { x } else { last };
                    let last = &mut self.analysis_last;
                    last.critical_velocity = finite(c.critical_velocity, last.critical_velocity);
                    last.stability_margin = finite(eq.margin, last.stability_margin);
                    last.instability = c.instability;
                }
                Err(e) => {
                    failure = Some(e);
                    outcome = Outcome::Warning;
                }
            }
        }
        self.log_analysis_notes();
        let last = self.analysis_last;
        let a = (last.critical_velocity, last.stability_margin, outcome);
        if let Some(e) = failure {
            self.analysis_failed_for = Some(key);
            self.warn(&format!(
                "stability analysis at v = {}, P = {}, alpha = {} failed ({e}); critical_velocity and stability_margin keep their last values",
                loads.v, loads.p, loads.alpha
            ));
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
        let result = if self.analysis_failed_for == Some(loads) {
            Err("the stability analysis failed (see the warning above)".to_string())
        } else {
            self.trackers().critical_velocity_sensitivity(&held).map_err(|e| e.to_string())
        };
        let where_ = format!("P = {}, alpha = {}", held.p, held.alpha);
        let value = match result {
            Ok(c) if c.kind == Instability::None || c.at_rest => {
                if first {
                    let why = if c.at_rest {
                        "no stable equilibrium is left at rest (critical_velocity = 0)"
                    } else {
                        "the pipe is stable up to v = 30 (critical_velocity = 30)"
                    };
                    self.log(Level::Ok, Category::Solver, || format!("at {where_} {why}: dvcr_dBa and dvcr_dalpha are 0"));
                }
                (0.0, 0.0, analysis)
            }
            Ok(c) => {
                let kinked = |k: usize| c.kink[k].then_some(c.derivatives[k]);
                for (name, one_sided) in [("Ba", kinked(0)), ("alpha", kinked(1))] {
                    if let (Some(d), true) = (one_sided, first) {
                        self.log(Level::Ok, Category::Solver, || {
                            format!(
                                "at {where_} critical_velocity has a kink in {name}: the field is mirror-symmetric and the path took the buckling_side branch, the mirror image takes over on the other side; one-sided derivatives +-{d:e} (per unit of P or rad), dvcr_d{name} is their mean 0"
                            )
                        });
                    }
                }
                let value = |k: usize| if c.kink[k] { 0.0 } else { c.derivatives[k] };
                (value(0), value(1), analysis)
            }
            Err(e) => {
                if first {
                    self.warn(&format!("dvcr_dBa and dvcr_dalpha at {where_} are 0: {e}"));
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
    /// on the field only, that of the tip on the loads; if the estimate fails, zeros with
    /// fmi2Warning and a logged reason.
    fn error_estimate(&mut self) -> Result<(ErrorEstimate, Outcome), FmuError> {
        let loads = self.output_analysis()?;
        if let Some((key, e, o)) = self.error_cache {
            if key == loads {
                return Ok((e, o));
            }
        }
        let analysis = self.trackers();
        let estimate = analysis
            .critical_velocity_error(&loads)
            .and_then(|critical_velocity| Ok(ErrorEstimate { critical_velocity, tip: analysis.tip_error(&loads)? }));
        self.log_analysis_notes();
        let (e, o) = match estimate {
            Ok(e) => (e, Outcome::Ok),
            Err(err) => {
                self.warn(&format!(
                    "error estimate at v = {}, P = {}, alpha = {} failed ({err}); critical_velocity_error and tip_error are 0",
                    loads.v, loads.p, loads.alpha
                ));
                (ErrorEstimate { critical_velocity: 0.0, tip: 0.0 }, Outcome::Warning)
            }
        };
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
