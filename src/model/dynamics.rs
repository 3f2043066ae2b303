//! Mass matrix (Gram form) and generalised forces of the discretised equation of motion
//! `M(q) q_tt + N(q, p; v, dv/dtau, P, alpha) = 0` (docs/model.md, M9-M14;
//! paper eq. 31-34), for the exact and the cubic-Taylor geometry.

use nalgebra::{DMatrix, DVector};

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

/// Whether the cached sin and cos of alpha are of another angle.
#[inline(always)]
fn ws_alpha_stale(ws: &super::Workspace, alpha: f64) -> bool {
    ws.alpha_trig.0.to_bits() != alpha.to_bits()
}

/// The exact model's integrands at every node (node-major, [`super::Workspace::integrands`]):
/// `phi_i cos th`, `phi_i sin th`, `th_t^2 cos th`, `th_t^2 sin th`. `N` is the number of modes
/// at compile time (0: the run-time `n`), so that the short loops over the modes unroll.
#[inline(always)]
fn fill_integrands<const N: usize>(n: usize, phi_nodes: &[f64], ws: &mut super::Workspace) {
    let n = if N > 0 { N } else { n };
    let m = 2 * n + 2;
    for (((f, row), &c), (&s, &w)) in
        ws.integrands.chunks_exact_mut(m).zip(phi_nodes.chunks_exact(n)).zip(&ws.c).zip(ws.s.iter().zip(&ws.w))
    {
        let (row, f) = (&row[..n], &mut f[..m]);
        for i in 0..n {
            f[i] = row[i] * c;
            f[n + i] = row[i] * s;
        }
        f[2 * n] = w * w * c;
        f[2 * n + 1] = w * w * s;
    }
}

/// The mass matrix `M = sum_k W_k (a_k a_k^T + b_k b_k^T)` (a_k = Phi^c(xi_k), b_k =
/// Phi^s(xi_k); M12) into `ws.mass` if `with_mass`, and `force += sum_k Phi^s coef_s + Phi^c
/// coef_c + phi coef_phi` (the coefficients of [`Model::fill_force_coefficients`], M14), in one
/// pass over the nodes. `N` as in [`fill_integrands`].
#[inline(always)]
fn assemble<const N: usize>(n: usize, phi_nodes: &[f64], weights: &[f64], ws: &mut super::Workspace, with_mass: bool) {
    let n = if N > 0 { N } else { n };
    let m = 2 * n + 2;
    let force = &mut ws.force.as_mut_slice()[..n];
    let coefficients = ws.psi_c.iter().zip(&ws.psi_s).zip(&ws.tmp);
    for ((g, row), ((&cs, &cc), &cp)) in ws.cumulatives.chunks_exact(m).zip(phi_nodes.chunks_exact(n)).zip(coefficients) {
        let (a, b, row) = (&g[..n], &g[n..2 * n], &row[..n]);
        for i in 0..n {
            force[i] += b[i] * cs + a[i] * cc + row[i] * cp;
        }
    }
    if with_mass && N == 0 {
        mass_tiles(n, &ws.cumulatives, weights, ws.mass.as_mut_slice());
    } else if with_mass {
        // The lower triangle, column by column (column-major) in a local array, then mirrored.
        let mut local = [0.0f64; 64];
        let acc = &mut local[..n * n];
        for (g, &wk) in ws.cumulatives.chunks_exact(m).zip(weights) {
            let (a, b) = (&g[..n], &g[n..2 * n]);
            for (j, col) in acc.chunks_exact_mut(n).enumerate() {
                let (wa, wb) = (wk * a[j], wk * b[j]);
                for ((x, ai), bi) in col[j..].iter_mut().zip(&a[j..]).zip(&b[j..]) {
                    *x += wa * ai + wb * bi;
                }
            }
        }
        let mass = &mut ws.mass.as_mut_slice()[..n * n];
        for j in 0..n {
            mass[j * n + j] = acc[j * n + j];
            for i in j + 1..n {
                mass[j * n + i] = acc[j * n + i];
                mass[i * n + j] = acc[j * n + i];
            }
        }
    }
}

/// The mass matrix of [`assemble`] for many modes: `M_ij = sum_k W_k (a_ki a_kj + b_ki b_kj)`
/// by tiles of 2 rows x 4 columns reduced over the nodes (the long axis), the lower triangle,
/// then mirrored; column-major `mass`.
#[inline(always)]
fn mass_tiles(n: usize, cumulatives: &[f64], weights: &[f64], mass: &mut [f64]) {
    let m = 2 * n + 2;
    let entry = |i: usize, j: usize| -> f64 {
        cumulatives.chunks_exact(m).zip(weights).map(|(g, wk)| wk * (g[i] * g[j] + g[n + i] * g[n + j])).sum()
    };
    let mut j0 = 0;
    while j0 < n {
        if j0 + 4 <= n {
            let mut i0 = j0;
            while i0 + 2 <= n {
                let mut acc = [[0.0f64; 4]; 2];
                for (g, &wk) in cumulatives.chunks_exact(m).zip(weights) {
                    let aj: &[f64; 4] = g[j0..j0 + 4].try_into().expect("4 columns");
                    let bj: &[f64; 4] = g[n + j0..n + j0 + 4].try_into().expect("4 columns");
                    for (r, row) in acc.iter_mut().enumerate() {
                        let (wa, wb) = (wk * g[i0 + r], wk * g[n + i0 + r]);
                        for c in 0..4 {
                            row[c] += wa * aj[c] + wb * bj[c];
                        }
                    }
                }
                for (r, row) in acc.iter().enumerate() {
                    for (c, &x) in row.iter().enumerate() {
                        if i0 + r >= j0 + c {
                            mass[(j0 + c) * n + i0 + r] = x;
                        }
                    }
                }
                i0 += 2;
            }
            if i0 < n {
                for j in j0..j0 + 4 {
                    mass[j * n + i0] = entry(i0, j);
                }
            }
        } else {
            for j in j0..n {
                for i in j..n {
                    mass[j * n + i] = entry(i, j);
                }
            }
        }
        j0 += 4;
    }
    for j in 0..n {
        for i in j + 1..n {
            mass[i * n + j] = mass[j * n + i];
        }
    }
}

/// Cholesky factorisation `A = L L^T` in place of the column-major n x n `a` (its lower
/// triangle; the strict upper one is left as it was); false unless A is positive definite.
pub(crate) fn cholesky_in_place(a: &mut [f64], n: usize) -> bool {
    match n {
        1 => cholesky_columns::<1>(a, n),
        2 => cholesky_columns::<2>(a, n),
        3 => cholesky_columns::<3>(a, n),
        4 => cholesky_columns::<4>(a, n),
        5 => cholesky_columns::<5>(a, n),
        6 => cholesky_columns::<6>(a, n),
        7 => cholesky_columns::<7>(a, n),
        8 => cholesky_columns::<8>(a, n),
        _ => cholesky_columns::<0>(a, n),
    }
}

/// Solve `L L^T x = b` in place with the lower factor of [`cholesky_in_place`].
pub(crate) fn cholesky_solve(l: &[f64], n: usize, b: &mut [f64]) {
    match n {
        1 => cholesky_solve_columns::<1>(l, n, b),
        2 => cholesky_solve_columns::<2>(l, n, b),
        3 => cholesky_solve_columns::<3>(l, n, b),
        4 => cholesky_solve_columns::<4>(l, n, b),
        5 => cholesky_solve_columns::<5>(l, n, b),
        6 => cholesky_solve_columns::<6>(l, n, b),
        7 => cholesky_solve_columns::<7>(l, n, b),
        8 => cholesky_solve_columns::<8>(l, n, b),
        _ => cholesky_solve_columns::<0>(l, n, b),
    }
}

/// [`cholesky_in_place`], column j less the axpys of the columns before it; `N` is n at compile
/// time (0: the run-time `n`), so that the short loops unroll.
#[inline(always)]
fn cholesky_columns<const N: usize>(a: &mut [f64], n: usize) -> bool {
    let n = if N > 0 { N } else { n };
    let a = &mut a[..n * n];
    for j in 0..n {
        let (done, rest) = a.split_at_mut(j * n);
        let col = &mut rest[..n];
        for lk in done.chunks_exact(n) {
            let ljk = lk[j];
            for (x, l) in col[j..].iter_mut().zip(&lk[j..]) {
                *x -= ljk * l;
            }
        }
        let d = col[j];
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        col[j] = d;
        let inv = 1.0 / d;
        for x in &mut col[j + 1..] {
            *x *= inv;
        }
    }
    true
}

/// [`cholesky_solve`]; `N` as in [`cholesky_columns`].
#[inline(always)]
fn cholesky_solve_columns<const N: usize>(l: &[f64], n: usize, b: &mut [f64]) {
    let n = if N > 0 { N } else { n };
    let (l, b) = (&l[..n * n], &mut b[..n]);
    for (j, col) in l.chunks_exact(n).enumerate() {
        b[j] /= col[j];
        let bj = b[j];
        for (x, lij) in b[j + 1..].iter_mut().zip(&col[j + 1..]) {
            *x -= lij * bj;
        }
    }
    for (j, col) in l.chunks_exact(n).enumerate().rev() {
        let dot: f64 = col[j + 1..].iter().zip(&b[j + 1..]).map(|(a, x)| a * x).sum();
        b[j] = (b[j] - dot) / col[j];
    }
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
    #[inline(always)]
    pub(super) fn fill_rate(&mut self, p: &[f64]) -> bool {
        let nq = self.quad.len();
        let w = &mut self.ws.w;
        let mut rows = self.phi.chunks_exact(nq).zip(p);
        let mut at_rest = true;
        if let Some((row, &p0)) = rows.next() {
            at_rest = p0 == 0.0;
            for (x, r) in w.iter_mut().zip(row) {
                *x = r * p0;
            }
        }
        for (row, &pi) in rows {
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
    /// of docs/model.md M14, each nested integral turned into a single integral of cumulative
    /// ones; the 2N + 2 cumulative integrals (M13) in one pass, node-major.
    fn evaluate_exact(&mut self, q: &[f64], p: &[f64], loads: &Loads, with_mass: bool) {
        #[cfg(target_arch = "x86_64")]
        if self.quad.kernels == super::quadrature::Kernels::Avx {
            // SAFETY: `kernels` is Avx only where the CPU has AVX (`Kernels::detect`).
            return unsafe { self.evaluate_exact_avx(q, p, loads, with_mass) };
        }
        self.evaluate_exact_any(q, p, loads, with_mass)
    }

    /// [`Model::evaluate_exact`] compiled for AVX: the same operations in the same order on
    /// four lanes instead of two (no fused multiply-add), so bit-identical results.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn evaluate_exact_avx(&mut self, q: &[f64], p: &[f64], loads: &Loads, with_mass: bool) {
        self.evaluate_exact_any(q, p, loads, with_mass)
    }

    /// The body of [`Model::evaluate_exact`].
    #[inline(always)]
    fn evaluate_exact_any(&mut self, q: &[f64], p: &[f64], loads: &Loads, with_mass: bool) {
        let n = self.disc.modes;
        let m = 2 * n + 2;
        let th1 = self.fill_theta(q);
        self.fill_rate(p);
        let (s1, c1) = super::trig::sincos_one(th1);
        let ws = &mut self.ws;
        super::trig::sincos_all_any(&ws.th, &mut ws.s, &mut ws.c);
        match n {
            1 => fill_integrands::<1>(n, &self.phi_nodes, ws),
            2 => fill_integrands::<2>(n, &self.phi_nodes, ws),
            3 => fill_integrands::<3>(n, &self.phi_nodes, ws),
            4 => fill_integrands::<4>(n, &self.phi_nodes, ws),
            5 => fill_integrands::<5>(n, &self.phi_nodes, ws),
            6 => fill_integrands::<6>(n, &self.phi_nodes, ws),
            7 => fill_integrands::<7>(n, &self.phi_nodes, ws),
            8 => fill_integrands::<8>(n, &self.phi_nodes, ws),
            _ => fill_integrands::<0>(n, &self.phi_nodes, ws),
        }
        self.quad.cumulative_columns(&ws.integrands, &mut ws.cumulatives, m);
        self.fill_force_coefficients(loads, (s1, c1), false, Some(m));
        let ws = &mut self.ws;
        let mu = self.params.mu;
        for ((f, h), (qi, pi)) in ws.force.as_mut_slice().iter_mut().zip(&self.half_lambda_sq).zip(q.iter().zip(p)) {
            *f = h * (qi + mu * pi);
        }
        self.assemble_all(with_mass);
    }

    /// The mass matrix and the force from the cumulatives and coefficients in the workspace,
    /// for N known at compile time up to 8 ([`assemble`]).
    #[inline(always)]
    fn assemble_all(&mut self, with_mass: bool) {
        let (n, nq) = (self.disc.modes, self.quad.len());
        let (ws, weights) = (&mut self.ws, &self.quad.weights[..nq]);
        match n {
            1 => assemble::<1>(n, &self.phi_nodes, weights, ws, with_mass),
            2 => assemble::<2>(n, &self.phi_nodes, weights, ws, with_mass),
            3 => assemble::<3>(n, &self.phi_nodes, weights, ws, with_mass),
            4 => assemble::<4>(n, &self.phi_nodes, weights, ws, with_mass),
            5 => assemble::<5>(n, &self.phi_nodes, weights, ws, with_mass),
            6 => assemble::<6>(n, &self.phi_nodes, weights, ws, with_mass),
            7 => assemble::<7>(n, &self.phi_nodes, weights, ws, with_mass),
            8 => assemble::<8>(n, &self.phi_nodes, weights, ws, with_mass),
            _ => assemble::<0>(n, &self.phi_nodes, weights, ws, with_mass),
        }
    }

    /// [`Model::assemble_all`] once more on the workspace of the last exact evaluation, in the
    /// model's build of the hot loops (the assembly piece of src/model/floor.rs).
    pub(super) fn reassemble(&mut self) {
        #[cfg(target_arch = "x86_64")]
        if self.quad.kernels == super::quadrature::Kernels::Avx {
            // SAFETY: `kernels` is Avx only where the CPU has AVX (`Kernels::detect`).
            return unsafe { self.reassemble_avx() };
        }
        self.assemble_all(true)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx")]
    unsafe fn reassemble_avx(&mut self) {
        self.assemble_all(true)
    }

    /// `Phi^c_i` (if `sine` is false) or `Phi^s_i` at the nodes, from the last exact evaluation.
    pub(super) fn phi_cumulative(&self, i: usize, sine: bool) -> Vec<f64> {
        let (n, m) = (self.disc.modes, 2 * self.disc.modes + 2);
        let col = if sine { n + i } else { i };
        self.ws.cumulatives.chunks_exact(m).map(|g| g[col]).collect()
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
    /// `psi_s`, of phi_i into `tmp` (from `Psi^c`, `Psi^s`: those of
    /// [`Model::fill_flow_cumulatives`] in `psi_c`, `psi_s`, or with `flow_columns = Some(m)`
    /// columns 2N and 2N + 1 of the m-wide node-major `cumulatives`; `(s1, c1)` the sin and cos
    /// of the tip angle); with `inertia`, the inertia residual's `Int theta_tt sin` (in
    /// `cum_b[..Q]`) and `Int theta_tt cos` (in `cum_a[..Q]`) are added.
    #[inline(always)]
    pub(super) fn fill_force_coefficients(&mut self, loads: &Loads, (s1, c1): (f64, f64), inertia: bool, flow_columns: Option<usize>) {
        let nq = self.quad.len();
        let n = self.disc.modes;
        if ws_alpha_stale(&self.ws, loads.alpha) {
            self.ws.alpha_trig = (loads.alpha, loads.alpha.sin_cos());
        }
        let ws = &mut self.ws;
        let weights = &self.quad.weights[..nq];
        let sb = self.params.beta.sqrt();
        let (cor, jerk) = (2.0 * loads.v * sb, sb * loads.v_rate);
        let (sa, ca) = ws.alpha_trig.1;
        let (pl, v2, gam) = (loads.p, loads.v * loads.v, self.params.gamma);
        let (s, c, w) = (&ws.s[..nq], &ws.c[..nq], &ws.w[..nq]);
        let (chi, chi_n, gw) = (&self.chi_t[..nq], &self.chi_n[..nq], &self.gravity_weight[..nq]);
        let normal = self.magnet_normal;
        let (g_c, g_s) = (&ws.cum_a[..nq], &ws.cum_b[..nq]);
        let (coef_s, coef_c, coef_phi) = (&mut ws.psi_c[..nq], &mut ws.psi_s[..nq], &mut ws.tmp[..nq]);
        let cumulatives = &ws.cumulatives;
        for k in 0..nq {
            let (s, c, w, wk) = (s[k], c[k], w[k], weights[k]);
            let (gs, gc) = if inertia { (g_s[k], g_c[k]) } else { (0.0, 0.0) };
            let (psi_c, psi_s) = match flow_columns {
                Some(m) => (cumulatives[k * m + 2 * n], cumulatives[k * m + 2 * n + 1]),
                None => (coef_s[k], coef_c[k]),
            };
            let cs = psi_c + cor * w * s - jerk * c + gs;
            let cc = -psi_s + cor * w * c + jerk * s + gc;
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

    /// Solve `M x = b` in place with a Cholesky factorisation of `ws.mass` (never an inverse),
    /// leaving the lower factor L in `ws.mass`.
    fn solve_mass_in_place(&mut self, b: &mut DVector<f64>, q: &[f64]) -> Result<(), ModelError> {
        let n = self.disc.modes;
        if !cholesky_in_place(self.ws.mass.as_mut_slice(), n) {
            self.ws.mass.fill(0.0);
            return Err(ModelError::MassNotPositiveDefinite { max_q: q.iter().fold(0.0, |a: f64, b| a.max(b.abs())) });
        }
        cholesky_solve(self.ws.mass.as_slice(), n, b.as_mut_slice());
        Ok(())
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
            // The same factorisation as `acceleration`'s, so that the factor never depends on
            // which of the two made it.
            let mut m = self.mass_matrix(q)?;
            if !cholesky_in_place(m.as_mut_slice(), q.len()) {
                return Err(ModelError::MassNotPositiveDefinite { max_q: q.iter().fold(0.0, |a: f64, b| a.max(b.abs())) });
            }
            return Ok(m);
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

#[cfg(test)]
mod tests {
    use super::super::{Discretisation, Params};
    use super::*;

    /// The AVX build of the exact model's evaluation (where the CPU has it) and the portable one
    /// give the same bits: the same operations in the same order, on wider lanes.
    #[test]
    fn every_instruction_set_gives_the_same_bits() {
        for (n, segments) in [(1usize, 1u32), (3, 1), (3, 3), (8, 1), (9, 2), (12, 1), (24, 1)] {
            let mut m = Model::new(Params { segments, ..Params::PAPER }, Discretisation::for_modes(n), Fidelity::Exact).unwrap();
            let q: Vec<f64> = (1..=n).map(|r| 0.9 * (-0.6f64).powi(r as i32)).collect();
            let p: Vec<f64> = (1..=n).map(|r| 4.0 / (r * r) as f64).collect();
            let loads = Loads { v_rate: 0.3, ..Loads::steady(7.0, -12.0, 2.2) };
            m.evaluate_exact(&q, &p, &loads, true);
            let (force, mass, cum) = (m.ws.force.clone(), m.ws.mass.clone(), m.ws.cumulatives.clone());
            m.ws.force.fill(f64::NAN);
            m.ws.mass.fill(f64::NAN);
            assert_eq!(m.set_kernels(super::super::quadrature::Kernels::Portable), super::super::quadrature::Kernels::Portable);
            m.evaluate_exact(&q, &p, &loads, true);
            let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(force.as_slice()), bits(m.ws.force.as_slice()), "N = {n}, S = {segments}: force");
            assert_eq!(bits(mass.as_slice()), bits(m.ws.mass.as_slice()), "N = {n}, S = {segments}: mass");
            let mut again = vec![0.0; cum.len()];
            m.quad.cumulative_columns(&m.ws.integrands, &mut again, 2 * n + 2);
            assert_eq!(bits(&cum), bits(&again), "N = {n}, S = {segments}: cumulatives");
            // The inertia residual, M d and the single cumulatives (Radau's Newton, the Jacobian).
            let a: Vec<f64> = (1..=n).map(|r| -2.0 / r as f64).collect();
            let residual_in = |m: &mut Model| {
                let (mut r, mut md) = (vec![0.0; n], vec![0.0; n]);
                m.inertia_residual(&q, &p, &a, &loads, &mut r).unwrap();
                m.mass_times(&q, &p, &mut md).unwrap();
                let (mut c, mut t) = (vec![0.0; m.quad.len()], vec![0.0; m.quad.len()]);
                m.quad.cumulative(&m.ws.th.clone(), &mut c);
                m.quad.cumulative_transpose(&m.ws.th.clone(), &mut t);
                [r, md, c, t].concat()
            };
            let portable = residual_in(&mut m);
            m.set_kernels(super::super::quadrature::Kernels::Avx);
            assert_eq!(bits(&portable), bits(&residual_in(&mut m)), "N = {n}, S = {segments}: residual, M d, cumulatives");
        }
    }

    /// The factorisation solves M x = b to rounding and refuses an indefinite matrix.
    #[test]
    fn cholesky_solves_and_refuses_indefinite_matrices() {
        for n in [1usize, 3, 8, 9, 13] {
            // A = B B^T + n I, symmetric positive definite.
            let b: Vec<f64> = (0..n * n).map(|k| ((k * 37) % 11) as f64 / 5.0 - 1.0).collect();
            let mut a = vec![0.0; n * n];
            for i in 0..n {
                for j in 0..n {
                    a[j * n + i] = (0..n).map(|k| b[k * n + i] * b[k * n + j]).sum::<f64>() + if i == j { n as f64 } else { 0.0 };
                }
            }
            let x: Vec<f64> = (0..n).map(|i| 1.0 + i as f64).collect();
            let mut rhs: Vec<f64> = (0..n).map(|i| (0..n).map(|j| a[j * n + i] * x[j]).sum()).collect();
            let mut l = a.clone();
            assert!(cholesky_in_place(&mut l, n));
            cholesky_solve(&l, n, &mut rhs);
            for i in 0..n {
                assert!((rhs[i] - x[i]).abs() <= 1e-12 * x[i], "n = {n}: x_{i} = {} against {}", rhs[i], x[i]);
            }
            let mut indefinite = a.clone();
            indefinite[(n - 1) * n + n - 1] = -1.0;
            assert!(!cholesky_in_place(&mut indefinite, n), "n = {n}");
        }
    }
}
