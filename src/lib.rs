//! magpipe: the geometrically exact model of a cantilevered hard-magnetic soft pipe conveying
//! fluid in a uniform magnetic field (Chen, Wang & Peng), as FMUs for FMI 2.0 and FMI 3.0,
//! co-simulation and Model Exchange (MagPipe and, in SI units, MagPipePhysical).
//!
//! Floors, every arrow pointing down: [`fmi2`] and [`fmi3`] (the `extern "C"` shims, with
//! `abi` the unsafe code at the C boundary) call the version-independent instance of [`fmu`],
//! which uses [`analysis`] and [`simulation`], which join the physics in [`model`] with the
//! integrators in [`solver`]. [`controller`] designs a field controller from the model's
//! linearisation.

// Numerical code: Butcher tables keep the published digits (Hairer's DOP853 coefficients have
// more than f64 holds), and index loops over several arrays at once read like the formulas.
#![allow(clippy::excessive_precision, clippy::needless_range_loop)]

pub(crate) mod abi;
pub mod accuracy;
pub mod analysis;
pub mod controller;
pub mod fmi2;
pub mod fmi3;
pub mod fmu;
pub mod model;
pub mod simulation;
pub mod solver;
