//! Co-simulation: input derivatives, the communication step, the validity of the reduced rungs
//! along it, and the status queries.

use super::calls::Call;
use super::data::Phase;
use super::error::{FmuError, FmuResult, Outcome};
use super::instance::Instance;
use super::physical::{magpipe_only, PhysicalReal};
use super::validation::loads_of;
use super::variables::{PhysicalInput, RealInput, RealVariable, VarType};
use crate::model::Loads;
use crate::simulation::{QuasistaticNote, Reduction, SimError};

impl Instance {
    /// fmi2SetRealInputDerivatives: first derivatives (per second) of the inputs over the next
    /// step: v, Ba and alpha ramp inside it (v's rate also enters the force, its dv/dtau term);
    /// the warm integrator goes on from the communication point (`Simulation::set_field_rate`).
    pub fn set_real_input_derivatives(&mut self, vrs: &[u32], orders: &[i32], values: &[f64]) -> FmuResult {
        self.begin(Call::SetRealInputDerivatives)?;
        let (mut rates, mut physical) = (self.rates, self.physical);
        for ((&r, &order), &x) in vrs.iter().zip(orders).zip(values) {
            // MagPipePhysical: dU/dt for its flow speed, which it maps below; v it has not.
            if let Some(side) = physical.as_mut() {
                match PhysicalReal::from_vr(r) {
                    Some(PhysicalReal::Input(PhysicalInput::U)) => {
                        check_rate(order, "U", x)?;
                        side.du_dt = x;
                        continue;
                    }
                    Some(other) => {
                        return Err(FmuError::NotSettable { name: other.name(), why: "with fmi2SetRealInputDerivatives (not an input)" })
                    }
                    None if magpipe_only(r) => return Err(FmuError::UnknownVariable { vr: r, ty: VarType::Real }),
                    None => {}
                }
            }
            let var = match RealVariable::from_vr(r) {
                Some(RealVariable::Input(var)) => var,
                Some(other) => {
                    return Err(FmuError::NotSettable { name: other.name(), why: "with fmi2SetRealInputDerivatives (not an input)" })
                }
                None => return Err(FmuError::UnknownVariable { vr: r, ty: VarType::Real }),
            };
            check_rate(order, var.name(), x)?;
            match var {
                RealInput::V => rates.dv_dt = x,
                RealInput::Ba => rates.dba_dt = x,
                RealInput::Alpha => rates.dalpha_dt = x,
            }
        }
        if let Some(side) = &physical {
            // The pipe's U per unit of v; while the parameters may still change, a pipe that does
            // not map yet is no error here (the first call that needs it says why).
            match super::physical::map(side, &self.params, &self.inputs, &rates) {
                Ok(m) => rates = m.rates,
                Err(e) if self.phase != Phase::Instantiated && self.phase != Phase::InitializationMode => return Err(e),
                Err(_) => {}
            }
        }
        // Until the parameters are final, the ramps they give are checked at initialisation
        // (with the inputs, src/fmu/validation.rs); after it, when they are set.
        if self.parameters_final() {
            loads_of(&self.inputs, &rates, &self.params).validate().map_err(|e| FmuError::bad("input derivative", rates.dv_dt, e))?;
        }
        if !self.parameters_final() && rates != self.rates {
            self.sim_dirty = true;
        }
        (self.rates, self.physical) = (rates, physical);
        Ok(Outcome::Ok)
    }

    /// fmi2DoStep: advance by `h` seconds (Δtau = h / T0) from `current` (which must match the
    /// FMU time up to rounding).
    pub fn do_step(&mut self, current: f64, h: f64) -> FmuResult {
        self.begin(Call::DoStep)?;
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
        // MagPipePhysical: U per unit of v, for U at the end of a ramp.
        let u_per_v = self.flow_speed_per_v()?;
        // The inputs this step starts from, against the validated ranges (src/fmu/plausibility.rs).
        let inputs_outcome = self.check_inputs_in_use();
        let result = self
            .push_inputs()
            .and_then(|()| self.sim.as_mut().ok_or_else(|| SimError::InvalidState("no simulation".into()))?.advance(dtau));
        match result {
            Ok(stats) => {
                self.time = current + h;
                self.last_successful_time = self.time;
                if let Some(sim) = &self.sim {
                    // v, Ba and alpha moved along their ramps; the derivatives were for this step only.
                    let l = sim.state().loads;
                    self.inputs.v = l.v;
                    if self.rates.dba_dt != 0.0 {
                        self.inputs.ba = l.p / self.params.p_per_ba;
                    }
                    self.inputs.alpha = l.alpha;
                }
                if let Some(mut side) = self.physical {
                    // MagPipePhysical's U where its ramp ended (v in m/s).
                    if side.du_dt != 0.0 {
                        side.u = self.inputs.v * u_per_v;
                    }
                    side.du_dt = 0.0;
                    self.physical = Some(side);
                }
                self.rates = Default::default();
                self.invalidate_outputs();
                self.log_switches(current);
                let outcome = self.check_quasistatic_validity().worst(inputs_outcome);
                self.log(super::logging::Level::Ok, super::logging::Category::Solver, || {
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
                self.invalidate_outputs();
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
        let units = self.units();
        let Some(sim) = self.sim.as_mut() else { return Outcome::Ok };
        let rung = match sim.config().reduction {
            Reduction::Quasistatic => "the quasistatic equilibrium",
            Reduction::Linear => "the linear model's reference equilibrium",
            // Auto checks its rungs itself (src/simulation/ladder.rs) and logs its switches.
            Reduction::Full | Reduction::Auto => return Outcome::Ok,
        };
        let advice = match sim.config().reduction {
            Reduction::Linear => "the linear model (model = 2) is linearised about the unstable one",
            _ => "the quasistatic state is the unstable equilibrium and the quasistatic model (model = 3) is not valid here",
        };
        match sim.take_quasistatic_note() {
            Some(QuasistaticNote::Jump { loads, eta1_before, eta1 }) => {
                self.warned.rung = false;
                self.warn(&format!(
                        "t = {} s: {rung} lost its branch (a fold or branch point) before {}; the pipe snapped from eta1 = {eta1_before:.6} to the stable equilibrium the dynamics settle on, eta1 = {eta1:.6}",
                        self.time, units.of(&loads)
                    ));
                Outcome::Ok
            }
            Some(QuasistaticNote::Unstable { loads }) => self.warn_rung_once(format!(
                "t = {} s: no stable static equilibrium at {} (the dynamics do not come to rest): {advice}; use model = 0",
                self.time,
                units.of(&loads)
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
                        "t = {} s: {rung} at {} is unstable by flutter (largest real part {:.3e} per tau > 0): {advice}; use model = 0",
                        self.time,
                        units.of(&l),
                        m
                    )),
                    Ok(_) => {
                        self.warned.rung = false;
                        Outcome::Ok
                    }
                    Err(e) => {
                        self.warn(&format!("t = {} s: stability of {rung} unknown: {}", self.time, units.stability_error(&e)));
                        Outcome::Ok
                    }
                }
            }
        }
    }

    /// model = auto: each switch of rungs in the step from `current`, with its reason
    /// (logModelSwitch).
    fn log_switches(&mut self, current: f64) {
        let Some(sim) = self.sim.as_mut() else { return };
        let switches = sim.take_switches();
        if switches.is_empty() {
            return;
        }
        let tolerance = sim.config().model_tolerance;
        for s in switches {
            self.log(super::logging::Level::Ok, super::logging::Category::ModelSwitch, || {
                format!(
                    "t = {current} s (tau = {:.6}): model auto switches from {} to {}: {}",
                    s.tau,
                    rung_name(s.from),
                    rung_name(s.to),
                    s.reason.describe(tolerance)
                )
            });
        }
    }

    /// Log `message` as a warning and return fmi2Warning, once per excursion of the reduced
    /// rung into an unstable equilibrium.
    fn warn_rung_once(&mut self, message: String) -> Outcome {
        if self.warned.rung {
            return Outcome::Ok;
        }
        self.warned.rung = true;
        self.warn(&message);
        Outcome::Warning
    }

    /// fmi2GetRealStatus(fmi2LastSuccessfulTime).
    pub fn last_successful_time(&self) -> Result<f64, FmuError> {
        self.begin(Call::GetStatus)?;
        Ok(self.last_successful_time)
    }

    /// fmi2GetBooleanStatus(fmi2Terminated).
    pub fn terminated_status(&self) -> Result<bool, FmuError> {
        self.begin(Call::GetStatus)?;
        Ok(self.terminated)
    }

    /// For status requests this FMU does not answer (fmi2Discard, no state change).
    pub fn no_status(&self, what: &str) -> FmuResult {
        self.begin(Call::GetStatus)?;
        self.log(super::logging::Level::Discard, super::logging::Category::All, || {
            format!("{what}: not provided (MagPipe steps synchronously)")
        });
        Ok(Outcome::Discard)
    }
}

/// The name of a rung in the model enumeration.
fn rung_name(r: Reduction) -> &'static str {
    match r {
        Reduction::Full => "exact",
        Reduction::Linear => "linear",
        Reduction::Quasistatic => "quasistatic",
        Reduction::Auto => "auto",
    }
}

/// A first derivative (per second) of an input: order 1, finite.
fn check_rate(order: i32, name: &'static str, x: f64) -> Result<(), FmuError> {
    if order != 1 {
        return Err(FmuError::bad("order", order, "only first derivatives are used (order 1)"));
    }
    if !x.is_finite() {
        return Err(FmuError::bad(name, x, "the derivative must be finite"));
    }
    Ok(())
}
