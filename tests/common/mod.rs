//! Test problems shared by the solver tests, and the finite-difference check of the model's
//! acceleration Jacobian shared by the physics tests.
#![allow(dead_code)]

use magpipe::model::{Loads, Model};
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

/// The exact model's analytic da/dq and da/dp at (q, p) under `loads` equal central differences
/// of the acceleration (step 1e-6) to 1e-6 of their largest entry; `case` names it in a failure.
pub fn assert_acceleration_jacobian_matches_differences(m: &mut Model, q: &[f64], p: &[f64], loads: &Loads, case: &str) {
    let n = q.len();
    let jac = m.acceleration_jacobian(q, p, loads).unwrap().expect("the exact model has one");
    let h = 1e-6;
    let acc = |m: &mut Model, q: &[f64], p: &[f64]| {
        let mut a = vec![0.0; n];
        m.acceleration(q, p, loads, &mut a).unwrap();
        a
    };
    let scale = jac.d_dq.amax().max(jac.d_dp.amax());
    for j in 0..n {
        for (which, analytic) in [(0, &jac.d_dq), (1, &jac.d_dp)] {
            let (mut qp, mut qm, mut pp, mut pm) = (q.to_vec(), q.to_vec(), p.to_vec(), p.to_vec());
            if which == 0 {
                qp[j] += h;
                qm[j] -= h;
            } else {
                pp[j] += h;
                pm[j] -= h;
            }
            let (ap, am) = (acc(m, &qp, &pp), acc(m, &qm, &pm));
            for i in 0..n {
                let fd = (ap[i] - am[i]) / (2.0 * h);
                assert!(
                    (fd - analytic[(i, j)]).abs() < 1e-6 * scale,
                    "{case} d a_{i}/d {}_{j}: fd {fd} vs {}",
                    ["q", "p"][which],
                    analytic[(i, j)]
                );
            }
        }
    }
}
