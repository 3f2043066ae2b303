//! The linear state-space model about a static equilibrium, for controller design:
//! states x = (q - q_s, p), inputs u = (v, P, alpha), outputs (zeta1, eta1, theta1),
//! `x' = A x + B u + E dv/dtau`, `y = y_s + C x` (D = 0: the outputs depend on the state only).

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use super::{Loads, Model, ModelError};

/// A linear time-invariant model.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// Loads of the operating point (v, P, alpha; dv/dtau = 0).
    pub loads: Loads,
    /// Static equilibrium q_s of the operating point.
    pub q_s: Vec<f64>,
    /// Outputs (zeta1, eta1, theta1) at the operating point.
    pub y_s: Vec<f64>,
    /// 2N x 2N state matrix `[[0, I], [-M^-1 K, -M^-1 C]]`.
    pub a: DMatrix<f64>,
    /// 2N x 3 input matrix for (v, P, alpha).
    pub b: DMatrix<f64>,
    /// 2N x 1 column of dv/dtau (the unsteady-flow term; a step of v is an impulse `E dv`).
    pub e: DVector<f64>,
    /// 3 x 2N output matrix for (zeta1, eta1, theta1).
    pub c: DMatrix<f64>,
    /// 3 x 3 feedthrough (zero).
    pub d: DMatrix<f64>,
}

impl Model {
    /// Linearise about the equilibrium `q_s` of steady `loads`: `B` from [`Model::input_jacobian`]
    /// at rest, `E` from the exact difference in dv/dtau (N is affine in it).
    pub fn state_space(&mut self, q_s: &[f64], loads: &Loads) -> Result<StateSpace, ModelError> {
        let n = self.modes();
        let loads = Loads { v_rate: 0.0, ..*loads };
        let lin = self.linearise(q_s, &loads)?;
        let a = lin.state_matrix()?;
        let zero = vec![0.0; n];
        let inputs = self.input_jacobian(q_s, &zero, &loads)?;
        let mut b = DMatrix::zeros(2 * n, 3);
        b.view_mut((n, 0), (n, 3)).copy_from(&inputs);
        let dn_drate =
            self.generalized_forces(q_s, &zero, &Loads { v_rate: 1.0, ..loads })? - self.generalized_forces(q_s, &zero, &loads)?;
        let chol = lin.mass.clone().cholesky().ok_or(ModelError::MassNotPositiveDefinite { max_q: f64::NAN })?;
        let mut e = DVector::zeros(2 * n);
        e.rows_mut(n, n).copy_from(&-chol.solve(&dn_drate));
        let (c, y_s) = self.output_jacobian(q_s)?;
        Ok(StateSpace {
            loads,
            q_s: q_s.to_vec(),
            y_s,
            a,
            b,
            e,
            c: DMatrix::from_fn(3, 2 * n, |i, j| if j < n { c[(i, j)] } else { 0.0 }),
            d: DMatrix::zeros(3, 3),
        })
    }

    /// `d(zeta1, eta1, theta1)/dq` (3 x N) and the outputs at q: `dzeta1/dq_j = -Int sin th phi_j`,
    /// `deta1/dq_j = Int cos th phi_j`, `dtheta1/dq_j = phi_j(1)`.
    pub fn output_jacobian(&mut self, q: &[f64]) -> Result<(DMatrix<f64>, Vec<f64>), ModelError> {
        let tip = self.tip_displacement(q)?;
        let (n, nq) = (self.modes(), self.quad.len());
        let mut c = DMatrix::zeros(3, n);
        for j in 0..n {
            let row = &self.phi[j * nq..(j + 1) * nq];
            let (mut dz, mut de) = (0.0, 0.0);
            for k in 0..nq {
                let (s, co) = super::dynamics::sincos(self.ws.th[k]);
                dz -= self.quad.weights[k] * s * row[k];
                de += self.quad.weights[k] * co * row[k];
            }
            c[(0, j)] = dz;
            c[(1, j)] = de;
            c[(2, j)] = self.phi_tip[j];
        }
        Ok((c, vec![tip.zeta1, tip.eta1, tip.theta1]))
    }
}

/// [`StateSpace`] as plain rows, for JSON export (`cargo xtask linearise`) and Python.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StateSpaceRows {
    pub v: f64,
    pub p: f64,
    pub alpha: f64,
    pub q_s: Vec<f64>,
    pub y_s: Vec<f64>,
    pub a: Vec<Vec<f64>>,
    pub b: Vec<Vec<f64>>,
    pub e: Vec<f64>,
    pub c: Vec<Vec<f64>>,
    pub d: Vec<Vec<f64>>,
}

/// The rows of a matrix, for JSON export.
pub fn matrix_rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows()).map(|i| m.row(i).iter().copied().collect()).collect()
}

impl StateSpace {
    /// Plain rows of every matrix (row-major), with the operating point.
    pub fn to_rows(&self) -> StateSpaceRows {
        StateSpaceRows {
            v: self.loads.v,
            p: self.loads.p,
            alpha: self.loads.alpha,
            q_s: self.q_s.clone(),
            y_s: self.y_s.clone(),
            a: matrix_rows(&self.a),
            b: matrix_rows(&self.b),
            e: self.e.iter().copied().collect(),
            c: matrix_rows(&self.c),
            d: matrix_rows(&self.d),
        }
    }
}

impl StateSpace {
    /// The model in seconds and in an FMU's units (`cargo xtask linearise`, docs/control.md): the
    /// states become (q - q_s, dq/dt) with dq/dt = p / T0, so `A = [[0, I], [A21 / T0^2, A22 / T0]]`,
    /// the rows of p in B are scaled by `input_scale[j] / T0^2` (per unit of input j: 1 for v, P_per_Ba
    /// for Ba, 1 for alpha), E by `input_scale[0] / T0`, and the rows of C and y_s by `output_scale`
    /// (y_s keeps its dimensionless values: an FMU's offset, as tip_x = L (1 + zeta1), is its own).
    pub fn in_seconds(&self, t0: f64, input_scale: [f64; 3], output_scale: [f64; 3]) -> StateSpace {
        let n = self.q_s.len();
        let a = DMatrix::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
            (true, _) => self.a[(i, j)],
            (false, true) => self.a[(i, j)] / (t0 * t0),
            (false, false) => self.a[(i, j)] / t0,
        });
        let b = DMatrix::from_fn(2 * n, 3, |i, j| if i < n { 0.0 } else { self.b[(i, j)] * input_scale[j] / (t0 * t0) });
        let e = DVector::from_fn(2 * n, |i, _| if i < n { 0.0 } else { self.e[i] * input_scale[0] / t0 });
        let c = DMatrix::from_fn(3, 2 * n, |i, j| self.c[(i, j)] * output_scale[i]);
        let d = DMatrix::from_fn(3, 3, |i, j| self.d[(i, j)] * output_scale[i] * input_scale[j]);
        StateSpace { loads: self.loads, q_s: self.q_s.clone(), y_s: self.y_s.clone(), a, b, e, c, d }
    }
}
