//! Mass matrix (Gram form) and generalised forces of the discretised equation of motion
//! `M(q) q_tt + N(q, p; v, dv/dtau, P, alpha) = 0` (docs/model.md, M9-M14;
//! paper eq. 31-34), for the exact and the cubic-Taylor geometry.

use nalgebra::{linalg::Cholesky, DMatrix, DVector};

use super::{Fidelity, Loads, Model, ModelError};

/// `sum_k a_k b_k` with four independent accumulators (short dependency chains).
#[inline]
pub(crate) fn dot2(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    for (x, y) in ra.iter().zip(rb) {
        acc[0] += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// `sum_k w_k a_k b_k` with four independent accumulators (short dependency chains).
#[inline]
pub(crate) fn dot3(w: &[f64], a: &[f64], b: &[f64]) -> f64 {
    let n = w.len().min(a.len()).min(b.len());
    let (w, a, b) = (&w[..n], &a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let chunks = n / 4;
    for c in 0..chunks {
        for l in 0..4 {
            let k = 4 * c + l;
            acc[l] += w[k] * a[k] * b[k];
        }
    }
    for k in 4 * chunks..n {
        acc[0] += w[k] * a[k] * b[k];
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// `(sin x, cos x)` with one shared argument reduction (musl's sincos via the `libm` crate:
/// about half the cost of std's separate sin and cos here, < 1 ulp).
#[inline]
pub(crate) fn sincos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

/// Truncated sine `x - x^3/6` of the cubic model.
#[inline]
pub(crate) fn sin3(x: f64) -> f64 {
    x - x * x * x / 6.0
}

/// Truncated cosine `1 - x^2/2` of the cubic model.
#[inline]
pub(crate) fn cos2(x: f64) -> f64 {
    1.0 - 0.5 * x * x
}

impl Model {
    /// Fill `ws.mass` (if `with_mass`) and `ws.force` at (q, p) under `loads`.
    pub(crate) fn evaluate(&mut self, q: &[f64], p: &[f64], loads: &Loads, with_mass: bool) {
        self.ws.factor_valid &= !with_mass;
        match self.fidelity {
            Fidelity::Exact => self.evaluate_exact(q, p, loads, with_mass),
            Fidelity::Cubic => self.evaluate_cubic(q, p, loads, with_mass),
        }
    }

    /// theta_t at the nodes into `ws.w`; returns whether p is identically zero.
    pub(super) fn fill_rate(&mut self, p: &[f64]) -> bool {
        let nq = self.quad.len();
        let w = &mut self.ws.w;
        w.iter_mut().for_each(|x| *x = 0.0);
        let mut at_rest = true;
        for (row, &pi) in self.phi.chunks_exact(nq).zip(p) {
            if pi != 0.0 {
                at_rest = false;
                for (x, r) in w.iter_mut().zip(row) {
                    *x += r * pi;
                }
            }
        }
        at_rest
    }

    /// Exact geometry: `M_ij = Int Phi^c_i Phi^c_j + Phi^s_i Phi^s_j` and the seven force terms
    /// of docs/model.md M14, each nested integral turned into a single integral of cumulative ones.
    fn evaluate_exact(&mut self, q: &[f64], p: &[f64], loads: &Loads, with_mass: bool) {
        let (n, nq) = (self.disc.modes, self.quad.len());
        let th1 = self.fill_theta(q);
        let at_rest = self.fill_rate(p);
        let (s1, c1) = th1.sin_cos();
        let ws = &mut self.ws;
        for ((t, s), c) in ws.th.iter().zip(ws.s.iter_mut()).zip(ws.c.iter_mut()) {
            (*s, *c) = sincos(*t);
        }
        // Phi^c_i -> cum_a, Phi^s_i -> cum_b.
        for ((row, ca), cb) in self.phi.chunks_exact(nq).zip(ws.cum_a.chunks_exact_mut(nq)).zip(ws.cum_b.chunks_exact_mut(nq)) {
            for ((t, r), c) in ws.tmp.iter_mut().zip(row).zip(&ws.c) {
                *t = r * c;
            }
            self.quad.cumulative(&ws.tmp, ca);
            for ((t, r), s) in ws.tmp.iter_mut().zip(row).zip(&ws.s) {
                *t = r * s;
            }
            self.quad.cumulative(&ws.tmp, cb);
        }
        self.fill_flow_cumulatives(at_rest);
        let ws = &mut self.ws;
        let weights = &self.quad.weights[..nq];
        if with_mass {
            for i in 0..n {
                let (ai, bi) = (&ws.cum_a[i * nq..(i + 1) * nq], &ws.cum_b[i * nq..(i + 1) * nq]);
                for j in 0..=i {
                    let (aj, bj) = (&ws.cum_a[j * nq..(j + 1) * nq], &ws.cum_b[j * nq..(j + 1) * nq]);
                    let m = dot3(weights, ai, aj) + dot3(weights, bi, bj);
                    ws.mass[(i, j)] = m;
                    ws.mass[(j, i)] = m;
                }
            }
        }
        self.fill_force_coefficients(loads, (s1, c1), false);
        let ws = &mut self.ws;
        let mu = self.params.mu;
        for i in 0..n {
            let (ai, bi, ph) = (&ws.cum_a[i * nq..(i + 1) * nq], &ws.cum_b[i * nq..(i + 1) * nq], &self.phi[i * nq..(i + 1) * nq]);
            let f = dot2(bi, &ws.psi_c) + dot2(ai, &ws.psi_s) + dot2(ph, &ws.tmp);
            ws.force[i] = self.half_lambda_sq[i] * (q[i] + mu * p[i]) + f;
        }
    }

    /// `psi_c = Int_0^xi theta_t^2 cos theta`, `psi_s = Int_0^xi theta_t^2 sin theta` from the
    /// rate `w` and the sin, cos in the workspace (zero at rest).
    pub(super) fn fill_flow_cumulatives(&mut self, at_rest: bool) {
        let ws = &mut self.ws;
        if at_rest {
            ws.psi_c.iter_mut().for_each(|x| *x = 0.0);
            ws.psi_s.iter_mut().for_each(|x| *x = 0.0);
            return;
        }
        for ((t, w), c) in ws.tmp.iter_mut().zip(&ws.w).zip(&ws.c) {
            *t = w * w * c;
        }
        self.quad.cumulative(&ws.tmp, &mut ws.psi_c);
        for ((t, w), s) in ws.tmp.iter_mut().zip(&ws.w).zip(&ws.s) {
            *t = w * w * s;
        }
        self.quad.cumulative(&ws.tmp, &mut ws.psi_s);
    }

    /// Per-node coefficients of the force, times W_k: of Phi^s_i into `psi_c`, of Phi^c_i into
    /// `psi_s`, of phi_i into `tmp` (from `psi_c`, `psi_s` of [`Model::fill_flow_cumulatives`],
    /// `(s1, c1)` the sin and cos of the tip angle); with `inertia`, the inertia residual's
    /// `Int theta_tt sin` (in `cum_b[..Q]`) and `Int theta_tt cos` (in `cum_a[..Q]`) are added.
    pub(super) fn fill_force_coefficients(&mut self, loads: &Loads, (s1, c1): (f64, f64), inertia: bool) {
        let nq = self.quad.len();
        let ws = &mut self.ws;
        let weights = &self.quad.weights[..nq];
        let sb = self.params.beta.sqrt();
        let (cor, jerk) = (2.0 * loads.v * sb, sb * loads.v_rate);
        let (sa, ca) = loads.alpha.sin_cos();
        let (pl, v2, gam) = (loads.p, loads.v * loads.v, self.params.gamma);
        let (s, c, w) = (&ws.s[..nq], &ws.c[..nq], &ws.w[..nq]);
        let (chi, chi_n, gw) = (&self.chi_t[..nq], &self.chi_n[..nq], &self.gravity_weight[..nq]);
        let normal = self.magnet_normal;
        let (g_c, g_s) = (&ws.cum_a[..nq], &ws.cum_b[..nq]);
        let (coef_s, coef_c, coef_phi) = (&mut ws.psi_c[..nq], &mut ws.psi_s[..nq], &mut ws.tmp[..nq]);
        for k in 0..nq {
            let (s, c, w, wk) = (s[k], c[k], w[k], weights[k]);
            let (gs, gc) = if inertia { (g_s[k], g_c[k]) } else { (0.0, 0.0) };
            let cs = coef_s[k] + cor * w * s - jerk * c + gs;
            let cc = -coef_c[k] + cor * w * c + jerk * s + gc;
            // P [chi_t sin(th - alpha) + chi_n cos(th - alpha)] (M14).
            let magnetic =
                if normal { pl * (chi[k] * (s * ca - c * sa) + chi_n[k] * (c * ca + s * sa)) } else { pl * chi[k] * (s * ca - c * sa) };
            coef_phi[k] = wk * (magnetic + v2 * (s1 * c - c1 * s)) + gam * gw[k] * s;
            coef_s[k] = wk * cs;
            coef_c[k] = wk * cc;
        }
    }

    /// Cubic geometry: the exact equation with sin, cos Taylor-expanded and every product
    /// truncated at third order, written with `A_i = Int phi_i`, `B_i = Int phi_i th^2`,
    /// `C_i = Int phi_i th`, `D_i = Int phi_i th^3` (docs/cubic-model.md).
    fn evaluate_cubic(&mut self, q: &[f64], p: &[f64], loads: &Loads, with_mass: bool) {
        let (n, nq) = (self.disc.modes, self.quad.len());
        let th1 = self.fill_theta(q);
        self.fill_rate(p);
        let ws = &mut self.ws;
        let with_jerk = loads.v_rate != 0.0;
        for i in 0..n {
            let row = &self.phi[i * nq..(i + 1) * nq];
            for k in 0..nq {
                ws.tmp[k] = row[k] * ws.th[k] * ws.th[k];
            }
            self.quad.cumulative(&ws.tmp, &mut ws.cum_a[i * nq..(i + 1) * nq]);
            for k in 0..nq {
                ws.tmp[k] = row[k] * ws.th[k];
            }
            self.quad.cumulative(&ws.tmp, &mut ws.cum_b[i * nq..(i + 1) * nq]);
            if with_jerk {
                for k in 0..nq {
                    ws.tmp[k] = row[k] * ws.th[k].powi(3);
                }
                self.quad.cumulative(&ws.tmp, &mut ws.cum_d[i * nq..(i + 1) * nq]);
            }
        }
        for k in 0..nq {
            ws.tmp[k] = ws.w[k] * ws.w[k];
        }
        self.quad.cumulative(&ws.tmp, &mut ws.psi_c);
        for k in 0..nq {
            ws.tmp[k] = ws.w[k] * ws.w[k] * ws.th[k];
        }
        self.quad.cumulative(&ws.tmp, &mut ws.psi_s);
        let weights = &self.quad.weights;
        let a = &self.phi_cum;
        if with_mass {
            for i in 0..n {
                for j in 0..=i {
                    let mut m = 0.0;
                    for k in 0..nq {
                        let (ai, aj) = (a[i * nq + k], a[j * nq + k]);
                        let (bi, bj) = (ws.cum_a[i * nq + k], ws.cum_a[j * nq + k]);
                        let (ci, cj) = (ws.cum_b[i * nq + k], ws.cum_b[j * nq + k]);
                        m += weights[k] * (ai * aj - 0.5 * (ai * bj + bi * aj) + ci * cj);
                    }
                    ws.mass[(i, j)] = m;
                    ws.mass[(j, i)] = m;
                }
            }
        }
        let sb = self.params.beta.sqrt();
        let (cor, jerk) = (2.0 * loads.v * sb, sb * loads.v_rate);
        let (sa, ca) = loads.alpha.sin_cos();
        let (pl, v2, gam, mu) = (loads.p, loads.v * loads.v, self.params.gamma, self.params.mu);
        for i in 0..n {
            let mut f = self.half_lambda_sq[i] * (q[i] + mu * p[i]);
            for k in 0..nq {
                let (th, w, wk) = (ws.th[k], ws.w[k], weights[k]);
                let idx = i * nq + k;
                let coef_c = ws.psi_c[k] + cor * w * th + jerk * (0.5 * th * th - 1.0);
                let coef_a = -ws.psi_s[k] + cor * w * cos2(th) + jerk * sin3(th);
                let coef_b = -0.5 * cor * w - 0.5 * jerk * th;
                let mut g = coef_c * ws.cum_b[idx] + coef_a * a[idx] + coef_b * ws.cum_a[idx];
                if with_jerk {
                    g += jerk / 6.0 * ws.cum_d[idx];
                }
                let magnetic = if self.magnet_normal {
                    pl * (self.chi_t[k] * (sin3(th) * ca - cos2(th) * sa) + self.chi_n[k] * (cos2(th) * ca + sin3(th) * sa))
                } else {
                    pl * self.chi_t[k] * (sin3(th) * ca - cos2(th) * sa)
                };
                let stat = magnetic + v2 * sin3(th1 - th);
                f += wk * (g + self.phi[idx] * stat) + gam * self.gravity_weight[k] * self.phi[idx] * sin3(th);
            }
            ws.force[i] = f;
        }
    }

    /// Solve `M x = b` in place with a Cholesky factorisation of `ws.mass` (never an inverse).
    fn solve_mass_in_place(&mut self, b: &mut DVector<f64>, q: &[f64]) -> Result<(), ModelError> {
        let n = self.disc.modes;
        let m = std::mem::replace(&mut self.ws.mass, DMatrix::zeros(0, 0));
        match Cholesky::new(m) {
            Some(ch) => {
                ch.solve_mut(b);
                self.ws.mass = ch.unpack_dirty();
                Ok(())
            }
            None => {
                self.ws.mass = DMatrix::zeros(n, n);
                Err(ModelError::MassNotPositiveDefinite { max_q: q.iter().fold(0.0, |a: f64, b| a.max(b.abs())) })
            }
        }
    }

    /// Generalised acceleration `q_tt = -M(q)^-1 N(q, p)` (eq. 34); allocation-free.
    pub fn acceleration(&mut self, q: &[f64], p: &[f64], loads: &Loads, qdd: &mut [f64]) -> Result<(), ModelError> {
        self.check_len(q)?;
        self.check_len(p)?;
        self.check_len(qdd)?;
        self.evaluate(q, p, loads, true);
        let mut f = std::mem::replace(&mut self.ws.force, DVector::zeros(0));
        let r = self.solve_mass_in_place(&mut f, q);
        for (a, b) in qdd.iter_mut().zip(f.iter()) {
            *a = -b;
        }
        self.ws.force = f;
        r?;
        self.ws.factor_valid = true;
        self.ws.factor_q.copy_from_slice(q);
        if qdd.iter().any(|x| !x.is_finite()) {
            return Err(ModelError::NonFinite { what: "acceleration" });
        }
        Ok(())
    }

    /// The mass matrix `M(q)` in Gram form (docs/model.md M12; equals the paper's eq. 32a).
    pub fn mass_matrix(&mut self, q: &[f64]) -> Result<DMatrix<f64>, ModelError> {
        self.check_len(q)?;
        let zero = vec![0.0; q.len()];
        self.evaluate(q, &zero, &Loads::default(), true);
        Ok(self.ws.mass.clone())
    }

    /// The lower Cholesky factor L of `M(q) = L L^T` (upper triangle unspecified): the one the
    /// last `acceleration` made if it was at this q (no work), else assembled and factored.
    pub fn mass_cholesky(&mut self, q: &[f64]) -> Result<DMatrix<f64>, ModelError> {
        self.check_len(q)?;
        if !(self.ws.factor_valid && self.ws.factor_q == q) {
            let m = self.mass_matrix(q)?;
            let ch =
                Cholesky::new(m).ok_or(ModelError::MassNotPositiveDefinite { max_q: q.iter().fold(0.0, |a: f64, b| a.max(b.abs())) })?;
            return Ok(ch.unpack_dirty());
        }
        Ok(self.ws.mass.clone())
    }

    /// The generalised force vector `N(q, p; loads)` (docs/model.md M14; paper eq. 32b plus the dv/dtau term).
    pub fn generalized_forces(&mut self, q: &[f64], p: &[f64], loads: &Loads) -> Result<DVector<f64>, ModelError> {
        self.check_len(q)?;
        self.check_len(p)?;
        self.evaluate(q, p, loads, false);
        Ok(self.ws.force.clone())
    }

    /// Momentum change of a jump `dv` of the flow between steps: `M Delta p = -sqrt(beta) dv g(q)`,
    /// `g_i = Int [Phi^c_i sin th - Phi^s_i cos th]` (docs/model.md M26); updates p.
    pub fn apply_flow_jump(&mut self, q: &[f64], p: &mut [f64], dv: f64) -> Result<(), ModelError> {
        self.check_len(q)?;
        self.check_len(p)?;
        if dv == 0.0 {
            return Ok(());
        }
        // g is the coefficient of sqrt(beta) dv/dtau in N: N(loads with v_rate = 1) - N(v_rate = 0), at p = 0.
        let zero = vec![0.0; q.len()];
        let unit = Loads { v_rate: 1.0, ..Loads::default() };
        self.evaluate(q, &zero, &unit, true);
        let mut g = self.ws.force.clone();
        self.evaluate(q, &zero, &Loads::default(), false);
        g -= &self.ws.force;
        // g now holds sqrt(beta) * g_i; M Delta p = -dv * that.
        g *= -dv;
        self.solve_mass_in_place(&mut g, q)?;
        for (pi, d) in p.iter_mut().zip(g.iter()) {
            *pi += d;
        }
        Ok(())
    }

    /// Mechanical energy `1/2 p^T M p + bending + gravity + magnetic` of the exact model
    /// (conserved when mu = 0 and v = 0), zero for the straight pipe at rest.
    pub fn energy(&mut self, q: &[f64], p: &[f64], loads: &Loads) -> Result<f64, ModelError> {
        let m = self.mass_matrix(q)?;
        let pv = DVector::from_column_slice(p);
        let kinetic = 0.5 * pv.dot(&(&m * &pv));
        let bending: f64 = q.iter().zip(&self.half_lambda_sq).map(|(qi, h)| 0.5 * h * qi * qi).sum();
        self.fill_theta(q);
        let nq = self.quad.len();
        let (sa, ca) = loads.alpha.sin_cos();
        let mut potential = 0.0;
        for k in 0..nq {
            let (s, c) = sincos(self.ws.th[k]);
            potential += self.params.gamma * self.gravity_weight[k] * (1.0 - c);
            // -P [chi_t (cos(th - alpha) - cos alpha) - chi_n (sin(th - alpha) + sin alpha)] (M31).
            if self.magnet_normal {
                let (ct, cn) = (self.chi_t[k], self.chi_n[k]);
                potential -= loads.p * self.quad.weights[k] * (ct * ((c * ca + s * sa) - ca) - cn * ((s * ca - c * sa) + sa));
            } else {
                potential -= loads.p * self.quad.weights[k] * self.chi_t[k] * ((c * ca + s * sa) - ca);
            }
        }
        Ok(kinetic + bending + potential)
    }
}
