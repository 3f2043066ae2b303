//! FMU states of an instance: taking, restoring, freeing, serialising and reading them back
//! (the byte format is src/fmu/state.rs). A state is checked in full before it is stored, so a
//! restore can only fail on a configuration the core refuses, and then changes nothing.

use super::calls::Call;
use super::config::config_of;
use super::data::{Interface, Phase};
use super::error::{FmuError, FmuResult, Outcome};
use super::instance::{Instance, OutputCache};
use super::physical::check_physical;
use super::state::{self, Snapshot, StateError};
use super::validation::check_all;
use super::variables::SHAPE_POINTS;
use crate::model::kinematics::ShapeSampler;
use crate::simulation::{SimError, Simulation};

impl Instance {
    fn snapshot(&self) -> Snapshot {
        Snapshot {
            phase: self.phase,
            params: self.params,
            inputs: self.inputs,
            rates: self.rates,
            experiment: self.experiment,
            time: self.time,
            last_successful_time: self.last_successful_time,
            terminated: self.terminated,
            sim: if self.phase.initialised() { self.sim.as_ref().map(|s| s.state().clone()) } else { None },
            physical: self.physical,
        }
    }

    /// Take an FMU state: a new one (handle None) or an update of an existing one.
    pub fn get_state(&mut self, handle: Option<u64>) -> Result<u64, FmuError> {
        self.begin(Call::GetFMUstate)?;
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

    /// Restore an FMU state (allowed in every phase: it is also the way back from an error).
    pub fn set_state(&mut self, id: u64) -> FmuResult {
        let snap = self.stored(id)?.clone();
        self.restore(snap)?;
        Ok(Outcome::Ok)
    }

    /// Free an FMU state.
    pub fn free_state(&mut self, id: u64) -> FmuResult {
        self.states
            .remove(&id)
            .ok_or_else(|| FmuError::BadArgument(format!("FMU state {id:#x} was not created by this instance or was already freed")))?;
        Ok(Outcome::Ok)
    }

    /// The serialised bytes of an FMU state.
    pub fn serialize_state(&self, id: u64) -> Result<Vec<u8>, FmuError> {
        Ok(state::encode(self.stored(id)?)?)
    }

    /// Read a serialised state back: the buffer is checked (header, length, checksum, GUID,
    /// every value) before a state is created.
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
        if s.physical.is_some() != self.physical.is_some() {
            let (state, this) = if s.physical.is_some() { ("MagPipePhysical", "MagPipe") } else { ("MagPipe", "MagPipePhysical") };
            return Err(bad(format!("a state of {state} cannot be set in an instance of {this}")));
        }
        // MagPipePhysical's pipe and U first: its refusals name U and Ba.
        if let Some(side) = &s.physical {
            check_physical(side, s).map_err(|e| bad(e.to_string()))?;
        }
        check_all(&s.params, &s.inputs, &s.rates).map_err(|e| bad(e.to_string()))?;
        if !(s.time.is_finite() && s.last_successful_time.is_finite() && s.experiment.start_time.is_finite()) {
            return Err(bad("non-finite time".into()));
        }
        let me_phase = matches!(s.phase, Phase::EventMode | Phase::ContinuousTimeMode);
        let cs_phase = matches!(s.phase, Phase::StepComplete | Phase::StepFailed);
        if (me_phase && self.interface != Interface::ModelExchange) || (cs_phase && self.interface != Interface::CoSimulation) {
            return Err(bad(format!(
                "a state in phase {:?} belongs to the other interface than this {:?} instance",
                s.phase, self.interface
            )));
        }
        if s.phase.initialised() != s.sim.is_some() {
            return Err(bad(format!("phase {:?} and simulation state disagree", s.phase)));
        }
        if let Some(sim) = &s.sim {
            // The checks of `Simulation::restore`, made here so that reading a buffer back
            // refuses it instead of a later restore.
            // With target_accuracy the state's N is the one chosen at initialisation.
            let modes = if s.params.target_accuracy > 0.0 { sim.y.len() / 2 } else { usize::try_from(s.params.modes).unwrap_or(0) };
            if !(1..=crate::accuracy::MAX_CHOSEN_MODES.max(crate::fmu::variables::ME_MODES)).contains(&modes)
                && s.params.target_accuracy > 0.0
            {
                return Err(bad(format!("{modes} modes in a state of target_accuracy {}", s.params.target_accuracy)));
            }
            sim.validate(modes).map_err(|e| match e {
                SimError::InvalidState(why) => bad(why),
                e => bad(e.to_string()),
            })?;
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
                let mut config = config_of(&snap.params, &snap.experiment)?;
                if snap.params.target_accuracy > 0.0 {
                    config.disc = crate::model::Discretisation::for_modes(state.y.len() / 2);
                }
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
        self.physical = snap.physical;
        self.phase = snap.phase;
        self.params = snap.params;
        self.inputs = snap.inputs;
        self.rates = snap.rates;
        self.experiment = snap.experiment;
        self.time = snap.time;
        self.last_successful_time = snap.last_successful_time;
        self.terminated = snap.terminated;
        if !self.phase.initialised() {
            // The pipe may have changed since the groups were last mapped (src/fmu/physical.rs).
            self.sync_physical();
        }
        self.cache = OutputCache::default();
        self.derivatives = None;
        // The trackers are derived data: a restored state starts them afresh.
        self.analysis = None;
        self.error_cache = None;
        self.analysis_failed_for = None;
        self.sensitivity_noted_for = None;
        Ok(())
    }
}
