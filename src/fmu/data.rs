//! The plain data of an instance: its phase, interface, the rates of its inputs and the
//! experiment (the parameters and inputs themselves are generated from the variable list:
//! [`Parameters`], [`Inputs`]). Everything here is serialised into FMU states.

use serde::{Deserialize, Serialize};

pub use super::variables::list::Variant;
pub use super::variables::{Inputs, Parameters};

/// The states of the FMI state machine an instance can be in (FMI 2.0.4, sections 3.2.3 and
/// 4.2.4; FMI 3.0 has the same ones under other names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// After instantiation or reset: parameters and inputs can be set.
    Instantiated,
    /// Between entering and exiting initialisation mode.
    InitializationMode,
    /// Co-simulation: ready for the next step.
    StepComplete,
    /// A step could not be completed (it returned Discard); the FMU asks to terminate.
    StepFailed,
    /// After terminate.
    Terminated,
    /// Model Exchange: after initialisation or entering event mode (the model has no events:
    /// the discrete-state update reports nothing to do).
    EventMode,
    /// Model Exchange: the master integrates the states.
    ContinuousTimeMode,
    /// A call returned Error: only reset, setting an FMU state, freeing and diagnostic reads
    /// are accepted.
    Error,
}

impl Phase {
    /// Phases in which a simulation state exists.
    pub fn initialised(self) -> bool {
        matches!(self, Phase::StepComplete | Phase::StepFailed | Phase::Terminated | Phase::EventMode | Phase::ContinuousTimeMode)
    }
}

/// The interface an instance was created for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Interface {
    ModelExchange,
    CoSimulation,
}

/// The time derivatives (per second) of the inputs over the next step, as the master gave them.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct InputRates {
    pub dv_dt: f64,
    pub dba_dt: f64,
    pub dalpha_dt: f64,
}

/// What the experiment set-up said.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Experiment {
    pub start_time: f64,
    pub stop_time: Option<f64>,
    pub tolerance: Option<f64>,
}
