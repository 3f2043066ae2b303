//! Model Exchange: the master integrates the continuous states x = (q, p) of the core
//! (p = dq/dtau) in the FMU's time t = T0 tau, so dx/dt = [`Simulation::derivatives`] / T0.
//! The model has no events: no event indicators, no time events, and the discrete-state update
//! has nothing to do. Directional derivatives (both interfaces) come from
//! [`Simulation::jacobian`] and the model's output Jacobian.

use super::calls::Call;
use super::data::Phase;
use super::error::{FmuError, FmuResult, Outcome};
use super::instance::Instance;
use super::physical::PhysicalReal;
use super::variables::{PhysicalInput, RealInput, RealOutput, RealVariable, ME_MODES};
use crate::model::Loads;
use crate::simulation::Simulation;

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
    /// zeta1, eta1, theta1 (0..3) times 1, or tip_x, tip_y (rows 0, 1) times L.
    Tip { row: usize, scale_by_length: bool },
}

impl Instance {
    /// The simulation for reading the state (built provisionally in initialisation mode).
    fn state_sim(&mut self) -> Result<&mut Simulation, FmuError> {
        self.initialised_sim("states exist from fmi2EnterInitializationMode on")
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

    /// Enter event mode (nothing happens at an event of this model).
    pub fn enter_event_mode(&mut self) -> FmuResult {
        self.begin(Call::EnterEventMode)?;
        self.phase = Phase::EventMode;
        Ok(Outcome::Ok)
    }

    /// The discrete-state update: no discrete states, no next time event.
    pub fn new_discrete_states(&mut self) -> FmuResult {
        self.begin(Call::NewDiscreteStates)?;
        Ok(Outcome::Ok)
    }

    /// Enter continuous-time mode.
    pub fn enter_continuous_time_mode(&mut self) -> FmuResult {
        self.begin(Call::EnterContinuousTimeMode)?;
        self.phase = Phase::ContinuousTimeMode;
        Ok(Outcome::Ok)
    }

    /// A completed integrator step: never asks for an event or to terminate; fmi2Warning where
    /// the step's inputs left the validated ranges (src/fmu/plausibility.rs, once per excursion).
    pub fn completed_integrator_step(&mut self) -> FmuResult {
        self.begin(Call::CompletedIntegratorStep)?;
        self.last_successful_time = self.time;
        Ok(self.check_inputs_in_use())
    }

    /// Set the time (s). The model is autonomous: time only labels the state.
    pub fn set_time(&mut self, t: f64) -> FmuResult {
        self.begin(Call::SetTime)?;
        if !t.is_finite() {
            return Err(FmuError::bad("time", t, "must be finite"));
        }
        self.time = t;
        Ok(Outcome::Ok)
    }

    /// Set the continuous states x = (q, p); all or nothing.
    pub fn set_continuous_states(&mut self, x: &[f64]) -> FmuResult {
        self.begin(Call::SetContinuousStates)?;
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

    /// The continuous states.
    pub fn get_continuous_states(&mut self, out: &mut [f64]) -> FmuResult {
        self.begin(Call::GetContinuousStates)?;
        let y = self.state_sim()?.state().y.clone();
        self.check_len("fmi2GetContinuousStates", out.len())?;
        out.copy_from_slice(&y);
        Ok(Outcome::Ok)
    }

    /// Nominals of the states: q and p are O(1) (angles in radians, per tau).
    pub fn get_nominals(&mut self, out: &mut [f64]) -> FmuResult {
        self.begin(Call::GetNominalsOfContinuousStates)?;
        self.check_len("fmi2GetNominalsOfContinuousStates", out.len())?;
        out.iter_mut().for_each(|x| *x = 1.0);
        Ok(Outcome::Ok)
    }

    /// Event indicators: the model has none.
    pub fn get_event_indicators(&mut self, n: usize) -> FmuResult {
        self.begin(Call::GetEventIndicators)?;
        if n != 0 {
            return Err(FmuError::BadArgument(format!("{n} event indicators requested; numberOfEventIndicators = 0")));
        }
        Ok(Outcome::Ok)
    }

    /// The state derivatives dx/dt = (p, a) / T0.
    pub fn get_derivatives(&mut self, out: &mut [f64]) -> FmuResult {
        self.begin(Call::GetDerivatives)?;
        self.check_len("fmi2GetDerivatives", out.len())?;
        let d = self.derivative_vector()?;
        out.copy_from_slice(d);
        Ok(Outcome::Ok)
    }

    /// x[k] by value reference.
    pub(super) fn state_value(&mut self, k: usize) -> Result<f64, FmuError> {
        let sim = self.state_sim()?;
        sim.state().y.get(k).copied().ok_or_else(|| FmuError::BadArgument(format!("state {k} of N = {} modes", sim.modes())))
    }

    /// dx[k]/dt by value reference.
    pub(super) fn derivative_value(&mut self, k: usize) -> Result<f64, FmuError> {
        self.state_sim()?;
        if self.n_states() != 2 * ME_MODES {
            return Err(FmuError::BadArgument(format!(
                "derivatives of this build's N = {ME_MODES} modes, but the instance has N = {}",
                self.params.modes
            )));
        }
        Ok(self.derivative_vector()?[k])
    }

    /// The loads the right-hand side sees, after handing the inputs over.
    fn rhs_loads(&mut self) -> Result<Loads, FmuError> {
        self.state_sim()?;
        let units = self.units();
        self.push_inputs().map_err(|e| FmuError::BadArgument(format!("current inputs: {}", units.sim_error(&e))))?;
        let sim = self.sim.as_ref().ok_or(FmuError::Unsupported("no simulation"))?;
        Ok(Loads { v_rate: 0.0, ..sim.effective_loads() })
    }

    fn derivative_vector(&mut self) -> Result<&[f64], FmuError> {
        let loads = self.rhs_loads()?;
        if !self.derivatives.as_ref().is_some_and(|(l, _)| *l == loads) {
            let (t0, time, units) = (self.params.t0, self.time, self.units());
            let sim = self.sim.as_mut().ok_or(FmuError::Unsupported("no simulation"))?;
            let mut d = vec![0.0; 2 * sim.modes()];
            sim.derivatives(&mut d).map_err(|e| FmuError::BadArgument(format!("derivatives at t = {time} s: {}", units.sim_error(&e))))?;
            d.iter_mut().for_each(|x| *x /= t0);
            self.derivatives = Some((loads, d));
        }
        Ok(&self.derivatives.as_ref().expect("filled above").1)
    }

    fn seed(&self, r: u32) -> Result<Seed, FmuError> {
        let n2 = self.n_states();
        // MagPipePhysical's flow input is U (its column is scaled by dv/dU), v it has not.
        let physical = self.physical.is_some();
        match RealVariable::from_vr(r) {
            _ if physical && PhysicalReal::from_vr(r) == Some(PhysicalReal::Input(PhysicalInput::U)) => Ok(Seed::Input(0)),
            Some(RealVariable::Input(RealInput::V)) if !physical => Ok(Seed::Input(0)),
            Some(RealVariable::Input(RealInput::Ba)) => Ok(Seed::Input(1)),
            Some(RealVariable::Input(RealInput::Alpha)) => Ok(Seed::Input(2)),
            Some(RealVariable::State(k)) if k < n2 => Ok(Seed::State(k)),
            _ => Err(FmuError::BadArgument(format!(
                "value reference {r}: directional derivatives are taken with respect to the states q, p and the inputs {}, Ba, alpha",
                if physical { "U" } else { "v" }
            ))),
        }
    }

    fn unknown(&self, r: u32) -> Result<Unknown, FmuError> {
        let n2 = self.n_states();
        let tip = |row, scale_by_length| Ok(Unknown::Tip { row, scale_by_length });
        match RealVariable::from_vr(r) {
            Some(RealVariable::Output(RealOutput::Zeta1)) => tip(0, false),
            Some(RealVariable::Output(RealOutput::Eta1)) => tip(1, false),
            Some(RealVariable::Output(RealOutput::Theta1)) => tip(2, false),
            Some(RealVariable::Output(RealOutput::TipX)) => tip(0, true),
            Some(RealVariable::Output(RealOutput::TipY)) => tip(1, true),
            Some(RealVariable::Derivative(k)) if k < n2 => Ok(Unknown::Derivative(k)),
            _ => Err(FmuError::BadArgument(format!(
                "value reference {r}: directional derivatives are provided for der(q), der(p) and the tip outputs zeta1, eta1, theta1, tip_x, tip_y"
            ))),
        }
    }

    /// `dvUnknown = J dvKnown` with J the exact Jacobian of the derivatives with respect to
    /// states and inputs and of the tip outputs with respect to the states (analytic).
    pub fn directional_derivative(&mut self, unknowns: &[u32], knowns: &[u32], dv: &[f64], out: &mut [f64]) -> FmuResult {
        let j = self.derivative_block(unknowns, knowns, dv)?;
        out.iter_mut().zip(j.rows(0, unknowns.len()).row_iter()).for_each(|(o, row)| *o = row.iter().zip(dv).map(|(a, b)| a * b).sum());
        Ok(Outcome::Ok)
    }

    /// `sensitivity = J^T seed` (FMI 3.0's adjoint derivatives), with J as in
    /// [`Instance::directional_derivative`]; `seed` has one value per unknown.
    pub fn adjoint_derivative(&mut self, unknowns: &[u32], knowns: &[u32], seed: &[f64], out: &mut [f64]) -> FmuResult {
        let j = self.derivative_block(unknowns, knowns, seed)?;
        out.iter_mut().zip(j.column_iter()).for_each(|(o, col)| *o = col.iter().zip(seed).map(|(a, b)| a * b).sum());
        Ok(Outcome::Ok)
    }

    /// The block of J with the rows of `unknowns` and the columns of `knowns`.
    fn derivative_block(&mut self, unknowns: &[u32], knowns: &[u32], seed: &[f64]) -> Result<nalgebra::DMatrix<f64>, FmuError> {
        self.begin(Call::GetDirectionalDerivative)?;
        self.state_sim()?;
        let seeds = knowns.iter().map(|&r| self.seed(r)).collect::<Result<Vec<_>, _>>()?;
        let rows = unknowns.iter().map(|&r| self.unknown(r)).collect::<Result<Vec<_>, _>>()?;
        if let Some(x) = seed.iter().find(|x| !x.is_finite()) {
            return Err(FmuError::bad("seed", x, "must be finite"));
        }
        let n = self.n_states() / 2;
        let jf = if rows.iter().any(|u| matches!(u, Unknown::Derivative(_))) { Some(self.derivative_jacobian()?) } else { None };
        let jy = if rows.iter().any(|u| matches!(u, Unknown::Tip { .. })) {
            let units = self.units();
            let sim = self.sim.as_mut().ok_or(FmuError::Unsupported("no simulation"))?;
            let q = sim.q().to_vec();
            Some(
                sim.model()
                    .output_jacobian(&q)
                    .map_err(|e| FmuError::BadArgument(format!("output Jacobian: {}", units.model_error(&e))))?
                    .0,
            )
        } else {
            None
        };
        let length = self.params.length;
        Ok(nalgebra::DMatrix::from_fn(rows.len(), seeds.len(), |r, c| {
            let col = match seeds[c] {
                Seed::State(j) => j,
                Seed::Input(k) => 2 * n + k,
            };
            match (rows[r], seeds[c], &jf, &jy) {
                (Unknown::Derivative(i), _, Some(j), _) => j[(i, col)],
                (Unknown::Tip { row, scale_by_length }, Seed::State(j), _, Some(c)) if j < n => {
                    c[(row, j)] * if scale_by_length { length } else { 1.0 }
                }
                _ => 0.0,
            }
        }))
    }

    /// d(dx/dt)/d(x, v, Ba, alpha): 2N x (2N + 3), per second ([`Simulation::jacobian`] with
    /// dP/dBa = P_per_Ba and dtau/dt = 1/T0); MagPipePhysical's is d/dU = (dv/dU) d/dv in place of d/dv.
    fn derivative_jacobian(&mut self) -> Result<nalgebra::DMatrix<f64>, FmuError> {
        self.rhs_loads()?;
        let v_per_flow = 1.0 / self.flow_speed_per_v()?;
        let (t0, p_per_ba, time, units) = (self.params.t0, self.params.p_per_ba, self.time, self.units());
        let sim = self.sim.as_mut().ok_or(FmuError::Unsupported("no simulation"))?;
        let n = sim.modes();
        let mut j = sim.jacobian().map_err(|e| FmuError::BadArgument(format!("Jacobian at t = {time} s: {}", units.sim_error(&e))))?;
        j.column_mut(2 * n + 1).scale_mut(p_per_ba);
        j.column_mut(2 * n).scale_mut(v_per_flow);
        Ok(j / t0)
    }
}
