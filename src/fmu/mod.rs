//! The FMU instance, independent of the FMI version: the safe code behind the `extern "C"`
//! shims of [`crate::fmi2`]. One file a concern:
//!
//! - [`variables`]: the typed variables generated from `modelDescription/variables.rs`;
//! - [`data`], [`error`]: plain data (phases, rates, experiment) and the typed errors;
//! - [`calls`]: the one table of which call is allowed in which phase;
//! - [`instance`]: the instance and its life cycle; [`config`]: the simulation it configures;
//! - [`validation`]: which values are accepted; [`values`]: getting and setting them;
//! - [`plausibility`]: the warnings for results the FMU cannot vouch for, where values are used;
//! - [`stepping`]: co-simulation steps; [`model_exchange`]: Model Exchange;
//! - [`snapshots`] and [`state`]: FMU states and their byte format;
//! - [`physical`]: MagPipePhysical.fmu's pipe in SI units mapped onto the dimensionless groups;
//! - [`units`]: the names and units of messages (MagPipe's v, P; MagPipePhysical's U, Ba);
//! - [`logging`]: log categories and the hand-over to the importer's logger.
//!
//! Physics lives in [`crate::simulation`] and [`crate::model`]; this layer maps calls onto them.

pub mod calls;
pub mod config;
pub mod data;
pub mod error;
pub mod instance;
pub mod logging;
pub mod model_exchange;
pub mod physical;
pub mod plausibility;
pub mod snapshots;
pub mod state;
pub mod stepping;
pub mod units;
pub mod validation;
pub mod values;
pub mod variables;

pub use data::{Experiment, InputRates, Inputs, Interface, Parameters, Phase, Variant};
pub use error::{FmuError, FmuResult, Outcome};
pub use instance::Instance;
