//! A discrete-time field controller for the pipe (docs/control.md): the tip-tracking LQI with a
//! Kalman estimator, designed from the pipe model's own linearisation at the set point.
//!
//! - [`riccati`]: the discrete algebraic Riccati equation (structure-preserving doubling);
//! - [`design`]: zero-order hold, coil lag, the LQI and Kalman gains;
//! - [`law`]: the sampled law with saturation and anti-windup.

pub mod design;
pub mod law;
pub mod riccati;
