//! Why a call failed ([`FmuError`]) and how a successful one ended ([`Outcome`]); the FMI
//! layers map both to their status codes.

use thiserror::Error;

use super::data::{Interface, Phase};
use super::state::StateError;
use super::variables::VarType;
use crate::model::params::Num;
use crate::simulation::SimError;

/// Why an FMI call failed.
#[derive(Debug, Error)]
pub enum FmuError {
    #[error("not allowed in state {phase:?}: {hint}")]
    IllegalCall { phase: Phase, hint: String },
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
    WrongInterface { function: String, interface: Interface },
    /// MagPipePhysical: the pipe's properties, each acceptable, do not make a pipe the model can simulate.
    #[error("{0}")]
    PhysicalPipe(String),
}

impl FmuError {
    pub fn bad(name: &'static str, value: impl Shown, why: impl std::fmt::Display) -> FmuError {
        FmuError::BadValue { name, value: value.shown(), why: why.to_string() }
    }
}

/// What a failed step's message suggests beyond the reason.
pub(super) fn step_hint(source: &SimError) -> &'static str {
    match source {
        SimError::WorkLimit { .. } => ": use shorter communication steps or raise the parameter max_rhs_per_step",
        _ => "",
    }
}

/// A rejected value as a message shows it (huge and tiny numbers in exponent form).
pub trait Shown {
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
    pub fn worst(self, other: Outcome) -> Outcome {
        match (self, other) {
            (Outcome::Discard, _) | (_, Outcome::Discard) => Outcome::Discard,
            (Outcome::Warning, _) | (_, Outcome::Warning) => Outcome::Warning,
            _ => Outcome::Ok,
        }
    }
}

pub type FmuResult = Result<Outcome, FmuError>;
