//! The call-sequence rules in one table: for every function of the instance, the interface it
//! belongs to and the phases in which it may be called (after the pattern of the Reference
//! FMUs' `BEGIN_FUNCTION` masks). [`super::Instance::begin`] checks them before anything else.

use super::data::{Interface, Phase};
use Phase::*;

/// A function of the FMI interfaces: its `Debug` name is the function's name without the
/// `fmi2`/`fmi3` prefix.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Call {
    SetupExperiment,
    EnterInitializationMode,
    ExitInitializationMode,
    Terminate,
    SetReal,
    SetInteger,
    SetBoolean,
    SetString,
    SetRealInputDerivatives,
    DoStep,
    GetStatus,
    GetFMUstate,
    GetDirectionalDerivative,
    EnterEventMode,
    NewDiscreteStates,
    EnterContinuousTimeMode,
    CompletedIntegratorStep,
    SetTime,
    SetContinuousStates,
    GetContinuousStates,
    GetNominalsOfContinuousStates,
    GetEventIndicators,
    GetDerivatives,
}

/// Where a call is allowed.
#[derive(Debug, Clone, Copy)]
pub struct Rule {
    /// The interface the call belongs to (None: both).
    pub interface: Option<Interface>,
    /// The phases in which it may be called.
    pub phases: &'static [Phase],
    /// What the refusal's message says.
    pub hint: &'static str,
}

const SETTABLE: &[Phase] = &[Instantiated, InitializationMode, StepComplete, EventMode, ContinuousTimeMode];
const BEFORE_INIT_END: &[Phase] = &[Instantiated, InitializationMode];
const AFTER_INIT: &[Phase] = &[StepComplete, StepFailed, Terminated];
const ME_READS: &[Phase] = &[InitializationMode, EventMode, ContinuousTimeMode, Terminated];
const CS: Option<Interface> = Some(Interface::CoSimulation);
const ME: Option<Interface> = Some(Interface::ModelExchange);

impl Call {
    /// The rule of the call: the one table of the state machine.
    pub const fn rule(self) -> Rule {
        let (interface, phases, hint): (Option<Interface>, &'static [Phase], &'static str) = match self {
            Call::SetupExperiment => {
                (None, &[Instantiated], "fmi2SetupExperiment must come after fmi2Instantiate and before fmi2EnterInitializationMode")
            }
            Call::EnterInitializationMode => {
                (None, &[Instantiated], "fmi2EnterInitializationMode must follow fmi2Instantiate (and fmi2SetupExperiment)")
            }
            Call::ExitInitializationMode => {
                (None, &[InitializationMode], "fmi2ExitInitializationMode must follow fmi2EnterInitializationMode")
            }
            Call::Terminate => {
                (None, &[StepComplete, StepFailed, EventMode, ContinuousTimeMode], "fmi2Terminate ends a simulation after initialisation")
            }
            Call::SetReal => (
                None,
                SETTABLE,
                "values can be set from fmi2Instantiate until fmi2Terminate (parameters only before fmi2ExitInitializationMode)",
            ),
            Call::SetInteger | Call::SetBoolean => (None, BEFORE_INIT_END, "parameters can only be set before fmi2ExitInitializationMode"),
            Call::SetString => (None, SETTABLE, "values can only be set before fmi2Terminate"),
            Call::SetRealInputDerivatives => (
                CS,
                &[Instantiated, InitializationMode, StepComplete],
                "input derivatives can be set from fmi2Instantiate until fmi2Terminate",
            ),
            Call::DoStep => (CS, &[StepComplete], "fmi2DoStep needs a completed initialisation and a successful previous step"),
            Call::GetStatus => (None, AFTER_INIT, "status is available after initialisation"),
            Call::GetFMUstate => (
                None,
                &[Instantiated, InitializationMode, StepComplete, StepFailed, Terminated, EventMode, ContinuousTimeMode],
                "an FMU state can be taken after fmi2Instantiate, but not after an error",
            ),
            Call::GetDirectionalDerivative => (
                None,
                &[InitializationMode, EventMode, ContinuousTimeMode, StepComplete, Terminated],
                "directional derivatives are available from fmi2EnterInitializationMode on",
            ),
            Call::EnterEventMode => {
                (ME, &[EventMode, ContinuousTimeMode], "fmi2EnterEventMode follows initialisation or continuous-time mode")
            }
            Call::NewDiscreteStates => (ME, &[EventMode], "fmi2NewDiscreteStates is called in event mode"),
            Call::EnterContinuousTimeMode => (ME, &[EventMode], "fmi2EnterContinuousTimeMode follows event mode"),
            Call::CompletedIntegratorStep => (ME, &[ContinuousTimeMode], "fmi2CompletedIntegratorStep is called in continuous-time mode"),
            Call::SetTime => (ME, &[EventMode, ContinuousTimeMode], "fmi2SetTime is called in event or continuous-time mode"),
            Call::SetContinuousStates => (ME, &[ContinuousTimeMode], "fmi2SetContinuousStates is called in continuous-time mode"),
            Call::GetContinuousStates => (ME, ME_READS, "states can be read from fmi2EnterInitializationMode on"),
            Call::GetNominalsOfContinuousStates => (
                ME,
                &[Instantiated, InitializationMode, EventMode, ContinuousTimeMode, Terminated],
                "nominals can be read after fmi2Instantiate",
            ),
            Call::GetEventIndicators => (ME, ME_READS, "event indicators can be read from fmi2EnterInitializationMode on"),
            Call::GetDerivatives => (ME, ME_READS, "derivatives can be read from fmi2EnterInitializationMode on"),
        };
        Rule { interface, phases, hint }
    }
}
