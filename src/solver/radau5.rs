//! Radau IIA of order 5 (3 stages, stiffly accurate, L-stable), after Hairer & Wanner,
//! Solving ODEs II, IV.8 (the RADAU5 code) and SciPy's `Radau`: the collocation system is
//! solved by simplified Newton iterations in the eigenbasis of the Butcher matrix (one real
//! and one complex n x n LU per step size; n/2 x n/2 for second-order systems, as RADAU5 does
//! with M1 = n/2), with the Jacobian from [`OdeSystem::jacobian`] or
//! forward differences, reused across steps while Newton converges fast; the error is
//! estimated with Hairer's embedded third-order formula filtered through the real LU, and
//! the step follows Gustafsson's predictive controller.
//!
//! Between calls the integrator stays warm: besides the last step and the controller memory
//! of [`IntegratorState`], its [`NewtonMemory`] keeps the Jacobian, the step size its LU
//! factors were made for, the contraction estimate and the collocation polynomial of the last
//! step (the next Newton start). The factors themselves stay in the [`Workspace`] and are
//! reused when they were made from that Jacobian and step size; after a restore into another
//! integrator they are made again from them, bit-identically, so a restored state continues
//! exactly like the original run.

use nalgebra::{linalg::Cholesky, linalg::LU, Complex, DMatrix, DVector, Dyn};

use serde::{Deserialize, Serialize};

use super::{
    eval, initial_step, needs_dense, reaches, DenseOutput, IntegratorState, LastStep, OdeSystem, SolverError, Stats, MAX_STEPS_PER_CALL,
};

const S6: f64 = 2.449_489_742_783_178;
const C: [f64; 3] = [(4.0 - S6) / 10.0, (4.0 + S6) / 10.0, 1.0];
const E: [f64; 3] = [(-13.0 - 7.0 * S6) / 3.0, (-13.0 + 7.0 * S6) / 3.0, -1.0 / 3.0];
/// Transformation `A^-1 = T diag(mu_real, mu_complex pair) T^-1` of the Butcher matrix.
const T: [[f64; 3]; 3] = [
    [0.09443876248897524, -0.14125529502095421, 0.03002919410514742],
    [0.25021312296533332, 0.20412935229379994, -0.38294211275726192],
    [1.0, 1.0, 0.0],
];
const TI: [[f64; 3]; 3] = [
    [4.17871859155190428, 0.32768282076106237, 0.52337644549944951],
    [-4.17871859155190428, -0.32768282076106237, 0.47662355450055044],
    [0.50287263494578682, -2.57192694985560522, 0.59603920482822492],
];
/// Coefficients of the collocation polynomial (dense output, used to predict Newton starts).
const P: [[f64; 3]; 3] = [
    [13.0 / 3.0 + 7.0 * S6 / 3.0, -23.0 / 3.0 - 22.0 * S6 / 3.0, 10.0 / 3.0 + 5.0 * S6],
    [13.0 / 3.0 - 7.0 * S6 / 3.0, -23.0 / 3.0 + 22.0 * S6 / 3.0, 10.0 / 3.0 - 5.0 * S6],
    [1.0 / 3.0, -8.0 / 3.0, 10.0 / 3.0],
];

/// The Butcher matrix A of Radau IIA (3 stages).
const A: [[f64; 3]; 3] = [
    [(88.0 - 7.0 * S6) / 360.0, (296.0 - 169.0 * S6) / 1800.0, (-2.0 + 3.0 * S6) / 225.0],
    [(296.0 + 169.0 * S6) / 1800.0, (88.0 + 7.0 * S6) / 360.0, (-2.0 - 3.0 * S6) / 225.0],
    [(16.0 - S6) / 36.0, (16.0 + S6) / 36.0, 1.0 / 9.0],
];

/// Cofactor (r, c) of a 3 x 3 matrix.
const fn cofactor(m: &[[f64; 3]; 3], r: usize, c: usize) -> f64 {
    let (r0, r1, c0, c1) = ((r + 1) % 3, (r + 2) % 3, (c + 1) % 3, (c + 2) % 3);
    m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]
}

/// `A^-1` by cofactors (at compile time).
const fn butcher_inverse() -> [[f64; 3]; 3] {
    let det = A[0][0] * cofactor(&A, 0, 0) + A[0][1] * cofactor(&A, 0, 1) + A[0][2] * cofactor(&A, 0, 2);
    let mut inv = [[0.0; 3]; 3];
    let mut r = 0;
    while r < 3 {
        let mut c = 0;
        while c < 3 {
            inv[r][c] = cofactor(&A, c, r) / det;
            c += 1;
        }
        r += 1;
    }
    inv
}

/// `A^-1`: the stage derivatives of the collocation polynomial are `A^-1 Z / h`.
const A_INV: [[f64; 3]; 3] = butcher_inverse();

/// Largest number of simplified Newton iterations per step.
pub const NEWTON_MAXITER: usize = 6;
/// Consecutive Newton failures (each halving the step) before giving up.
pub const MAX_NEWTON_FAILURES: u32 = 40;

fn mu_real() -> f64 {
    3.0 + 3f64.powf(2.0 / 3.0) - 3f64.powf(1.0 / 3.0)
}

fn mu_complex() -> Complex<f64> {
    Complex::new(3.0 + 0.5 * (3f64.powf(1.0 / 3.0) - 3f64.powf(2.0 / 3.0)), -0.5 * (3f64.powf(5.0 / 6.0) + 3f64.powf(7.0 / 6.0)))
}

/// What Newton's iteration carries from one call to the next (plain data, in the state;
/// `clone_from` reuses the memory of the vectors).
#[derive(Debug, PartialEq, Serialize, Deserialize)]
pub struct NewtonMemory {
    /// The Jacobian the iteration matrices are made from (n x n, column-major).
    pub jac: Vec<f64>,
    /// A new Jacobian is due at the start of the next step (the last Newton iteration
    /// converged slowly), or none was made yet.
    pub jac_due: bool,
    /// Step size of the current LU factors of `jac` (0: none).
    pub lu_h: f64,
    /// Hairer's contraction factor `theta / (1 - theta)` (RADAU5's FACCON).
    pub faccon: f64,
    /// Collocation polynomial of the last accepted step: the Newton start of the next.
    pub predictor: Option<Collocation>,
}

/// The collocation polynomial `y0 + q0 s + q1 s^2 + q2 s^3`, `s = (t - t0) / h`, of one step.
#[derive(Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Collocation {
    pub y0: Vec<f64>,
    pub h: f64,
    pub q: [Vec<f64>; 3],
}

impl Clone for Collocation {
    fn clone(&self) -> Self {
        Collocation { y0: self.y0.clone(), h: self.h, q: self.q.clone() }
    }
    fn clone_from(&mut self, src: &Self) {
        self.y0.clone_from(&src.y0);
        self.h = src.h;
        self.q.clone_from(&src.q);
    }
}

impl Clone for NewtonMemory {
    fn clone(&self) -> Self {
        NewtonMemory {
            jac: self.jac.clone(),
            jac_due: self.jac_due,
            lu_h: self.lu_h,
            faccon: self.faccon,
            predictor: self.predictor.clone(),
        }
    }
    fn clone_from(&mut self, src: &Self) {
        self.jac.clone_from(&src.jac);
        (self.jac_due, self.lu_h, self.faccon) = (src.jac_due, src.lu_h, src.faccon);
        self.predictor.clone_from(&src.predictor);
    }
}

impl NewtonMemory {
    /// No memory yet: a Jacobian is due.
    fn fresh(n: usize) -> NewtonMemory {
        NewtonMemory { jac: vec![0.0; n * n], jac_due: true, lu_h: 0.0, faccon: 1.0, predictor: None }
    }

    /// Whether the sizes fit a system of dimension n.
    pub(crate) fn fits(&self, n: usize) -> bool {
        self.jac.len() == n * n && self.predictor.as_ref().is_none_or(|p| p.y0.len() == n && p.q.iter().all(|q| q.len() == n))
    }

    /// Every number finite (for checking a restored state).
    pub fn is_finite(&self) -> bool {
        let p = self.predictor.as_ref();
        self.jac.iter().all(|x| x.is_finite())
            && self.lu_h.is_finite()
            && self.faccon.is_finite()
            && p.is_none_or(|p| p.h.is_finite() && p.y0.iter().chain(p.q.iter().flatten()).all(|x| x.is_finite()))
    }
}

/// Scratch memory, and the LU factors with the Jacobian and step size they were made from.
#[derive(Debug, Clone)]
pub struct Workspace {
    jac: DMatrix<f64>,
    /// Whether the system is of second order (`y = (q, p)`, `q' = p`): then the iteration
    /// matrices are reduced to half the dimension.
    second_order: bool,
    factors: Option<Factors>,
    /// Cholesky factor of M(q) at the step's start y_n, for systems that provide their inertia
    /// residual: Newton then evaluates `a = P' - M0^-1 (M(Q) P' + N(Q, P))` at each stage
    /// instead of the right-hand side (the same fixed point, the exact collocation solution).
    mass0: Option<Cholesky<f64, Dyn>>,
    mass_scratch: DMatrix<f64>,
    accel: Vec<f64>,
    residual: DVector<f64>,
    r0: Vec<f64>,
    md: Vec<f64>,
    /// Step size the LU factors were made for.
    lu_h: f64,
    /// The Jacobian (bits) and system order the LU factors were made from.
    lu_jac: Vec<u64>,
    lu_second_order: bool,
    f0: Vec<f64>,
    z: [Vec<f64>; 3],
    w: [Vec<f64>; 3],
    fz: [Vec<f64>; 3],
    ytmp: Vec<f64>,
    ftmp: Vec<f64>,
    ynew: Vec<f64>,
    /// Collocation polynomial of the last accepted step (n x 3) and its y and h.
    q_poly: [Vec<f64>; 3],
    y_old: Vec<f64>,
    rv: DVector<f64>,
    cv: DVector<Complex<f64>>,
}

impl Workspace {
    pub fn new(n: usize) -> Workspace {
        let v = || vec![0.0; n];
        Workspace {
            jac: DMatrix::zeros(n, n),
            second_order: false,
            factors: None,
            mass0: None,
            mass_scratch: DMatrix::zeros(n / 2, n / 2),
            accel: vec![0.0; n / 2],
            residual: DVector::zeros(n / 2),
            r0: vec![0.0; n / 2],
            md: vec![0.0; n / 2],
            lu_h: 0.0,
            lu_jac: Vec::new(),
            lu_second_order: false,
            f0: v(),
            z: [v(), v(), v()],
            w: [v(), v(), v()],
            fz: [v(), v(), v()],
            ytmp: v(),
            ftmp: v(),
            ynew: v(),
            q_poly: [v(), v(), v()],
            y_old: v(),
            rv: DVector::zeros(n),
            cv: DVector::zeros(n),
        }
    }
}

impl Workspace {
    /// Whether the LU factors in the workspace were made from `jac` with step size `h` (for
    /// the current system order).
    fn factored_from(&self, jac: &[f64], h: f64) -> bool {
        self.factors.is_some()
            && self.lu_h == h
            && self.lu_second_order == self.second_order
            && self.lu_jac.len() == jac.len()
            && self.lu_jac.iter().zip(jac).all(|(a, b)| *a == b.to_bits())
    }
}

/// The Jacobian at (t, y) into `ws.jac`: analytic when the system provides it, else forward
/// differences with Hairer's increments `sqrt(eps max(1e-5, |y_j|))` (n calls).
fn jacobian(sys: &mut dyn OdeSystem, t: f64, y: &[f64], ws: &mut Workspace, state: &mut IntegratorState) -> Result<(), SolverError> {
    state.stats.jacobians += 1;
    let provided = sys.jacobian(t, y, &mut ws.jac).map_err(|source| SolverError::System { t, source })?;
    if provided {
        return Ok(());
    }
    let n = y.len();
    ws.ytmp.copy_from_slice(y);
    for j in 0..n {
        let d = (f64::EPSILON * y[j].abs().max(1e-5)).sqrt();
        ws.ytmp[j] = y[j] + d;
        let d = ws.ytmp[j] - y[j];
        eval(sys, t, &ws.ytmp, &mut ws.ftmp, state)?;
        ws.ytmp[j] = y[j];
        for i in 0..n {
            ws.jac[(i, j)] = (ws.ftmp[i] - ws.f0[i]) / d;
        }
    }
    Ok(())
}

/// The factored iteration matrices `gamma I - J` of one step size, `gamma = mu_real/h` and
/// `mu_complex/h`: full n x n LUs, or for a second-order system (`J = [[0, I], [J_qq, J_qp]]`)
/// the LUs of the reduced `gamma^2 I - gamma J_qp - J_qq` of half the dimension (Hairer &
/// Wanner's RADAU5 with M1 = n/2: an eighth of the factorization work, a quarter of the solve).
#[derive(Debug, Clone)]
enum Factors {
    Full { real: LU<f64, Dyn, Dyn>, complex: LU<Complex<f64>, Dyn, Dyn> },
    Reduced { real: LU<f64, Dyn, Dyn>, complex: LU<Complex<f64>, Dyn, Dyn>, j_qp: DMatrix<f64>, gr: f64, gc: Complex<f64> },
}

impl Factors {
    /// `b <- (mu_real/h I - J)^-1 b`.
    fn solve_real(&self, b: &mut DVector<f64>) {
        match self {
            Factors::Full { real, .. } => {
                real.solve_mut(b);
            }
            Factors::Reduced { real, j_qp, gr, .. } => {
                // (gamma I - J) [x; y] = [r1; r2]  <=>  y = gamma x - r1,
                // (gamma^2 I - gamma J_qp - J_qq) x = r2 + (gamma I - J_qp) r1.
                let m = j_qp.nrows();
                let mut x = DVector::from_fn(m, |i, _| b[m + i] + gr * b[i]);
                x.gemv(-1.0, j_qp, &b.rows(0, m), 1.0);
                real.solve_mut(&mut x);
                for i in 0..m {
                    let r1 = b[i];
                    b[i] = x[i];
                    b[m + i] = gr * x[i] - r1;
                }
            }
        }
    }

    /// `b <- (mu_complex/h I - J)^-1 b`.
    fn solve_complex(&self, b: &mut DVector<Complex<f64>>) {
        match self {
            Factors::Full { complex, .. } => {
                complex.solve_mut(b);
            }
            Factors::Reduced { complex, j_qp, gc, .. } => {
                let m = j_qp.nrows();
                let mut x = DVector::from_fn(m, |i, _| {
                    let jr: Complex<f64> = (0..m).map(|k| b[k] * j_qp[(i, k)]).sum();
                    b[m + i] + gc * b[i] - jr
                });
                complex.solve_mut(&mut x);
                for i in 0..m {
                    let r1 = b[i];
                    b[i] = x[i];
                    b[m + i] = gc * x[i] - r1;
                }
            }
        }
    }
}

/// Factor `mu_real/h I - J` and `mu_complex/h I - J` (reduced for second-order systems),
/// counted in `stats` if given (not when the factors of a restored state are remade).
fn factor(ws: &mut Workspace, h: f64, t: f64, stats: Option<&mut Stats>) -> Result<(), SolverError> {
    if let Some(stats) = stats {
        stats.factorizations += 1;
    }
    let n = ws.jac.nrows();
    let (gr, gc) = (mu_real() / h, mu_complex() / h);
    // The two matrices to factor, and J_qp for the back-substitution of a reduced system.
    let (mr, mc, j_qp) = if ws.second_order {
        let m = n / 2;
        let j_qq = ws.jac.view((m, 0), (m, m));
        let j_qp = ws.jac.view((m, m), (m, m)).into_owned();
        let mut mr = DMatrix::from_fn(m, m, |i, j| -gr * j_qp[(i, j)] - j_qq[(i, j)]);
        let mut mc = DMatrix::<Complex<f64>>::from_fn(m, m, |i, j| Complex::new(-j_qq[(i, j)], 0.0) - gc * j_qp[(i, j)]);
        for i in 0..m {
            mr[(i, i)] += gr * gr;
            mc[(i, i)] += gc * gc;
        }
        (mr, mc, Some(j_qp))
    } else {
        let mut mr = -ws.jac.clone();
        let mut mc = DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| Complex::new(-ws.jac[(i, j)], 0.0));
        for i in 0..n {
            mr[(i, i)] += gr;
            mc[(i, i)] += gc;
        }
        (mr, mc, None)
    };
    let (real, complex) = (LU::new(mr), LU::new(mc));
    if !real.is_invertible() || !complex.is_invertible() {
        return Err(SolverError::SingularMatrix { t, h });
    }
    let factors = match j_qp {
        Some(j_qp) => Factors::Reduced { real, complex, j_qp, gr, gc },
        None => Factors::Full { real, complex },
    };
    ws.factors = Some(factors);
    ws.lu_h = h;
    ws.lu_second_order = ws.second_order;
    ws.lu_jac.clear();
    ws.lu_jac.extend(ws.jac.iter().map(|x| x.to_bits()));
    Ok(())
}

/// RMS norm over the three stage vectors of `v / scale`.
fn norm3(v: &[Vec<f64>; 3], scale: &[f64]) -> f64 {
    let mut s = 0.0;
    for vi in v {
        for (a, sc) in vi.iter().zip(scale) {
            s += (a / sc).powi(2);
        }
    }
    (s / (3 * scale.len()) as f64).sqrt()
}

/// Simplified Newton iterations for the stage increments Z (start in `ws.z`); returns
/// (converged, iterations, rate). `faccon` is Hairer's contraction factor `theta / (1 - theta)`
/// carried from the previous step, so that a step whose first increment is already small
/// enough converges after one iteration (RADAU5); it is updated here.
#[allow(clippy::too_many_arguments)]
fn solve_collocation(
    sys: &mut dyn OdeSystem,
    t: f64,
    y: &[f64],
    h: f64,
    scale: &[f64],
    tol: f64,
    faccon: &mut f64,
    ws: &mut Workspace,
    state: &mut IntegratorState,
) -> Result<(bool, usize, f64), SolverError> {
    let n = y.len();
    let (gr, gc) = (mu_real() / h, mu_complex() / h);
    for i in 0..n {
        for r in 0..3 {
            ws.w[r][i] = TI[r][0] * ws.z[0][i] + TI[r][1] * ws.z[1][i] + TI[r][2] * ws.z[2][i];
        }
    }
    let mut dw: [Vec<f64>; 3] = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
    let mut dw_norm_old: Option<f64> = None;
    let mut rate = f64::NAN;
    let mut thq_old = f64::NAN;
    for k in 0..NEWTON_MAXITER {
        for s in 0..3 {
            for i in 0..n {
                ws.ytmp[i] = y[i] + ws.z[s][i];
            }
            if ws.mass0.is_some() {
                stage_by_residual(sys, t + C[s] * h, h, s, ws, state)?;
            } else {
                eval(sys, t + C[s] * h, &ws.ytmp, &mut ws.fz[s], state)?;
            }
        }
        if ws.fz.iter().any(|f| f.iter().any(|v| !v.is_finite())) {
            return Ok((false, k + 1, rate));
        }
        for i in 0..n {
            let (f0, f1, f2) = (ws.fz[0][i], ws.fz[1][i], ws.fz[2][i]);
            ws.rv[i] = TI[0][0] * f0 + TI[0][1] * f1 + TI[0][2] * f2 - gr * ws.w[0][i];
            let re = TI[1][0] * f0 + TI[1][1] * f1 + TI[1][2] * f2;
            let im = TI[2][0] * f0 + TI[2][1] * f1 + TI[2][2] * f2;
            ws.cv[i] = Complex::new(re, im) - gc * Complex::new(ws.w[1][i], ws.w[2][i]);
        }
        let factors = ws.factors.as_ref().expect("factored");
        factors.solve_real(&mut ws.rv);
        factors.solve_complex(&mut ws.cv);
        for i in 0..n {
            dw[0][i] = ws.rv[i];
            dw[1][i] = ws.cv[i].re;
            dw[2][i] = ws.cv[i].im;
        }
        let dw_norm = norm3(&dw, scale);
        if !dw_norm.is_finite() {
            return Ok((false, k + 1, rate));
        }
        if let (Some(old), false) = (dw_norm_old, dw_norm < 1e-3 * tol) {
            let thq = dw_norm / old;
            rate = if k == 1 || thq_old.is_nan() { thq } else { (thq * thq_old).sqrt() };
            thq_old = thq;
            if rate >= 0.99 {
                return Ok((false, k + 1, rate));
            }
            *faccon = rate / (1.0 - rate);
            if *faccon * dw_norm * rate.powi((NEWTON_MAXITER - 1 - k) as i32) > tol {
                return Ok((false, k + 1, rate));
            }
        }
        for r in 0..3 {
            for i in 0..n {
                ws.w[r][i] += dw[r][i];
            }
        }
        for i in 0..n {
            for r in 0..3 {
                ws.z[r][i] = T[r][0] * ws.w[0][i] + T[r][1] * ws.w[1][i] + T[r][2] * ws.w[2][i];
            }
        }
        // Converged when the predicted remaining error is below tol, or when the increment is
        // already three orders below it (round-off level: the rate is then meaningless).
        if dw_norm < 1e-3 * tol || *faccon * dw_norm <= tol {
            return Ok((true, k + 1, rate));
        }
        dw_norm_old = Some(dw_norm);
    }
    Ok((false, NEWTON_MAXITER, rate))
}

/// M0 = M(y) for the residual form of the Newton iterations, when the system is of second order
/// and provides its mass matrix (called right after the right-hand side at y: free for PipeOde).
fn update_mass(sys: &mut dyn OdeSystem, t: f64, y: &[f64], ws: &mut Workspace) -> Result<(), SolverError> {
    if ws.second_order {
        let provided = sys.mass_cholesky(t, y, &mut ws.mass_scratch).map_err(|source| SolverError::System { t, source })?;
        ws.mass0 = provided.then(|| Cholesky::pack_dirty(ws.mass_scratch.clone()));
    }
    Ok(())
}

/// Stage derivative `F_s` at `Y_s = ws.ytmp` from the inertia residual: `q' = P_s`, and with the
/// collocation polynomial's `P'_s = (A^-1 Z_p)_s / h`, `p' = P'_s - M0^-1 (M(Q_s) P'_s + N(Q_s, P_s))`,
/// which equals the right-hand side `-M(Q_s)^-1 N` once Newton has converged (residual zero).
fn stage_by_residual(
    sys: &mut dyn OdeSystem,
    ts: f64,
    h: f64,
    s: usize,
    ws: &mut Workspace,
    state: &mut IntegratorState,
) -> Result<(), SolverError> {
    let m = ws.accel.len();
    let ai = &A_INV;
    for i in 0..m {
        ws.accel[i] = (ai[s][0] * ws.z[0][m + i] + ai[s][1] * ws.z[1][m + i] + ai[s][2] * ws.z[2][m + i]) / h;
    }
    state.stats.rhs_calls += 1;
    let provided = sys
        .inertia_residual(ts, &ws.ytmp, &ws.accel, ws.residual.as_mut_slice())
        .map_err(|source| SolverError::System { t: ts, source })?;
    if !provided {
        // Not available after all: evaluate the right-hand side from now on.
        ws.mass0 = None;
        return eval(sys, ts, &ws.ytmp, &mut ws.fz[s], state);
    }
    // r0 = R(a0); delta = M0^-1 r0; a1 = a0 - delta.
    ws.r0.copy_from_slice(ws.residual.as_slice());
    let mass0 = ws.mass0.as_ref().expect("checked by the caller");
    mass0.solve_mut(&mut ws.residual);
    for i in 0..m {
        ws.accel[i] -= ws.residual[i];
    }
    // One more preconditioned Richardson step `a2 = a1 - M0^-1 R(a1)` toward the acceleration:
    // M0 = M(y_n) differs from M(Q_s) by O(h |p|) (about 1e-2 relative), which would otherwise
    // be the Newton contraction rate; squared, it is below the Jacobian-reuse threshold.
    // R(a1) = r0 - M(Q_s) delta: one mass-vector product (about half a residual).
    state.stats.rhs_calls += 1;
    let product =
        sys.mass_times(ts, &ws.ytmp, ws.residual.as_slice(), &mut ws.md).map_err(|source| SolverError::System { t: ts, source })?;
    if product {
        for i in 0..m {
            ws.residual[i] = ws.r0[i] - ws.md[i];
        }
    } else {
        sys.inertia_residual(ts, &ws.ytmp, &ws.accel, ws.residual.as_mut_slice())
            .map_err(|source| SolverError::System { t: ts, source })?;
    }
    ws.mass0.as_ref().expect("checked by the caller").solve_mut(&mut ws.residual);
    for i in 0..m {
        ws.accel[i] -= ws.residual[i];
    }
    let (fq, fp) = ws.fz[s].split_at_mut(m);
    fq.copy_from_slice(&ws.ytmp[m..]);
    fp.copy_from_slice(&ws.accel);
    Ok(())
}

/// Gustafsson's predictive step-size factor (Hairer & Wanner IV.8, eq. 8.25).
fn predict_factor(h: f64, h_old: f64, err: f64, err_old: f64) -> f64 {
    let mult = if err_old > 0.0 && h_old > 0.0 && err > 0.0 { h / h_old * (err_old / err).powf(0.25) } else { 1.0 };
    if err == 0.0 {
        return f64::INFINITY;
    }
    mult.min(1.0) * err.powf(-0.25)
}

/// Take steps from the last step in the state (or from (t, y) with a new first stage) until
/// one reaches `t_end`, with error control `rtol`, `atol`; that step is left in `state.step`,
/// with the collocation polynomial as its continuous output when `t_end` lies inside it, and
/// the Jacobian, the step size of its LU factors and the contraction estimate in
/// `state.newton`. Steps are never cut to `t_end`.
#[allow(clippy::too_many_arguments)]
pub fn advance(
    sys: &mut dyn OdeSystem,
    t: f64,
    y: &[f64],
    t_end: f64,
    rtol: f64,
    atol: f64,
    ws: &mut Workspace,
    state: &mut IntegratorState,
) -> Result<(), SolverError> {
    let n = y.len();
    // Hairer's RADAU5 tolerance transformation: the error estimate is of order 3 while the
    // solution is of order 5, so the requested rtol is mapped to 0.1 rtol^(2/3) (and atol in
    // proportion). Besides balancing accuracy against the request, it keeps tight requests
    // above round-off: untransformed, rtol 1e-12 with atol 1e-14 near an equilibrium made
    // every Newton increment round-off noise and the step collapse (measured, scene a).
    let rtol_user = rtol;
    let rtol = 0.1 * rtol_user.powf(2.0 / 3.0);
    let atol = rtol * (atol / rtol_user);
    let newton_tol = (10.0 * f64::EPSILON / rtol).max(rtol.sqrt().min(0.03));
    ws.second_order = sys.second_order() && n.is_multiple_of(2);
    // The start: the end of the last step (warm), or (t, y) with a new f0.
    let mut first = state.step.is_none();
    let (mut ti, mut yi, mut f_end, mut dense_mem) = match state.step.take() {
        Some(last) => {
            ws.f0.copy_from_slice(&last.f);
            (last.t, last.y, last.f, last.dense)
        }
        None => {
            eval(sys, t, y, &mut ws.f0, state)?;
            (t, y.to_vec(), vec![0.0; n], None)
        }
    };
    let mut h = state.h_next;
    if !(h > 0.0 && h.is_finite()) {
        let mut scratch = [vec![0.0; n], vec![0.0; n]];
        h = initial_step(sys, ti, &yi, &ws.f0.clone(), 3.0, rtol, atol, &mut scratch, state)?;
    } else if first {
        // A start after a jump or a change of the system: the step kept from before is the
        // first guess, at most the span of this call (the old one may be far too long now).
        h = h.min(t_end - t);
    }
    // Newton's memory: the Jacobian, its LU factors (the workspace's if they were made from
    // this J and h, else factored again: a cache miss, not counted), the contraction estimate
    // and the collocation polynomial of the last step; or a new Jacobian.
    let mut mem = match state.newton.take() {
        Some(m) if m.fits(n) => m,
        _ => NewtonMemory::fresh(n),
    };
    if mem.jac_due {
        ws.factors = None;
    } else {
        ws.jac.as_mut_slice().copy_from_slice(&mem.jac);
        if mem.lu_h > 0.0 {
            if !ws.factored_from(&mem.jac, mem.lu_h) {
                factor(ws, mem.lu_h, ti, None)?;
            }
        } else {
            ws.factors = None;
        }
    }
    let mut have_poly = false;
    let mut h_poly = 0.0;
    if let Some(p) = mem.predictor.take() {
        ws.y_old.copy_from_slice(&p.y0);
        for j in 0..3 {
            ws.q_poly[j].copy_from_slice(&p.q[j]);
        }
        h_poly = p.h;
        have_poly = true;
    }
    let mut faccon = mem.faccon;
    let mut jac_due = mem.jac_due;
    let mut current_jac = false;
    let mut scale = vec![0.0; n];
    let mut err_v = vec![0.0; n];
    let mut steps = 0u64;
    loop {
        // The step's start (ti, yi) with f0 = ws.f0: the Jacobian if one is due, and M0.
        if jac_due {
            jacobian(sys, ti, &yi, ws, state)?;
            current_jac = true;
            ws.factors = None;
        }
        update_mass(sys, ti, &yi, ws)?;
        steps += 1;
        if steps > MAX_STEPS_PER_CALL {
            return Err(SolverError::TooManySteps { t: ti, max_steps: MAX_STEPS_PER_CALL });
        }
        let mut rejected = false;
        let mut newton_failures = 0u32;
        // Attempt the step until it is accepted.
        let (h_acc, err, n_iter, rate) = loop {
            let h_step = h;
            if h_step <= 1e-14 * ti.abs().max(1.0) {
                return Err(if newton_failures > 0 {
                    SolverError::NewtonFailure { t: ti, h: h_step }
                } else {
                    SolverError::StepUnderflow { t: ti, h: h_step }
                });
            }
            // Newton start: extrapolated collocation polynomial of the last step, or zero.
            for s in 0..3 {
                if have_poly {
                    let x = 1.0 + h_step * C[s] / h_poly;
                    for i in 0..n {
                        let v = ws.q_poly[0][i] * x + ws.q_poly[1][i] * x * x + ws.q_poly[2][i] * x * x * x;
                        ws.z[s][i] = ws.y_old[i] + v - yi[i];
                    }
                } else {
                    ws.z[s].iter_mut().for_each(|v| *v = 0.0);
                }
            }
            for i in 0..n {
                scale[i] = atol + rtol * yi[i].abs();
            }
            let (converged, n_iter, rate) = loop {
                if ws.factors.is_none() || ws.lu_h != h_step {
                    factor(ws, h_step, ti, Some(&mut state.stats))?;
                }
                faccon = faccon.max(f64::EPSILON).powf(0.8);
                let r = solve_collocation(sys, ti, &yi, h_step, &scale, newton_tol, &mut faccon, ws, state)?;
                if r.0 || current_jac {
                    break r;
                }
                jacobian(sys, ti, &yi, ws, state)?;
                current_jac = true;
                ws.factors = None;
                // Restart Newton from the same prediction.
                for s in 0..3 {
                    ws.z[s].iter_mut().for_each(|v| *v = 0.0);
                }
            };
            if !converged {
                newton_failures += 1;
                state.stats.rejected += 1;
                if newton_failures > MAX_NEWTON_FAILURES {
                    return Err(SolverError::NewtonFailure { t: ti, h: h_step });
                }
                h = 0.5 * h_step;
                ws.factors = None;
                have_poly = false;
                continue;
            }
            // Error estimate: (mu_real/h I - J)^-1 (f0 + sum_i e_i Z_i / h).
            for i in 0..n {
                ws.ynew[i] = yi[i] + ws.z[2][i];
                let ze = (E[0] * ws.z[0][i] + E[1] * ws.z[1][i] + E[2] * ws.z[2][i]) / h_step;
                err_v[i] = ze;
                ws.rv[i] = ws.f0[i] + ze;
            }
            ws.factors.as_ref().expect("factored").solve_real(&mut ws.rv);
            for i in 0..n {
                scale[i] = atol + rtol * yi[i].abs().max(ws.ynew[i].abs());
            }
            let mut err = rms(ws.rv.as_slice(), &scale);
            if (rejected || first) && err > 1.0 {
                // Stabilised estimate (Hairer & Wanner IV.8, p. 123).
                for i in 0..n {
                    ws.ytmp[i] = yi[i] + ws.rv[i];
                }
                eval(sys, ti, &ws.ytmp, &mut ws.ftmp, state)?;
                for i in 0..n {
                    ws.rv[i] = ws.ftmp[i] + err_v[i];
                }
                ws.factors.as_ref().expect("factored").solve_real(&mut ws.rv);
                err = rms(ws.rv.as_slice(), &scale);
            }
            if !err.is_finite() {
                state.stats.rejected += 1;
                h = 0.1 * h_step;
                rejected = true;
                continue;
            }
            let safety = 0.9 * (2 * NEWTON_MAXITER + 1) as f64 / (2 * NEWTON_MAXITER + n_iter) as f64;
            if err > 1.0 {
                state.stats.rejected += 1;
                let f = predict_factor(h_step, state.h_prev, err, state.err_prev);
                h = h_step * (safety * f).max(0.2);
                rejected = true;
                continue;
            }
            // The right-hand side at the new point (the next step's f0): a step whose end the
            // model cannot evaluate (NaN, outside its domain) is rejected, never accepted.
            eval(sys, ti + h_step, &ws.ynew, &mut ws.ftmp, state)?;
            if ws.ftmp.iter().any(|v| !v.is_finite()) {
                state.stats.rejected += 1;
                h = 0.5 * h_step;
                rejected = true;
                have_poly = false;
                continue;
            }
            break (h_step, err, n_iter, rate);
        };
        first = false;
        // Accepted.
        state.stats.accepted += 1;
        // Hairer's THET: 1e-3, or 0.1 "if the Jacobian is costly", as it is against the inertia
        // residual (about 18 of them at N = 12): scene (c) 5013 -> 1777 Jacobians for 13 % more
        // evaluations, 7.6 % fewer instructions (callgrind); with plain right-hand sides 0.1
        // gave no gain (fewer Jacobians, 21 % more evaluations).
        let thet = if ws.mass0.is_some() { 0.1 } else { 1e-3 };
        let recompute_jac = n_iter > 2 && rate > thet;
        let mut fac = (safety_of(n_iter) * predict_factor(h_acc, state.h_prev, err, state.err_prev)).min(10.0);
        if rejected {
            fac = fac.min(1.0);
        }
        if !recompute_jac && (1.0..1.2).contains(&fac) {
            fac = 1.0;
        }
        // Collocation polynomial for the next Newton start.
        for j in 0..3 {
            for i in 0..n {
                ws.q_poly[j][i] = ws.z[0][i] * P[0][j] + ws.z[1][i] * P[1][j] + ws.z[2][i] * P[2][j];
            }
        }
        ws.y_old.copy_from_slice(&yi);
        have_poly = true;
        h_poly = h_acc;
        let t_old = ti;
        ti += h_acc;
        yi.copy_from_slice(&ws.ynew);
        state.h_prev = h_acc;
        state.err_prev = err.max(1e-2);
        h = h_acc * fac;
        state.h_next = h;
        std::mem::swap(&mut ws.f0, &mut ws.ftmp);
        jac_due = recompute_jac;
        current_jac = false;
        if reaches(ti, t_end) {
            let dense = needs_dense(ti, t_end).then(|| {
                let mut d = dense_mem.take().unwrap_or_default();
                collocation_output(t_old, h_acc, ws, &mut d);
                d
            });
            f_end.copy_from_slice(&ws.f0);
            state.step = Some(LastStep { t: ti, y: yi, f: f_end, dense });
            mem.jac.copy_from_slice(ws.jac.as_slice());
            mem.jac_due = jac_due;
            mem.lu_h = if ws.factors.is_some() { ws.lu_h } else { 0.0 };
            mem.faccon = faccon;
            let mut p = mem.predictor.take().unwrap_or_default();
            p.y0.clone_from(&ws.y_old);
            p.h = h_poly;
            p.q.clone_from(&ws.q_poly);
            mem.predictor = Some(p);
            state.newton = Some(mem);
            return Ok(());
        }
    }
}

/// The collocation polynomial of the accepted step from (t0, `ws.y_old`) of length h,
/// `y_old + q0 s + q1 s^2 + q2 s^3`, as a [`DenseOutput`] (Hairer's CONTR5; order 3 inside
/// the step): `c_0 = q0 + q1 + q2`, `c_1 = -(q1 + q2)`, `c_2 = -q2`.
fn collocation_output(t0: f64, h: f64, ws: &Workspace, out: &mut DenseOutput) {
    out.reset(t0, h, &ws.y_old, 3);
    let coef = &mut out.coef;
    for i in 0..ws.y_old.len() {
        let (q0, q1, q2) = (ws.q_poly[0][i], ws.q_poly[1][i], ws.q_poly[2][i]);
        coef[0][i] = q0 + q1 + q2;
        coef[1][i] = -(q1 + q2);
        coef[2][i] = -q2;
    }
}

fn safety_of(n_iter: usize) -> f64 {
    0.9 * (2 * NEWTON_MAXITER + 1) as f64 / (2 * NEWTON_MAXITER + n_iter) as f64
}

fn rms(v: &[f64], scale: &[f64]) -> f64 {
    (v.iter().zip(scale).map(|(a, s)| (a / s).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
}
