//! Test problems shared by the solver tests.

use magpipe::solver::{OdeSystem, SystemError};

/// Van der Pol x'' = eps (1 - x^2) x' - x.
pub struct VanDerPol {
    pub eps: f64,
}

impl OdeSystem for VanDerPol {
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SystemError> {
        dy[0] = y[1];
        dy[1] = self.eps * (1.0 - y[0] * y[0]) * y[1] - y[0];
        Ok(())
    }
}
