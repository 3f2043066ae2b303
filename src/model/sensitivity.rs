//! Sensitivities for design (docs/model.md section 13, M32-M36; docs/sensitivity.md): implicit
//! derivatives of the static equilibrium, the static tip position, the eigenvalues of the
//! linearisation, the stability margin and the critical velocity with respect to the loads
//! (P, alpha, v) and to every number of the magnetisation pattern (segment ends, strengths,
//! directions), without re-solving anything at perturbed parameters:
//!
//! - equilibrium (M32): `K(q*, p) = 0`, so `dq*/dp = -K_q^-1 dK/dp`;
//! - eigenvalue (M35): with `(lambda^2 M + lambda C + K_q) x = 0` and `y^H (...) = 0`,
//!   `dlambda/dp = -y^H (lambda^2 dM + lambda dC + dK_q) x / y^H (2 lambda M + C) x`, the
//!   matrices' total derivatives including the equilibrium's motion (M34);
//! - critical velocity (M36): at a Hopf point `dv_cr/dp = -Re(dlambda/dp) / Re(dlambda/dv)`,
//!   at a fold `dv_cr/dp = -psi^T dK/dp / psi^T dK/dv` (psi the left null vector of K_q).

use nalgebra::{Complex, DMatrix, DVector};
use thiserror::Error;

use super::branches::{BranchError, FlowPath, Instability, Parameter};
use super::dynamics::{cos2, sin3, sincos};
use super::kinematics::Tip;
use super::stability::{Linearisation, StabilityError};
use super::statics::{NewtonOptions, StaticsError};
use super::{basis, Fidelity, Loads, Magnetisation, Model, ModelError, Segment};

/// A number the design can change: a load, or one of the magnetisation pattern (M3); the
/// parameter p of M32-M36.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DesignParameter {
    /// The magnetic load P (M2; the FMU's `P_per_Ba * Ba`).
    MagneticLoad,
    /// The field angle alpha, rad.
    FieldAngle,
    /// The flow velocity v.
    FlowVelocity,
    /// The end xi_r of segment r (from 0), which is the start of segment r + 1; r < S - 1 (the
    /// last end is fixed at 1).
    SegmentEnd(usize),
    /// The signed strength m_r of segment r (from 0).
    SegmentStrength(usize),
    /// The direction phi_r of segment r (from 0), rad.
    SegmentAngle(usize),
}

impl DesignParameter {
    /// Every number of a magnetisation of `segments` segments (M3): the S - 1 free ends, then
    /// the S strengths, then the S directions.
    pub fn magnetisation(segments: usize) -> Vec<DesignParameter> {
        let ends = (0..segments.saturating_sub(1)).map(DesignParameter::SegmentEnd);
        let strengths = (0..segments).map(DesignParameter::SegmentStrength);
        ends.chain(strengths).chain((0..segments).map(DesignParameter::SegmentAngle)).collect()
    }

    /// The load of the branch continuation this parameter is, if it is one.
    fn load(self) -> Option<Parameter> {
        match self {
            DesignParameter::MagneticLoad => Some(Parameter::MagneticLoad),
            DesignParameter::FieldAngle => Some(Parameter::FieldAngle),
            DesignParameter::FlowVelocity => Some(Parameter::FlowVelocity),
            _ => None,
        }
    }
}

/// Why a sensitivity could not be computed; never a silent answer.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SensitivityError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Statics(#[from] StaticsError),
    #[error(transparent)]
    Stability(#[from] StabilityError),
    #[error(transparent)]
    Branch(#[from] BranchError),
    /// The parameter is not one of this model's magnetisation.
    #[error("{parameter:?} is not a parameter of a magnetisation of {segments} segments (ends 0..S-2, strengths and angles 0..S-1)")]
    NoSuchParameter { parameter: DesignParameter, segments: usize },
    /// K_q is singular at the equilibrium (a fold or a branch point): the equilibrium does not
    /// move smoothly with the parameters there.
    #[error("K_q is singular at this equilibrium (a fold or branch point): its derivatives are not defined")]
    SingularEquilibrium,
    /// The eigenvalue is not simple (its left and right vectors are orthogonal in the metric of
    /// M35), so it has no derivative.
    #[error("the eigenvalue {re} + {im} i is not simple: it has no derivative")]
    DefectiveEigenvalue { re: f64, im: f64 },
    /// A flutter loss came without the eigenvalues at its crossing (an inconsistent path).
    #[error("the critical velocity is not differentiable here: a flutter loss without its report")]
    FlutterWithoutReport,
    /// The divergence loss at `v_cr` is not at a located singular point of K_q.
    #[error(
        "the critical velocity is not differentiable here: the loss at v = {v_cr} is not at a located singular point of K_q (smallest singular value {smallest:.2e} of {largest:.2e})"
    )]
    LossOffSingularPoint { v_cr: f64, smallest: f64, largest: f64 },
    /// The loss at `v_cr` is at a branch point (`psi^T dK/dv = slope` vanishes), where v_cr has no
    /// derivative in general.
    #[error(
        "the critical velocity is not differentiable here: the loss at v = {v_cr} is at a branch point (psi^T dK/dv = {slope:.2e}), where v_cr has no derivative in general"
    )]
    BranchPointLoss { v_cr: f64, slope: f64 },
    /// Newton's method on Re lambda(v) = 0 did not converge to the Hopf point.
    #[error("the Hopf point near v = {v} could not be refined (Re lambda = {re:.3e})")]
    HopfRefinement { v: f64, re: f64 },
}

/// Derivatives of the static equilibrium in a list of parameters (M32).
#[derive(Debug, Clone)]
pub struct StaticSensitivity {
    /// `dq*/dp` for each parameter.
    pub dq: Vec<DVector<f64>>,
    /// `(dzeta1, deta1, dtheta1)/dp` of the static tip (M28) for each parameter.
    pub tip: Vec<Tip>,
}

/// The derivatives of the stability margin (the largest real part of M22) in a list of
/// parameters (M36).
#[derive(Debug, Clone)]
pub struct MarginSensitivity {
    /// The rightmost eigenvalue (Im >= 0 of a pair).
    pub eigenvalue: Complex<f64>,
    /// `dRe(lambda)/dp` for each parameter.
    pub derivatives: Vec<f64>,
}

/// The derivatives of the critical velocity along the branch rule's path (M36).
#[derive(Debug, Clone)]
pub struct CriticalSensitivity {
    /// How the path loses stability (none up to v_max, flutter, divergence or fold).
    pub kind: Instability,
    /// v_cr where the derivatives are taken: a Hopf point refined by Newton to about 1e-14
    /// (the path locates it to 1e-7), the path's fold, 0 for a loss at rest, v_max if none.
    pub v_cr: f64,
    /// `dv_cr/dp` for each parameter: 0 where v_cr is constant nearby (lost at rest, so 0 for
    /// every nearby parameter; or not lost up to v_max, where the FMU reports v_max).
    pub derivatives: Vec<f64>,
    /// The equilibrium at v_cr.
    pub q: Vec<f64>,
    /// Whether stability was lost while the field was applied at rest (v_cr = 0).
    pub at_rest: bool,
    /// For each parameter: whether v_cr has a kink there. In a mirror-symmetric problem (chi_n = 0,
    /// alpha a multiple of pi: `-q` is an equilibrium with `q`) whose crossing is at an
    /// asymmetric equilibrium (a side the rule chose, `PathOptions::side`), a parameter that
    /// breaks the symmetry (alpha, a direction phi_r) moves the path to the mirror image on one
    /// side: v_cr is even in it, and `derivatives` holds the one-sided derivative on the chosen
    /// branch (the other side's is its negative; the central difference is 0).
    pub kink: Vec<bool>,
}

/// A Hopf point refined by [`Model::refine_hopf_to`].
#[derive(Debug, Clone)]
pub struct HopfRefinement {
    /// The eigen-point where the last Newton step was computed.
    pub point: EigenPoint,
    /// v_cr with that step applied (Newton's quadratic convergence leaves an error of the order
    /// of the step squared).
    pub v_cr: f64,
    /// Every eigenvalue at the eigen-point.
    pub eigenvalues: Vec<Complex<f64>>,
    /// `dRe lambda/dv` there (M35).
    pub slope: f64,
}

/// The linearisation at an equilibrium with one simple eigenvalue lambda, its right and left
/// vectors and the factorised K_q: what the derivative of that eigenvalue in any parameter
/// needs (M35).
#[derive(Debug, Clone)]
pub struct EigenPoint {
    /// The equilibrium q* (M19).
    pub q: Vec<f64>,
    /// Its steady loads.
    pub loads: Loads,
    /// M^d, C^d, K^d there (M21).
    pub linearisation: Linearisation,
    /// The eigenvalue lambda of M22.
    pub eigenvalue: Complex<f64>,
    /// Right vector x: `(lambda^2 M + lambda C + K_q) x = 0`, unit length.
    right: DVector<Complex<f64>>,
    /// Left vector y: `y^H (lambda^2 M + lambda C + K_q) = 0`, unit length.
    left: DVector<Complex<f64>>,
    /// `y^H (2 lambda M + C) x`, the derivative of the quadratic pencil along lambda.
    pencil_slope: Complex<f64>,
    kq_lu: nalgebra::linalg::LU<f64, nalgebra::Dyn, nalgebra::Dyn>,
}

impl EigenPoint {
    /// The eigenvalue's derivative for given derivatives `(dM, dC, dK_q)` of the linearisation
    /// (M35): `-y^H (lambda^2 dM + lambda dC + dK_q) x / y^H (2 lambda M + C) x`.
    pub fn derivative(&self, d: &Linearisation) -> Complex<f64> {
        let (lambda, y, x) = (self.eigenvalue, &self.left, &self.right);
        let num = form(y, &d.mass, x) * (lambda * lambda) + form(y, &d.damping, x) * lambda + form(y, &d.stiffness, x);
        -num / self.pencil_slope
    }
}

/// Relative size of the smallest singular value of K_q below which a loss of stability counts as
/// located on a singular point (a fold or branch point).
const SINGULAR_TOL: f64 = 1e-6;

/// Residual below which the mirror image of an equilibrium counts as one too (the corrector and
/// Newton solve K to 1e-11; rounding of sin(k pi) is 1e-16 of P).
const MIRROR_TOL: f64 = 1e-9;

/// Relative tolerance in v of the refined Hopf point (a few hundred rounding errors of Re lambda
/// over its slope).
const HOPF_TOL: f64 = 1e-12;

/// Newton steps on the Hopf system below this (times max(1, v)) that no longer shrink are the
/// rounding of Re lambda, not a failure: seen at N = 10, where Re lambda rounds to about 1e-11.
const HOPF_ROUNDING_FLOOR: f64 = 1e-8;

/// The unit null vector of a (numerically) singular complex matrix: three steps of inverse
/// iteration from a fixed generic start, with LU and partial pivoting (each step multiplies the
/// other components by sigma_min / sigma_2, about 1e-12 at an eigenvalue from the Schur form).
/// nalgebra's complex SVD is not used: its left vectors are wrong by 1e-3 (measured).
fn null_vector(a: &DMatrix<Complex<f64>>) -> DVector<Complex<f64>> {
    let n = a.nrows();
    let lu = a.clone().lu();
    let shifted = || {
        let delta = 1e-14 * a.norm().max(f64::MIN_POSITIVE);
        (a + DMatrix::<Complex<f64>>::identity(n, n) * Complex::new(delta, 0.0)).lu()
    };
    let mut z = DVector::from_fn(n, |i, _| Complex::new(1.0 + 0.37 * i as f64, 0.21 - 0.13 * i as f64));
    for _ in 0..3 {
        let next = lu.solve(&z).or_else(|| shifted().solve(&z)).unwrap_or_else(|| z.clone());
        let norm = next.norm();
        if !(norm.is_finite() && norm > 0.0) {
            break;
        }
        z = next / Complex::new(norm, 0.0);
    }
    z
}

/// `y^H A x` for a real matrix A and complex vectors.
fn form(y: &DVector<Complex<f64>>, a: &DMatrix<f64>, x: &DVector<Complex<f64>>) -> Complex<f64> {
    let mut s = Complex::new(0.0, 0.0);
    for i in 0..a.nrows() {
        let mut row = Complex::new(0.0, 0.0);
        for j in 0..a.ncols() {
            row += x[j] * a[(i, j)];
        }
        s += y[i].conj() * row;
    }
    s
}

impl Model {
    /// The magnetisation as segments (M3): the pattern's, or the paper's S alternating ones.
    pub fn magnetisation_pattern(&self) -> Vec<Segment> {
        match &self.params.magnetisation {
            Magnetisation::Pattern(p) => p.segments().to_vec(),
            Magnetisation::Alternating => {
                let s = self.params.segments.max(1) as usize;
                (0..s).map(|r| Segment::tangential((r + 1) as f64 / s as f64, if r % 2 == 0 { 1.0 } else { -1.0 })).collect()
            }
        }
    }

    /// `(A, B, A', B')` at theta: the magnetic density of a unit segment of direction phi is
    /// `cos(phi) A + sin(phi) B` (M3), with `A = sin(th - alpha)`, `B = cos(th - alpha)` (exact)
    /// or their Taylor forms in th (cubic, docs/model.md section 11), and `'` = d/dth.
    fn field_basis(&self, th: f64, (sa, ca): (f64, f64)) -> [f64; 4] {
        match self.fidelity {
            Fidelity::Exact => {
                let (s, c) = sincos(th);
                let (a, b) = (s * ca - c * sa, c * ca + s * sa);
                [a, b, b, -a]
            }
            Fidelity::Cubic => {
                let (s, c) = (sin3(th), cos2(th));
                [s * ca - c * sa, c * ca + s * sa, c * ca + th * sa, -th * ca + c * sa]
            }
        }
    }

    /// `(dK/dp, dK_q/dp)` at fixed q (M33): exact differences in the loads, and for the
    /// magnetisation the analytic forms (linear in m_r and in (cos phi_r, sin phi_r); for an end
    /// the jump of the integrand there, Leibniz's rule).
    pub fn residual_partials(
        &mut self,
        q: &[f64],
        loads: &Loads,
        par: DesignParameter,
    ) -> Result<(DVector<f64>, DMatrix<f64>), SensitivityError> {
        self.check_len(q)?;
        let steady = Loads { v_rate: 0.0, ..*loads };
        if let Some(load) = par.load() {
            let dk = self.load_derivative(q, &steady, load)?;
            return Ok((dk, self.load_derivative_of_stiffness(q, &steady, load)?));
        }
        let segments = self.magnetisation_pattern();
        let count = segments.len();
        let no_such = SensitivityError::NoSuchParameter { parameter: par, segments: count };
        let (n, nq) = (self.modes(), self.quad.len());
        let trig = steady.alpha.sin_cos();
        let (mut dk, mut dkq) = (DVector::zeros(n), DMatrix::zeros(n, n));
        let density = |m: &Model, seg: &Segment, th: f64| -> (f64, f64) {
            let [a, b, da, db] = m.field_basis(th, trig);
            let (s, c) = seg.angle.sin_cos();
            (seg.strength * (c * a + s * b), seg.strength * (c * da + s * db))
        };
        match par {
            DesignParameter::SegmentEnd(r) => {
                if r + 1 >= count {
                    return Err(no_such);
                }
                // Leibniz: d/dxi_r Int phi_i f = phi_i(xi_r) [f_r - f_(r+1)](xi_r).
                let xi = segments[r].end;
                let th = self.rotation_at(q, xi);
                let (f0, g0) = density(self, &segments[r], th);
                let (f1, g1) = density(self, &segments[r + 1], th);
                let b: Vec<f64> = (1..=n).map(|i| basis::phi(i, xi)).collect();
                for i in 0..n {
                    dk[i] = steady.p * b[i] * (f0 - f1);
                    for j in 0..n {
                        dkq[(i, j)] = steady.p * b[i] * b[j] * (g0 - g1);
                    }
                }
            }
            DesignParameter::SegmentStrength(r) | DesignParameter::SegmentAngle(r) => {
                if r >= count {
                    return Err(no_such);
                }
                let seg = segments[r];
                // The density's derivative in m_r (a unit strength) or in phi_r (the direction
                // turned by 90 degrees).
                let unit = match par {
                    DesignParameter::SegmentStrength(_) => Segment { strength: 1.0, ..seg },
                    _ => Segment { strength: seg.strength, angle: seg.angle + std::f64::consts::FRAC_PI_2, ..seg },
                };
                self.fill_theta(q);
                let (mut f, mut g) = (vec![0.0; nq], vec![0.0; nq]);
                for k in (0..nq).filter(|&k| self.quad.segment_of_node(k) == r) {
                    let (fk, gk) = density(self, &unit, self.ws.th[k]);
                    let w = steady.p * self.quad.weights[k];
                    (f[k], g[k]) = (w * fk, w * gk);
                }
                for i in 0..n {
                    let pi = &self.phi[i * nq..(i + 1) * nq];
                    dk[i] = super::dynamics::dot2(pi, &f);
                    for j in 0..=i {
                        let pj = &self.phi[j * nq..(j + 1) * nq];
                        let x = super::dynamics::dot3(pi, pj, &g);
                        dkq[(i, j)] = x;
                        dkq[(j, i)] = x;
                    }
                }
            }
            _ => unreachable!("loads are handled above"),
        }
        Ok((dk, dkq))
    }

    /// The derivatives `(dM, dC, dK_q)` of the linearisation M21 along `d` in q at fixed loads
    /// (M34): analytic for the exact model (the second derivatives of M12, M20, M21), a central
    /// difference of [`Model::linearise`] with step `1e-5 max(1, |q|) / |d|` for the cubic one
    /// (relative error about 1e-10).
    pub fn linearisation_derivative(&mut self, q: &[f64], loads: &Loads, d: &[f64]) -> Result<Linearisation, ModelError> {
        self.check_len(q)?;
        self.check_len(d)?;
        let steady = Loads { v_rate: 0.0, ..*loads };
        if self.fidelity == Fidelity::Cubic {
            let scale = d.iter().fold(0.0f64, |a, b| a.max(b.abs()));
            if scale == 0.0 {
                let n = self.modes();
                return Ok(Linearisation { mass: DMatrix::zeros(n, n), damping: DMatrix::zeros(n, n), stiffness: DMatrix::zeros(n, n) });
            }
            let h = 1e-5 * q.iter().fold(1.0f64, |a, b| a.max(b.abs())) / scale;
            let at = |s: f64| -> Vec<f64> { q.iter().zip(d).map(|(a, b)| a + s * b).collect() };
            let plus = self.linearise(&at(h), &steady)?;
            let minus = self.linearise(&at(-h), &steady)?;
            let c = 0.5 / h;
            return Ok(Linearisation {
                mass: (plus.mass - minus.mass) * c,
                damping: (plus.damping - minus.damping) * c,
                stiffness: (plus.stiffness - minus.stiffness) * c,
            });
        }
        Ok(self.linearisation_derivative_exact(q, &steady, d))
    }

    /// M34 for the exact model: the cumulatives Phi^c_i, Phi^s_i (M11) and their derivatives
    /// along d in two passes of [`super::quadrature::Quadrature::cumulative_columns`], the
    /// matrices by rank-one updates node by node.
    fn linearisation_derivative_exact(&mut self, q: &[f64], loads: &Loads, d: &[f64]) -> Linearisation {
        let (n, nq) = (self.modes(), self.quad.len());
        let th1 = self.fill_theta(q);
        let dth1: f64 = d.iter().zip(&self.phi_tip).map(|(a, b)| a * b).sum();
        let phi = &self.phi;
        let mut dth = vec![0.0; nq];
        for (row, &dl) in phi.chunks_exact(nq).zip(d) {
            for (t, r) in dth.iter_mut().zip(row) {
                *t += r * dl;
            }
        }
        let (mut s, mut c) = (vec![0.0; nq], vec![0.0; nq]);
        super::trig::sincos_all(&self.ws.th, &mut s, &mut c);
        let (sa, ca) = loads.alpha.sin_cos();
        let (s1, c1) = th1.sin_cos();
        let (pl, v2, gam) = (loads.p, loads.v * loads.v, self.params.gamma);
        let w = &self.quad.weights;
        // K_q (M20): d/dth of the field and gravity densities, and of the follower's cos(th(1) - th).
        let (mut gp, mut hp) = (vec![0.0; nq], vec![0.0; nq]);
        for k in 0..nq {
            let (sin_d, cos_d) = (s[k] * ca - c[k] * sa, c[k] * ca + s[k] * sa);
            let field = -(self.chi_t[k] * sin_d + self.chi_n[k] * cos_d);
            gp[k] = (w[k] * pl * field - gam * self.gravity_weight[k] * s[k]) * dth[k];
            hp[k] = -w[k] * v2 * (s1 * c[k] - c1 * s[k]) * (dth1 - dth[k]);
        }
        let mut dk = DMatrix::zeros(n, n);
        let diff: Vec<f64> = gp.iter().zip(&hp).map(|(a, b)| a - b).collect();
        for i in 0..n {
            let pi = &phi[i * nq..(i + 1) * nq];
            let hi = super::dynamics::dot2(pi, &hp);
            for j in 0..n {
                let pj = &phi[j * nq..(j + 1) * nq];
                dk[(i, j)] = super::dynamics::dot3(pi, pj, &diff) + hi * self.phi_tip[j];
            }
        }
        // Phi^c, Phi^s (M11) and their derivatives along d, dPhi^c_i = -C(phi_i sin th dth) and
        // dPhi^s_i = C(phi_i cos th dth): node-major, 2N columns each.
        let m = 2 * n;
        let (mut f, mut df) = (vec![0.0; nq * m], vec![0.0; nq * m]);
        for k in 0..nq {
            let row = &self.phi_nodes[k * n..(k + 1) * n];
            let (fk, dfk) = (&mut f[k * m..(k + 1) * m], &mut df[k * m..(k + 1) * m]);
            for (i, &p) in row.iter().enumerate() {
                fk[i] = p * c[k];
                fk[n + i] = p * s[k];
                dfk[i] = -p * s[k] * dth[k];
                dfk[n + i] = p * c[k] * dth[k];
            }
        }
        let (mut cf, mut cdf) = (vec![0.0; nq * m], vec![0.0; nq * m]);
        self.quad.cumulative_columns(&f, &mut cf, m);
        self.quad.cumulative_columns(&df, &mut cdf, m);
        // dM_ij = Int [dPhi^c_i Phi^c_j + Phi^c_i dPhi^c_j + dPhi^s_i Phi^s_j + Phi^s_i dPhi^s_j]
        // (the lower triangle, then mirrored) and dC^d of M21's C^d = 2 v sqrt(beta)
        // Int [Phi^s_i sin th + Phi^c_i cos th] phi_j.
        let cor = 2.0 * loads.v * self.params.beta.sqrt();
        let (mut dm, mut dc) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        let mut row = vec![0.0; n];
        for k in 0..nq {
            let (g, dg) = (&cf[k * m..(k + 1) * m], &cdf[k * m..(k + 1) * m]);
            let (pc, ps, dpc, dps) = (&g[..n], &g[n..], &dg[..n], &dg[n..]);
            let wk = w[k];
            for j in 0..n {
                let (a, b, da, db) = (wk * pc[j], wk * ps[j], wk * dpc[j], wk * dps[j]);
                for i in j..n {
                    dm[(i, j)] += dpc[i] * a + pc[i] * da + dps[i] * b + ps[i] * db;
                }
            }
            if cor != 0.0 {
                let ck = cor * wk;
                for (i, r) in row.iter_mut().enumerate() {
                    *r = ck * (dps[i] * s[k] + ps[i] * c[k] * dth[k] + dpc[i] * c[k] - pc[i] * s[k] * dth[k]);
                }
                super::stability::add_outer(&mut dc, &row, &self.phi_nodes[k * n..(k + 1) * n]);
            }
        }
        for j in 0..n {
            for i in j + 1..n {
                dm[(j, i)] = dm[(i, j)];
            }
        }
        Linearisation { mass: dm, damping: dc, stiffness: dk }
    }

    /// `dq*/dp` and the static tip's derivatives at the equilibrium q of `loads` (M32) for each
    /// parameter: one factorisation of K_q, one solve per parameter.
    pub fn static_sensitivity(
        &mut self,
        q: &[f64],
        loads: &Loads,
        pars: &[DesignParameter],
    ) -> Result<StaticSensitivity, SensitivityError> {
        let steady = Loads { v_rate: 0.0, ..*loads };
        let n = self.modes();
        let mut kq = DMatrix::zeros(n, n);
        self.static_residual(q, &steady, Some(&mut kq))?;
        let lu = kq.lu();
        let (mut dq, mut tip) = (Vec::new(), Vec::new());
        for &par in pars {
            let (dk, _) = self.residual_partials(q, &steady, par)?;
            let d = -lu.solve(&dk).ok_or(SensitivityError::SingularEquilibrium)?;
            tip.push(self.tip_derivative(q, d.as_slice())?);
            dq.push(d);
        }
        Ok(StaticSensitivity { dq, tip })
    }

    /// The derivative of the tip (M28) along `dq`: `deta1 = sum_i Phi^c_i(1) dq_i`,
    /// `dzeta1 = -sum_i Phi^s_i(1) dq_i`, `dtheta1 = sum_i phi_i(1) dq_i` (M32).
    pub fn tip_derivative(&mut self, q: &[f64], dq: &[f64]) -> Result<Tip, ModelError> {
        self.check_len(q)?;
        self.check_len(dq)?;
        self.fill_theta(q);
        let nq = self.quad.len();
        let mut dth = vec![0.0; nq];
        for (row, &d) in self.phi.chunks_exact(nq).zip(dq) {
            for (t, r) in dth.iter_mut().zip(row) {
                *t += r * d;
            }
        }
        let (mut dzeta, mut deta) = (0.0, 0.0);
        for k in 0..nq {
            let (s, c) = sincos(self.ws.th[k]);
            dzeta -= self.quad.weights[k] * s * dth[k];
            deta += self.quad.weights[k] * c * dth[k];
        }
        Ok(Tip { zeta1: dzeta, eta1: deta, theta1: dq.iter().zip(&self.phi_tip).map(|(a, b)| a * b).sum() })
    }

    /// The eigenvalue `lambda` of the linearisation at the equilibrium q of `loads`, with its
    /// right and left vectors (the null vectors of the quadratic pencil `lambda^2 M + lambda C +
    /// K_q` and of its adjoint, by inverse iteration) and K_q factorised (M35).
    pub fn eigen_point(&mut self, q: &[f64], loads: &Loads, eigenvalue: Complex<f64>) -> Result<EigenPoint, SensitivityError> {
        let steady = Loads { v_rate: 0.0, ..*loads };
        let lin = self.linearise(q, &steady)?;
        self.eigen_point_of(q, &steady, lin, eigenvalue)
    }

    fn eigen_point_of(
        &mut self,
        q: &[f64],
        loads: &Loads,
        lin: Linearisation,
        lambda: Complex<f64>,
    ) -> Result<EigenPoint, SensitivityError> {
        let n = self.modes();
        let cx = |m: &DMatrix<f64>| m.map(|x| Complex::new(x, 0.0));
        let pencil = cx(&lin.mass) * (lambda * lambda) + cx(&lin.damping) * lambda + cx(&lin.stiffness);
        let right = null_vector(&pencil);
        let left = null_vector(&pencil.adjoint());
        let slope_matrix = &lin.mass * (2.0 * lambda.re) + &lin.damping;
        // y^H (2 lambda M + C) x with the imaginary part of 2 lambda M taken apart (M is real).
        let pencil_slope = form(&left, &slope_matrix, &right) + form(&left, &lin.mass, &right) * Complex::new(0.0, 2.0 * lambda.im);
        let scale = (lin.mass.norm() * 2.0 * lambda.norm() + lin.damping.norm()).max(f64::MIN_POSITIVE);
        let slope = pencil_slope.norm();
        if slope.is_nan() || slope <= 1e-10 * scale {
            return Err(SensitivityError::DefectiveEigenvalue { re: lambda.re, im: lambda.im });
        }
        let kq_lu = lin.stiffness.clone().lu();
        if !kq_lu.is_invertible() || n == 0 {
            return Err(SensitivityError::SingularEquilibrium);
        }
        Ok(EigenPoint { q: q.to_vec(), loads: *loads, linearisation: lin, eigenvalue: lambda, right, left, pencil_slope, kq_lu })
    }

    /// `dC^d/dv` at the point (C^d is affine in v, M21): `(C^d - mu lambda_i^2/2 I) / v`, or at
    /// v = 0 the same from the linearisation at v = 1.
    fn damping_flow_derivative(&mut self, pt: &EigenPoint) -> Result<DMatrix<f64>, ModelError> {
        let (damping, v) = if pt.loads.v != 0.0 {
            (pt.linearisation.damping.clone(), pt.loads.v)
        } else {
            (self.linearise(&pt.q, &Loads { v: 1.0, ..pt.loads })?.damping, 1.0)
        };
        let mut dc = damping;
        for i in 0..self.modes() {
            dc[(i, i)] -= self.params.mu * self.half_lambda_sq[i];
        }
        Ok(dc / v)
    }

    /// `dlambda/dp` of the point's eigenvalue (M35), the equilibrium's motion `dq*/dp` (M32)
    /// included.
    pub fn eigenvalue_derivative(&mut self, pt: &EigenPoint, par: DesignParameter) -> Result<Complex<f64>, SensitivityError> {
        let (dk, dkq) = self.residual_partials(&pt.q, &pt.loads, par)?;
        let dq = -pt.kq_lu.solve(&dk).ok_or(SensitivityError::SingularEquilibrium)?;
        let moved = self.linearisation_derivative(&pt.q, &pt.loads, dq.as_slice())?;
        let mut dc = moved.damping;
        if par == DesignParameter::FlowVelocity {
            dc += self.damping_flow_derivative(pt)?;
        }
        Ok(pt.derivative(&Linearisation { mass: moved.mass, damping: dc, stiffness: moved.stiffness + dkq }))
    }

    /// The stability margin (largest real part, M22) at the equilibrium q of `loads` and its
    /// derivatives in each parameter (M36).
    pub fn margin_sensitivity(
        &mut self,
        q: &[f64],
        loads: &Loads,
        pars: &[DesignParameter],
    ) -> Result<MarginSensitivity, SensitivityError> {
        let steady = Loads { v_rate: 0.0, ..*loads };
        let lin = self.linearise(q, &steady)?;
        let top = lin.eigenvalues()?[0];
        let lambda = if top.im < 0.0 { top.conj() } else { top };
        let pt = self.eigen_point_of(q, &steady, lin, lambda)?;
        let derivatives = pars.iter().map(|&p| self.eigenvalue_derivative(&pt, p).map(|d| d.re)).collect::<Result<_, _>>()?;
        Ok(MarginSensitivity { eigenvalue: lambda, derivatives })
    }

    /// The Hopf point near (v, q) at the field (P, alpha): Newton's method on
    /// `Re lambda(v) = 0` for the eigenvalue that continues `lambda` (Im > 0), with
    /// `dRe lambda/dv` from M35 and the equilibrium re-solved at each v from the last one; to
    /// `|dv| <= 1e-12 max(1, v)` (`HOPF_TOL`).
    pub fn refine_hopf(&mut self, p: f64, alpha: f64, v: f64, q: &[f64], lambda: Complex<f64>) -> Result<EigenPoint, SensitivityError> {
        Ok(self.refine_hopf_to(p, alpha, v, q, lambda, HOPF_TOL)?.point)
    }

    /// [`Model::refine_hopf`] stopped at the first Newton step below `tol max(1, v)`.
    pub fn refine_hopf_to(
        &mut self,
        p: f64,
        alpha: f64,
        v: f64,
        q: &[f64],
        lambda: Complex<f64>,
        tol: f64,
    ) -> Result<HopfRefinement, SensitivityError> {
        let (mut v, mut q, mut lambda) = (v, q.to_vec(), lambda);
        let mut last_step = f64::INFINITY;
        for _ in 0..12 {
            let loads = Loads::steady(v, p, alpha);
            q = self.newton_static(&loads, &q, NewtonOptions::default())?.q;
            let lin = self.linearise(&q, &loads)?;
            let ev = lin.eigenvalues()?;
            lambda = *ev
                .iter()
                .filter(|z| z.im > 0.0)
                .min_by(|a, b| (*a - lambda).norm().total_cmp(&(*b - lambda).norm()))
                .ok_or(SensitivityError::HopfRefinement { v, re: f64::NAN })?;
            let pt = self.eigen_point_of(&q, &loads, lin, lambda)?;
            let slope = self.eigenvalue_derivative(&pt, DesignParameter::FlowVelocity)?.re;
            let step = -lambda.re / slope;
            let scale = v.abs().max(1.0);
            if step.abs() <= tol * scale {
                return Ok(HopfRefinement { point: pt, v_cr: v + step, eigenvalues: ev, slope });
            }
            // Newton converges quadratically from the path's 1e-7: a step that does not shrink
            // (above the rounding floor) means the crossing is not where the path put it.
            // Steps that stop shrinking below HOPF_ROUNDING_FLOOR are the rounding of Re lambda
            // (at larger N): the crossing is there to that accuracy.
            let stalled = step.abs() > 0.5 * last_step;
            if stalled && step.abs() <= HOPF_ROUNDING_FLOOR * scale {
                return Ok(HopfRefinement { point: pt, v_cr: v + step, eigenvalues: ev, slope });
            }
            if !step.is_finite() || (stalled && step.abs() > 1e-10 * scale) {
                return Err(SensitivityError::HopfRefinement { v, re: lambda.re });
            }
            last_step = step.abs();
            v += step;
        }
        Err(SensitivityError::HopfRefinement { v, re: lambda.re })
    }

    /// Which parameters break the mirror symmetry of the equilibrium q of `loads`, if the
    /// problem has one there (`-q` is an equilibrium too, and distinct): `dK/dp` not odd in q
    /// (alpha, a direction phi_r; P, strengths and ends keep it). See [`CriticalSensitivity::kink`].
    fn mirror_kinks(&mut self, q: &[f64], loads: &Loads, pars: &[DesignParameter]) -> Result<Vec<bool>, SensitivityError> {
        let mirror: Vec<f64> = q.iter().map(|x| -x).collect();
        let size = q.iter().fold(0.0f64, |a, b| a.max(b.abs()));
        if size <= 1e-9 || self.static_residual(&mirror, loads, None)?.amax() > MIRROR_TOL {
            return Ok(vec![false; pars.len()]);
        }
        let mut out = Vec::with_capacity(pars.len());
        for &par in pars {
            let (a, _) = self.residual_partials(q, loads, par)?;
            let (b, _) = self.residual_partials(&mirror, loads, par)?;
            out.push((a + &b).amax() > MIRROR_TOL * b.amax().max(1.0));
        }
        Ok(out)
    }

    /// `dv_cr/dp` along the branch rule's path (M36) for each parameter: at a Hopf point (flutter)
    /// `-Re(dlambda/dp) / Re(dlambda/dv)` at the crossing refined by [`Model::refine_hopf`]; at a
    /// fold (divergence with nothing stable) `-psi^T dK/dp / psi^T dK/dv` with psi the left null
    /// vector of K_q; 0 where v_cr is constant nearby (lost at rest, or not lost up to v_max),
    /// and 0 for the flow velocity itself (v_cr is a function of the field and the design).
    /// A divergence at a branch point (psi^T dK/dv = 0) is [`SensitivityError::BranchPointLoss`],
    /// at an unlocated point [`SensitivityError::LossOffSingularPoint`]; kinks of a mirror-symmetric problem are flagged
    /// in [`CriticalSensitivity::kink`].
    pub fn critical_velocity_sensitivity(
        &mut self,
        path: &FlowPath,
        pars: &[DesignParameter],
    ) -> Result<CriticalSensitivity, SensitivityError> {
        let crit = &path.critical;
        let constant = |v_cr: f64, at_rest: bool| CriticalSensitivity {
            kind: crit.kind,
            v_cr,
            derivatives: vec![0.0; pars.len()],
            q: crit.q_s.clone(),
            at_rest,
            kink: vec![false; pars.len()],
        };
        let Some(v_cr) = crit.v_cr else {
            let v_max = path.knots.last().map_or(0.0, |k| k.0);
            return Ok(constant(v_max, false));
        };
        if path.rest_loss.is_some() {
            return Ok(constant(0.0, true));
        }
        match crit.kind {
            Instability::Flutter => {
                let rep = crit.report.as_ref().ok_or(SensitivityError::FlutterWithoutReport)?;
                let top = rep.eigenvalues[0];
                let lambda = if top.im < 0.0 { top.conj() } else { top };
                let pt = self.refine_hopf(path.p, path.alpha, v_cr, &crit.q_s, lambda)?;
                let slope = self.eigenvalue_derivative(&pt, DesignParameter::FlowVelocity)?.re;
                let mut derivatives = Vec::with_capacity(pars.len());
                for &par in pars {
                    let d = if par == DesignParameter::FlowVelocity { 0.0 } else { -self.eigenvalue_derivative(&pt, par)?.re / slope };
                    derivatives.push(d);
                }
                let kink = self.mirror_kinks(&pt.q, &pt.loads, pars)?;
                Ok(CriticalSensitivity { kind: crit.kind, v_cr: pt.loads.v, derivatives, q: pt.q, at_rest: false, kink })
            }
            Instability::Divergence => {
                let loads = Loads::steady(v_cr, path.p, path.alpha);
                let q = crit.q_s.clone();
                let n = self.modes();
                let mut kq = DMatrix::zeros(n, n);
                self.static_residual(&q, &loads, Some(&mut kq))?;
                let svd = kq.svd(true, false);
                let k = svd.singular_values.imin();
                if svd.singular_values[k] > SINGULAR_TOL * svd.singular_values.max() {
                    return Err(SensitivityError::LossOffSingularPoint {
                        v_cr,
                        smallest: svd.singular_values[k],
                        largest: svd.singular_values.max(),
                    });
                }
                let psi = svd.u.expect("requested").column(k).into_owned();
                let kv = self.load_derivative(&q, &loads, Parameter::FlowVelocity)?;
                let slope = psi.dot(&kv);
                if slope.abs() <= SINGULAR_TOL * kv.norm() || kv.norm() == 0.0 {
                    return Err(SensitivityError::BranchPointLoss { v_cr, slope });
                }
                let mut derivatives = Vec::with_capacity(pars.len());
                for &par in pars {
                    let d = if par == DesignParameter::FlowVelocity {
                        0.0
                    } else {
                        -psi.dot(&self.residual_partials(&q, &loads, par)?.0) / slope
                    };
                    derivatives.push(d);
                }
                let kink = self.mirror_kinks(&q, &loads, pars)?;
                Ok(CriticalSensitivity { kind: crit.kind, v_cr, derivatives, q, at_rest: false, kink })
            }
            Instability::None => Ok(constant(v_cr, false)),
        }
    }
}
