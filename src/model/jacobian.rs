//! Analytic Jacobian of the acceleration `a(q, p) = -M(q)^-1 N(q, p)` of the exact model, for
//! implicit integrators and FMI directional derivatives:
//! `da/dq = -M^-1 (dN/dq + (dM/dq) a)`, `da/dp = -M^-1 dN/dp`.
//!
//! With `dPhi^c_i/dq_j = -Int_0^xi phi_i phi_j sin th`, `dPhi^s_i/dq_j = Int_0^xi phi_i phi_j cos th`,
//! and `sum_l a_l Phi^c_l = Int_0^xi th_tt cos th` (th_tt = sum_l phi_l a_l), every term of
//! the force vector (docs/model.md M14) and of `(dM/dq) a` becomes a single integral of cumulative integrals.

use nalgebra::{linalg::Cholesky, DMatrix};

use super::{Fidelity, Loads, Model, ModelError};

/// `da/dq`, `da/dp` and the acceleration itself.
#[derive(Debug, Clone)]
pub struct AccelerationJacobian {
    pub d_dq: DMatrix<f64>,
    pub d_dp: DMatrix<f64>,
    pub acceleration: Vec<f64>,
}

impl Model {
    /// The exact Jacobian of the acceleration at (q, p) under `loads`; `None` for the cubic
    /// model (its callers fall back to finite differences).
    pub fn acceleration_jacobian(&mut self, q: &[f64], p: &[f64], loads: &Loads) -> Result<Option<AccelerationJacobian>, ModelError> {
        if self.fidelity != Fidelity::Exact {
            return Ok(None);
        }
        let (n, nq) = (self.modes(), self.quad.len());
        let mut a = vec![0.0; n];
        self.acceleration(q, p, loads, &mut a)?;
        // acceleration() leaves Phi^c, Phi^s in the cumulatives and theta_t in w.
        let phic: Vec<f64> = (0..n).flat_map(|i| self.phi_cumulative(i, false)).collect();
        let phis: Vec<f64> = (0..n).flat_map(|i| self.phi_cumulative(i, true)).collect();
        let w = self.ws.w.clone();
        // ... and sin, cos of theta at the nodes, the acceleration's own values.
        let (s, c) = (self.ws.s.clone(), self.ws.c.clone());
        // ... and the Cholesky factor of M(q) in ws.mass (lower triangle; the upper is scratch).
        let chol = Cholesky::pack_dirty(self.ws.mass.clone());
        // K(q) part (bending, field, gravity, follower force): the static Jacobian.
        let mut jq = DMatrix::zeros(n, n);
        self.static_residual(q, &Loads { v_rate: 0.0, ..*loads }, Some(&mut jq))?;
        let phi = &self.phi;
        let wts = &self.quad.weights;
        let cum = |f: &[f64]| {
            let mut out = vec![0.0; nq];
            self.quad.cumulative(f, &mut out);
            out
        };
        let th_tt: Vec<f64> = (0..nq).map(|k| (0..n).map(|l| a[l] * phi[l * nq + k]).sum()).collect();
        let psi_c = cum(&(0..nq).map(|k| w[k] * w[k] * c[k]).collect::<Vec<_>>());
        let psi_s = cum(&(0..nq).map(|k| w[k] * w[k] * s[k]).collect::<Vec<_>>());
        let g_c = cum(&(0..nq).map(|k| th_tt[k] * c[k]).collect::<Vec<_>>());
        let g_s = cum(&(0..nq).map(|k| th_tt[k] * s[k]).collect::<Vec<_>>());
        let sb = self.params.beta.sqrt();
        let (cor, jerk) = (2.0 * loads.v * sb, sb * loads.v_rate);
        // Coefficients of dPhi^s_ij and dPhi^c_ij (the force's and the inertia's, unweighted).
        let ks: Vec<f64> = (0..nq).map(|k| psi_c[k] + cor * w[k] * s[k] - jerk * c[k] + g_s[k]).collect();
        let kc: Vec<f64> = (0..nq).map(|k| -psi_s[k] + cor * w[k] * c[k] + jerk * s[k] + g_c[k]).collect();
        // Every nested integral Int W y (C f) is Int f (C^T W y): one transposed cumulative
        // per coefficient vector instead of one cumulative per (i, j) pair.
        let ct = |x: &[f64]| {
            let mut out = vec![0.0; nq];
            self.quad.cumulative_transpose(x, &mut out);
            out
        };
        // Pair term: sum over (i, j) of Int ks C(phi_i phi_j cos) - Int kc C(phi_i phi_j sin).
        let tks = ct(&(0..nq).map(|k| wts[k] * ks[k]).collect::<Vec<_>>());
        let tkc = ct(&(0..nq).map(|k| wts[k] * kc[k]).collect::<Vec<_>>());
        let g: Vec<f64> = (0..nq).map(|k| c[k] * tks[k] - s[k] * tkc[k]).collect();
        for i in 0..n {
            let pi = &phi[i * nq..(i + 1) * nq];
            for j in 0..=i {
                let pj = &phi[j * nq..(j + 1) * nq];
                let v: f64 = (0..nq).map(|k| pi[k] * pj[k] * g[k]).sum();
                jq[(i, j)] += v;
                if i != j {
                    jq[(j, i)] += v;
                }
            }
        }
        // Terms through Psi^c, Psi^s, the Coriolis and jerk terms and the inertia (dN/dp and the
        // rest of dN/dq): row i is sum_m phi_j(xi_m) x_m resp. y_m.
        let mut dp = DMatrix::zeros(n, n);
        let (mut x, mut y) = (vec![0.0; nq], vec![0.0; nq]);
        for i in 0..n {
            let (fc, fs) = (&phic[i * nq..(i + 1) * nq], &phis[i * nq..(i + 1) * nq]);
            let fbs = ct(&(0..nq).map(|k| wts[k] * fs[k]).collect::<Vec<_>>());
            let fbc = ct(&(0..nq).map(|k| wts[k] * fc[k]).collect::<Vec<_>>());
            for k in 0..nq {
                let w2 = w[k] * w[k];
                x[k] = (-w2 * s[k] + th_tt[k] * c[k]) * fbs[k]
                    + (-w2 * c[k] - th_tt[k] * s[k]) * fbc[k]
                    + wts[k] * fs[k] * (cor * w[k] * c[k] + jerk * s[k])
                    + wts[k] * fc[k] * (-cor * w[k] * s[k] + jerk * c[k]);
                y[k] = 2.0 * w[k] * (c[k] * fbs[k] - s[k] * fbc[k]) + cor * wts[k] * (fs[k] * s[k] + fc[k] * c[k]);
            }
            for j in 0..n {
                let pj = &phi[j * nq..(j + 1) * nq];
                jq[(i, j)] += super::dynamics::dot2(pj, &x);
                dp[(i, j)] = super::dynamics::dot2(pj, &y);
            }
        }
        for j in 0..n {
            dp[(j, j)] += self.params.mu * self.half_lambda_sq[j];
        }
        let d_dq = -chol.solve(&jq);
        let d_dp = -chol.solve(&dp);
        if d_dq.iter().chain(d_dp.iter()).any(|x| !x.is_finite()) {
            return Err(ModelError::NonFinite { what: "Jacobian" });
        }
        Ok(Some(AccelerationJacobian { d_dq, d_dp, acceleration: a }))
    }

    /// `da/d(v, P, alpha)` at (q, p), N x 3: `-M^-1 dN/du`. dN/dP is an exact difference (N is
    /// affine in P), dN/dv an exact central difference of step 1 (N is quadratic in v),
    /// dN/dalpha a central difference with step 1e-5 (error ~1e-11).
    pub fn input_jacobian(&mut self, q: &[f64], p: &[f64], loads: &Loads) -> Result<DMatrix<f64>, ModelError> {
        let n = self.modes();
        let mut force = |l: Loads| self.generalized_forces(q, p, &l);
        let dn_dv = (force(Loads { v: loads.v + 1.0, ..*loads })? - force(Loads { v: loads.v - 1.0, ..*loads })?) * 0.5;
        let dn_dp = force(Loads { p: loads.p + 1.0, ..*loads })? - force(*loads)?;
        let h = 1e-5;
        let dn_da = (force(Loads { alpha: loads.alpha + h, ..*loads })? - force(Loads { alpha: loads.alpha - h, ..*loads })?) / (2.0 * h);
        let chol = self.mass_matrix(q)?.cholesky().ok_or(ModelError::MassNotPositiveDefinite { max_q: f64::NAN })?;
        let mut b = DMatrix::zeros(n, 3);
        for (col, dn) in [dn_dv, dn_dp, dn_da].iter().enumerate() {
            b.set_column(col, &-chol.solve(dn));
        }
        Ok(b)
    }

    /// `da/dq`, `da/dp` at (q, p): analytic for the exact model ([`Model::acceleration_jacobian`]),
    /// central differences of the acceleration (relative step 1e-6) for the cubic one.
    pub fn acceleration_derivatives(&mut self, q: &[f64], p: &[f64], loads: &Loads) -> Result<(DMatrix<f64>, DMatrix<f64>), ModelError> {
        if let Some(j) = self.acceleration_jacobian(q, p, loads)? {
            return Ok((j.d_dq, j.d_dp));
        }
        let n = self.modes();
        let mut y: Vec<f64> = q.iter().chain(p).copied().collect();
        let (mut d_dq, mut d_dp) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        let (mut plus, mut minus) = (vec![0.0; n], vec![0.0; n]);
        for c in 0..2 * n {
            let h = 1e-6 * y[c].abs().max(1.0);
            let y0 = y[c];
            y[c] = y0 + h;
            self.acceleration(&y[..n], &y[n..], loads, &mut plus)?;
            y[c] = y0 - h;
            self.acceleration(&y[..n], &y[n..], loads, &mut minus)?;
            y[c] = y0;
            let target = if c < n { &mut d_dq } else { &mut d_dp };
            for i in 0..n {
                target[(i, c % n)] = (plus[i] - minus[i]) / (2.0 * h);
            }
        }
        Ok((d_dq, d_dp))
    }
}

/// Write the first-order system matrix `[[0, I], [da/dq, da/dp]]` of `q' = p, p' = a(q, p)`
/// into the top-left 2N x 2N block of `out` (docs/model.md, the state-space form).
pub fn fill_first_order(da_dq: &DMatrix<f64>, da_dp: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    let n = da_dq.nrows();
    out.view_mut((0, 0), (2 * n, 2 * n)).fill(0.0);
    for i in 0..n {
        out[(i, n + i)] = 1.0;
    }
    out.view_mut((n, 0), (n, n)).copy_from(da_dq);
    out.view_mut((n, n), (n, n)).copy_from(da_dp);
}

/// The first-order system matrix `[[0, I], [da/dq, da/dp]]` (2N x 2N).
pub fn first_order_matrix(da_dq: &DMatrix<f64>, da_dp: &DMatrix<f64>) -> DMatrix<f64> {
    let n = da_dq.nrows();
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    fill_first_order(da_dq, da_dp, &mut a);
    a
}
