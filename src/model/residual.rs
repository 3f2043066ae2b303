//! The inertia residual `R(q, p, a) = M(q) a + N(q, p)` of the exact model (docs/model.md M15;
//! paper eq. 31-34) without forming M: with `theta_tt = sum_l phi_l a_l`,
//! `sum_j a_j Phi^c_j = Int_0^xi theta_tt cos theta` (and the same with sin), and every nested
//! integral `Int W y C(f)` swapped into `Int f C^T(W y)`, R costs a few cumulative integrals
//! and O(N Q) products where the acceleration costs 2N cumulative integrals and the O(N^2 Q)
//! mass matrix. The implicit integrator's Newton iterations use it (src/solver/radau5.rs).

use super::dynamics::dot2;
use super::{Fidelity, Loads, Model, ModelError};

impl Model {
    /// `r = M(q) a + N(q, p; loads)` (zero exactly when `a` is the acceleration); `Ok(false)`
    /// for the cubic model, which does not provide it.
    pub fn inertia_residual(&mut self, q: &[f64], p: &[f64], a: &[f64], loads: &Loads, r: &mut [f64]) -> Result<bool, ModelError> {
        if self.fidelity != Fidelity::Exact {
            return Ok(false);
        }
        self.check_len(q)?;
        self.check_len(p)?;
        self.check_len(a)?;
        self.check_len(r)?;
        let (n, nq) = (self.disc.modes, self.quad.len());
        self.ws.res_valid = false;
        let th1 = self.fill_theta(q);
        let at_rest = self.fill_rate(p);
        let (s1, c1) = super::trig::sincos_one(th1);
        let ws = &mut self.ws;
        super::trig::sincos_all(&ws.th, &mut ws.res_s, &mut ws.res_c);
        ws.s.copy_from_slice(&ws.res_s);
        ws.c.copy_from_slice(&ws.res_c);
        // theta_tt at the nodes (into th: theta itself is no longer needed).
        let th_tt = &mut ws.th[..nq];
        th_tt.iter_mut().for_each(|x| *x = 0.0);
        for (row, &ai) in self.phi.chunks_exact(nq).zip(a) {
            for (t, r) in th_tt.iter_mut().zip(row) {
                *t += r * ai;
            }
        }
        // g^c = Int theta_tt cos -> cum_a[..nq], g^s = Int theta_tt sin -> cum_b[..nq].
        for ((t, a), c) in ws.tmp.iter_mut().zip(&ws.th).zip(&ws.c) {
            *t = a * c;
        }
        self.quad.cumulative(&ws.tmp, &mut ws.cum_a[..nq]);
        for ((t, a), s) in ws.tmp.iter_mut().zip(&ws.th).zip(&ws.s) {
            *t = a * s;
        }
        self.quad.cumulative(&ws.tmp, &mut ws.cum_b[..nq]);
        // The force's coefficients with the inertia's g^s, g^c added.
        self.fill_flow_cumulatives(at_rest);
        self.fill_force_coefficients(loads, (s1, c1), true, None);
        let ws = &mut self.ws;
        // Sum_k Phi^s_i(xi_k) y_k = Sum_j phi_i sin th (C^T y)_j: one node vector for all i.
        self.quad.cumulative_transpose(&ws.psi_c, &mut ws.adj_s);
        self.quad.cumulative_transpose(&ws.psi_s, &mut ws.adj_c);
        let node = &mut ws.w[..nq];
        let (s, c, adj_s, adj_c, coef_phi) = (&ws.s[..nq], &ws.c[..nq], &ws.adj_s[..nq], &ws.adj_c[..nq], &ws.tmp[..nq]);
        for k in 0..nq {
            node[k] = s[k] * adj_s[k] + c[k] * adj_c[k] + coef_phi[k];
        }
        let mu = self.params.mu;
        for (i, row) in self.phi.chunks_exact(nq).enumerate().take(n) {
            r[i] = self.half_lambda_sq[i] * (q[i] + mu * p[i]) + dot2(row, node);
        }
        if r.iter().any(|x| !x.is_finite()) {
            return Err(ModelError::NonFinite { what: "inertia residual" });
        }
        self.ws.res_q.copy_from_slice(q);
        self.ws.res_valid = true;
        Ok(true)
    }

    /// `out = M(q) d` without forming M (the inertia part of [`Model::inertia_residual`]:
    /// `R(q, p, a + d) = R(q, p, a) + M(q) d`); reuses the sin and cos of the last residual's
    /// theta when it was at this q. `Ok(false)` for the cubic model.
    pub fn mass_times(&mut self, q: &[f64], d: &[f64], out: &mut [f64]) -> Result<bool, ModelError> {
        if self.fidelity != Fidelity::Exact {
            return Ok(false);
        }
        self.check_len(q)?;
        self.check_len(d)?;
        self.check_len(out)?;
        let nq = self.quad.len();
        if !(self.ws.res_valid && self.ws.res_q == q) {
            self.fill_theta(q);
            let ws = &mut self.ws;
            super::trig::sincos_all(&ws.th, &mut ws.res_s, &mut ws.res_c);
            ws.res_q.copy_from_slice(q);
            ws.res_valid = true;
        }
        let ws = &mut self.ws;
        let theta_d = &mut ws.th[..nq];
        theta_d.iter_mut().for_each(|x| *x = 0.0);
        for (row, &di) in self.phi.chunks_exact(nq).zip(d) {
            for (t, r) in theta_d.iter_mut().zip(row) {
                *t += r * di;
            }
        }
        let (s, c, weights) = (&ws.res_s[..nq], &ws.res_c[..nq], &self.quad.weights[..nq]);
        // W Int theta_d sin -> psi_c, W Int theta_d cos -> psi_s, then transposed.
        for k in 0..nq {
            ws.tmp[k] = theta_d[k] * s[k];
        }
        self.quad.cumulative(&ws.tmp, &mut ws.psi_c);
        for k in 0..nq {
            ws.tmp[k] = theta_d[k] * c[k];
        }
        self.quad.cumulative(&ws.tmp, &mut ws.psi_s);
        for k in 0..nq {
            ws.psi_c[k] *= weights[k];
            ws.psi_s[k] *= weights[k];
        }
        self.quad.cumulative_transpose(&ws.psi_c, &mut ws.adj_s);
        self.quad.cumulative_transpose(&ws.psi_s, &mut ws.adj_c);
        let node = &mut ws.w[..nq];
        for k in 0..nq {
            node[k] = s[k] * ws.adj_s[k] + c[k] * ws.adj_c[k];
        }
        for (o, row) in out.iter_mut().zip(self.phi.chunks_exact(nq)) {
            *o = dot2(row, node);
        }
        if out.iter().any(|x| !x.is_finite()) {
            return Err(ModelError::NonFinite { what: "mass times vector" });
        }
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{Discretisation, Params};

    /// R(q, p, a(q, p)) = 0, and R(q, p, a + d) - R(q, p, a) = M(q) d: against the acceleration
    /// and the assembled mass matrix of `dynamics.rs` (independent code paths).
    #[test]
    fn residual_vanishes_at_the_acceleration_and_is_linear_in_it_through_the_mass_matrix() {
        for (n, segments) in [(1, 1), (3, 1), (6, 3), (12, 2)] {
            let params = Params { segments, ..Params::PAPER };
            let mut m = Model::new(params, Discretisation::for_modes(n), Fidelity::Exact).unwrap();
            let q: Vec<f64> = (0..n).map(|i| 1.1 * (-0.4f64).powi(i as i32)).collect();
            let p: Vec<f64> = (0..n).map(|i| 3.0 * (0.5f64).powi(i as i32) - 1.0).collect();
            let loads = Loads { v_rate: 0.7, ..Loads::steady(9.0, 10.0, 1.0) };
            let mut a = vec![0.0; n];
            m.acceleration(&q, &p, &loads, &mut a).unwrap();
            let mut r = vec![0.0; n];
            assert!(m.inertia_residual(&q, &p, &a, &loads, &mut r).unwrap());
            let forces = m.generalized_forces(&q, &p, &loads).unwrap();
            let scale = forces.amax().max(1.0);
            assert!(r.iter().all(|x| x.abs() < 1e-11 * scale), "N = {n}: residual {r:?} (scale {scale})");
            let d: Vec<f64> = (0..n).map(|i| 0.3 + 0.1 * i as f64).collect();
            let ad: Vec<f64> = a.iter().zip(&d).map(|(x, y)| x + y).collect();
            let mut r2 = vec![0.0; n];
            m.inertia_residual(&q, &p, &ad, &loads, &mut r2).unwrap();
            let md = m.mass_matrix(&q).unwrap() * nalgebra::DVector::from_vec(d);
            for i in 0..n {
                assert!((r2[i] - r[i] - md[i]).abs() < 1e-12 * md.amax().max(1.0), "N = {n}, row {i}: {} vs {}", r2[i] - r[i], md[i]);
            }
        }
    }

    /// M(q) d without forming M equals the assembled mass matrix times d, with and without the
    /// sin/cos kept by a residual at the same q.
    #[test]
    fn mass_times_equals_the_assembled_mass_matrix() {
        for (n, segments) in [(1, 1), (4, 2), (12, 3)] {
            let params = Params { segments, ..Params::PAPER };
            let mut m = Model::new(params, Discretisation::for_modes(n), Fidelity::Exact).unwrap();
            let q: Vec<f64> = (0..n).map(|i| 0.9 * (-0.5f64).powi(i as i32) + 0.05).collect();
            let d: Vec<f64> = (0..n).map(|i| 1.0 - 0.3 * i as f64).collect();
            let md = m.mass_matrix(&q).unwrap() * nalgebra::DVector::from_vec(d.clone());
            let mut out = vec![0.0; n];
            assert!(m.mass_times(&q, &d, &mut out).unwrap());
            let mut r = vec![0.0; n];
            m.inertia_residual(&q, &d, &d, &Loads::steady(5.0, 3.0, 0.5), &mut r).unwrap();
            let mut kept = vec![0.0; n];
            m.mass_times(&q, &d, &mut kept).unwrap();
            for i in 0..n {
                assert!((out[i] - md[i]).abs() < 1e-12 * md.amax(), "N = {n}, row {i}: {} vs {}", out[i], md[i]);
                assert_eq!(out[i], kept[i], "reused sin/cos must give the same bits");
            }
        }
    }

    #[test]
    fn cubic_model_does_not_provide_it() {
        let mut m = Model::new(Params::PAPER, Discretisation::for_modes(3), Fidelity::Cubic).unwrap();
        let z = vec![0.0; 3];
        let mut r = vec![0.0; 3];
        assert!(!m.inertia_residual(&z, &z, &z, &Loads::default(), &mut r).unwrap());
    }
}
