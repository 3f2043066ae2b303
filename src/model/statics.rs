//! Static equilibria (paper eq. 25-26), `K(q) = 0` with
//! `K_i(q) = (lambda_i^2/2) q_i + P Int phi_i [chi_t sin(th - alpha) + chi_n cos(th - alpha)] +
//! gamma Int (1-xi) phi_i sin th + v^2 Int phi_i sin(th(1) - th)` (docs/model.md M19), solved by Newton's method with the analytic Jacobian and
//! continuation in (v, P) from the straight pipe.

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use super::dynamics::{cos2, sin3, sincos};
use super::{Fidelity, Loads, Model, ModelError};

/// Why a static solve failed; never a silent answer.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StaticsError {
    #[error(transparent)]
    Model(#[from] ModelError),
    /// Newton's method did not reduce the residual below tolerance.
    #[error(
        "Newton's method did not converge for v = {v}, P = {p}, alpha = {alpha}: residual {residual:.3e} after {iterations} iterations"
    )]
    NoConvergence { v: f64, p: f64, alpha: f64, residual: f64, iterations: usize },
    /// Continuation from the straight pipe stalled before reaching the requested loads.
    #[error("continuation from the straight pipe stalled at {reached:.4} of the way to v = {v}, P = {p}")]
    ContinuationStalled { v: f64, p: f64, reached: f64 },
}

/// A converged static equilibrium.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticSolution {
    /// Generalised coordinates q^s.
    pub q: Vec<f64>,
    /// Max-norm of K(q^s).
    pub residual: f64,
    /// Newton iterations of the last solve.
    pub iterations: usize,
    /// `dK/dq` at q^s (the stiffness matrix K^d of the stability problem).
    pub stiffness: DMatrix<f64>,
}

/// Options of the Newton iteration.
#[derive(Debug, Clone, Copy)]
pub struct NewtonOptions {
    /// Absolute tolerance on the max-norm of K(q).
    pub tolerance: f64,
    /// Iteration limit of one solve.
    pub max_iterations: usize,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions { tolerance: 1e-12, max_iterations: 40 }
    }
}

impl Model {
    /// The static residual `K(q)` (eq. 26) and, if asked, its Jacobian `dK/dq`, which is the
    /// stiffness matrix `K^d` of the stability problem (docs/model.md, M20).
    pub fn static_residual(&mut self, q: &[f64], loads: &Loads, jacobian: Option<&mut DMatrix<f64>>) -> Result<DVector<f64>, ModelError> {
        self.check_len(q)?;
        let (n, nq) = (self.disc.modes, self.quad.len());
        let th1 = self.fill_theta(q);
        let exact = self.fidelity == Fidelity::Exact;
        let (sa, ca) = loads.alpha.sin_cos();
        let (pl, v2, gam) = (loads.p, loads.v * loads.v, self.params.gamma);
        let (s1, c1) = th1.sin_cos();
        // f_k: force density times W_k; g_k: its derivative along theta; h_k: follower derivative.
        let ws = &mut self.ws;
        for k in 0..nq {
            let th = ws.th[k];
            let wk = self.quad.weights[k];
            let gw = self.gravity_weight[k];
            let (ct, cn) = (self.chi_t[k], self.chi_n[k]);
            let (f, g, h) = if exact {
                let (s, c) = sincos(th);
                let (f, g) = if self.magnet_normal {
                    // chi_t sin(th - alpha) + chi_n cos(th - alpha) and its derivative in th.
                    let (sin_d, cos_d) = (s * ca - c * sa, c * ca + s * sa);
                    (
                        wk * (pl * (ct * sin_d + cn * cos_d) + v2 * (s1 * c - c1 * s)) + gam * gw * s,
                        wk * pl * (ct * cos_d - cn * sin_d) + gam * gw * c,
                    )
                } else {
                    (
                        wk * (pl * ct * (s * ca - c * sa) + v2 * (s1 * c - c1 * s)) + gam * gw * s,
                        wk * pl * ct * (c * ca + s * sa) + gam * gw * c,
                    )
                };
                (f, g, wk * v2 * (c1 * c + s1 * s))
            } else {
                let (f, g) = if self.magnet_normal {
                    // The same with sin, cos of th truncated (sin3, cos2) and their derivatives.
                    let (sin_d, cos_d) = (sin3(th) * ca - cos2(th) * sa, cos2(th) * ca + sin3(th) * sa);
                    let (dsin_d, dcos_d) = (cos2(th) * ca + th * sa, -th * ca + cos2(th) * sa);
                    let f = wk * (pl * (ct * sin_d + cn * cos_d) + v2 * sin3(th1 - th)) + gam * gw * sin3(th);
                    (f, wk * pl * (ct * dsin_d + cn * dcos_d) + gam * gw * cos2(th))
                } else {
                    let f = wk * (pl * ct * (sin3(th) * ca - cos2(th) * sa) + v2 * sin3(th1 - th)) + gam * gw * sin3(th);
                    (f, wk * pl * ct * (cos2(th) * ca + th * sa) + gam * gw * cos2(th))
                };
                (f, g, wk * v2 * cos2(th1 - th))
            };
            ws.s[k] = f;
            ws.c[k] = g;
            ws.w[k] = h;
        }
        let mut k_vec = DVector::zeros(n);
        for i in 0..n {
            k_vec[i] = self.half_lambda_sq[i] * q[i] + super::dynamics::dot2(&self.phi[i * nq..(i + 1) * nq], &ws.s[..nq]);
        }
        if let Some(jac) = jacobian {
            if jac.nrows() != n || jac.ncols() != n {
                *jac = DMatrix::zeros(n, n);
            }
            // The symmetric part Int phi_i phi_j (g - h) once per pair, then the follower's
            // Int phi_i h phi_j(1) and the bending term.
            for (t, (g, h)) in ws.tmp.iter_mut().zip(ws.c.iter().zip(&ws.w)) {
                *t = g - h;
            }
            for i in 0..n {
                let pi = &self.phi[i * nq..(i + 1) * nq];
                for j in 0..=i {
                    let pj = &self.phi[j * nq..(j + 1) * nq];
                    let a = super::dynamics::dot3(&ws.tmp[..nq], pi, pj);
                    jac[(i, j)] = a;
                    jac[(j, i)] = a;
                }
            }
            for i in 0..n {
                // Int phi_i h: multiplies phi_j(1).
                let hi = super::dynamics::dot2(&self.phi[i * nq..(i + 1) * nq], &ws.w[..nq]);
                for j in 0..n {
                    jac[(i, j)] += hi * self.phi_tip[j];
                }
                jac[(i, i)] += self.half_lambda_sq[i];
            }
        }
        if k_vec.iter().any(|x| !x.is_finite()) {
            return Err(ModelError::NonFinite { what: "static residual" });
        }
        Ok(k_vec)
    }

    /// Newton's method from `start` at fixed loads, with a backtracking line search.
    pub fn newton_static(&mut self, loads: &Loads, start: &[f64], opts: NewtonOptions) -> Result<StaticSolution, StaticsError> {
        loads.validate().map_err(ModelError::from)?;
        let n = self.disc.modes;
        let mut q = start.to_vec();
        let mut jac = DMatrix::zeros(n, n);
        let mut r = self.static_residual(&q, loads, Some(&mut jac))?;
        let mut norm = r.amax();
        for it in 0..opts.max_iterations {
            if norm <= opts.tolerance {
                return Ok(StaticSolution { q, residual: norm, iterations: it, stiffness: jac });
            }
            let Some(dq) = jac.clone().lu().solve(&(-&r)) else {
                break;
            };
            let mut step = 1.0;
            let mut accepted = false;
            // The full Newton step is evaluated with its Jacobian (kept if the step is accepted,
            // as it is almost always); damped trials without.
            let mut full_step_jacobian = None;
            for _ in 0..30 {
                let trial: Vec<f64> = q.iter().zip(dq.iter()).map(|(a, d)| a + step * d).collect();
                let mut jt = (step == 1.0).then(|| DMatrix::zeros(n, n));
                if let Ok(rt) = self.static_residual(&trial, loads, jt.as_mut()) {
                    let nt = rt.amax();
                    if nt < norm || nt <= opts.tolerance {
                        q = trial;
                        accepted = true;
                        full_step_jacobian = jt.map(|j| (rt, j));
                        break;
                    }
                }
                step *= 0.5;
            }
            if !accepted {
                // At the rounding floor the residual no longer decreases: accept if tiny.
                if norm <= 1e3 * opts.tolerance {
                    return Ok(StaticSolution { q, residual: norm, iterations: it, stiffness: jac });
                }
                return Err(StaticsError::NoConvergence { v: loads.v, p: loads.p, alpha: loads.alpha, residual: norm, iterations: it });
            }
            match full_step_jacobian {
                Some((rt, jt)) => (r, jac) = (rt, jt),
                None => r = self.static_residual(&q, loads, Some(&mut jac))?,
            }
            norm = r.amax();
        }
        if norm <= opts.tolerance {
            return Ok(StaticSolution { q, residual: norm, iterations: opts.max_iterations, stiffness: jac });
        }
        Err(StaticsError::NoConvergence { v: loads.v, p: loads.p, alpha: loads.alpha, residual: norm, iterations: opts.max_iterations })
    }

    /// A static equilibrium on the branch that starts at the straight pipe: continuation in
    /// (v, P) from (0, 0), where q = 0 is exact; `warm` (a nearby equilibrium) is tried first.
    /// It may be unstable: the equilibrium of the inputs is the branch rule's
    /// ([`Model::path_equilibrium`](super::branches), docs/physics.md "Branches of equilibria").
    pub fn static_equilibrium(&mut self, loads: &Loads, warm: Option<&[f64]>) -> Result<StaticSolution, StaticsError> {
        let loads = Loads { v_rate: 0.0, ..*loads };
        loads.validate().map_err(ModelError::from)?;
        let opts = NewtonOptions::default();
        if let Some(w) = warm {
            self.check_len(w)?;
            if let Ok(sol) = self.newton_static(&loads, w, opts) {
                return Ok(sol);
            }
        }
        let n = self.disc.modes;
        let mut q = vec![0.0; n];
        let mut prev: Option<(f64, Vec<f64>)> = None;
        let (mut s, mut ds) = (0.0f64, 1.0f64);
        let mut solves = 0;
        while s < 1.0 {
            let s_next = (s + ds).min(1.0);
            let at = Loads { v: s_next * loads.v, p: s_next * loads.p, ..loads };
            // Secant predictor along the path.
            let guess: Vec<f64> = match &prev {
                Some((sp, qp)) if s > *sp => q.iter().zip(qp).map(|(a, b)| a + (a - b) * (s_next - s) / (s - sp)).collect(),
                _ => q.clone(),
            };
            solves += 1;
            match self.newton_static(&at, &guess, opts) {
                Ok(sol) => {
                    prev = Some((s, std::mem::replace(&mut q, sol.q)));
                    s = s_next;
                    if s >= 1.0 {
                        return Ok(StaticSolution { q, residual: sol.residual, iterations: sol.iterations, stiffness: sol.stiffness });
                    }
                    ds = (ds * 2.0).min(1.0);
                }
                Err(StaticsError::Model(e)) => return Err(e.into()),
                Err(_) => {
                    ds *= 0.5;
                    if ds < 1e-5 || solves > 2000 {
                        return Err(StaticsError::ContinuationStalled { v: loads.v, p: loads.p, reached: s });
                    }
                }
            }
        }
        unreachable!("the loop returns once s reaches 1")
    }
}
