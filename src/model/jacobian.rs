//! Analytic Jacobian of the acceleration `a(q, p) = -M(q)^-1 N(q, p)` of the exact model, for
//! implicit integrators and FMI directional derivatives:
//! `da/dq = -M^-1 (dN/dq + (dM/dq) a)`, `da/dp = -M^-1 dN/dp`.
//!
//! With `dPhi^c_i/dq_j = -Int_0^xi phi_i phi_j sin th`, `dPhi^s_i/dq_j = Int_0^xi phi_i phi_j cos th`,
//! and `sum_l a_l Phi^c_l = Int_0^xi th_tt cos th` (th_tt = sum_l phi_l a_l), every term of
//! MODEL.md's force vector and of `(dM/dq) a` becomes a single integral of cumulative integrals.

use nalgebra::{linalg::Cholesky, DMatrix};

use super::dynamics::sincos;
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
        // acceleration() leaves Phi^c, Phi^s in cum_a, cum_b, theta in th and theta_t in w.
        let phic = self.ws.cum_a.clone();
        let phis = self.ws.cum_b.clone();
        let th = self.ws.th.clone();
        let w = self.ws.w.clone();
        let mass = self.mass_matrix(q)?;
        // K(q) part (bending, field, gravity, follower force): the static Jacobian.
        let mut jq = DMatrix::zeros(n, n);
        self.static_residual(q, &Loads { v_rate: 0.0, ..*loads }, Some(&mut jq))?;
        let (mut s, mut c) = (vec![0.0; nq], vec![0.0; nq]);
        for k in 0..nq {
            (s[k], c[k]) = sincos(th[k]);
        }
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
        let int = |x: &[f64], y: &[f64]| -> f64 { (0..nq).map(|k| wts[k] * x[k] * y[k]).sum() };
        for i in 0..n {
            for j in 0..=i {
                let pij: Vec<f64> = (0..nq).map(|k| phi[i * nq + k] * phi[j * nq + k]).collect();
                let d_phis = cum(&(0..nq).map(|k| pij[k] * c[k]).collect::<Vec<_>>());
                let d_phic = cum(&(0..nq).map(|k| -pij[k] * s[k]).collect::<Vec<_>>());
                let v = int(&d_phis, &ks) + int(&d_phic, &kc);
                jq[(i, j)] += v;
                if i != j {
                    jq[(j, i)] += v;
                }
            }
        }
        let mut dp = DMatrix::zeros(n, n);
        for j in 0..n {
            let pj = &phi[j * nq..(j + 1) * nq];
            let d_psic = cum(&(0..nq).map(|k| -w[k] * w[k] * s[k] * pj[k]).collect::<Vec<_>>());
            let d_psis = cum(&(0..nq).map(|k| w[k] * w[k] * c[k] * pj[k]).collect::<Vec<_>>());
            let d_gs = cum(&(0..nq).map(|k| th_tt[k] * c[k] * pj[k]).collect::<Vec<_>>());
            let d_gc = cum(&(0..nq).map(|k| -th_tt[k] * s[k] * pj[k]).collect::<Vec<_>>());
            let hs: Vec<f64> = (0..nq).map(|k| d_psic[k] + cor * w[k] * c[k] * pj[k] + jerk * s[k] * pj[k] + d_gs[k]).collect();
            let hc: Vec<f64> = (0..nq).map(|k| -d_psis[k] - cor * w[k] * s[k] * pj[k] + jerk * c[k] * pj[k] + d_gc[k]).collect();
            // dN/dp_j: Psi^c, Psi^s are quadratic in p; Coriolis and damping linear.
            let e_c = cum(&(0..nq).map(|k| 2.0 * w[k] * c[k] * pj[k]).collect::<Vec<_>>());
            let e_s = cum(&(0..nq).map(|k| 2.0 * w[k] * s[k] * pj[k]).collect::<Vec<_>>());
            for i in 0..n {
                let (fc, fs) = (&phic[i * nq..(i + 1) * nq], &phis[i * nq..(i + 1) * nq]);
                jq[(i, j)] += int(fs, &hs) + int(fc, &hc);
                let cori: f64 = (0..nq).map(|k| wts[k] * pj[k] * (fs[k] * s[k] + fc[k] * c[k])).sum();
                dp[(i, j)] = int(fs, &e_c) - int(fc, &e_s) + cor * cori;
            }
            dp[(j, j)] += self.params.mu * self.half_lambda_sq[j];
        }
        let chol = Cholesky::new(mass).ok_or(ModelError::MassNotPositiveDefinite { max_q: f64::NAN })?;
        let d_dq = -chol.solve(&jq);
        let d_dp = -chol.solve(&dp);
        if d_dq.iter().chain(d_dp.iter()).any(|x| !x.is_finite()) {
            return Err(ModelError::NonFinite { what: "Jacobian" });
        }
        Ok(Some(AccelerationJacobian { d_dq, d_dp, acceleration: a }))
    }
}
