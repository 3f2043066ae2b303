//! Linear stability about a static equilibrium (paper eq. 27-30, docs/model.md M21-M23):
//! `M^d q_tt + C^d q_t + K^d q = 0`, eigenvalues of `[[0, I], [-M^-1 K, -M^-1 C]]` (by
//! [`super::eigenvalues`]), and the
//! critical flow velocity by a scan plus bisection on the largest real part.

use nalgebra::{Complex, DMatrix};

use super::eigenvalues::{eigenvalues_in_place, EigenvalueError};
use thiserror::Error;

use super::statics::StaticsError;
use super::{Fidelity, Loads, Model, ModelError};

/// Why a stability analysis failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StabilityError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Statics(#[from] StaticsError),
    /// The QR iteration for the eigenvalues did not converge.
    #[error("the eigenvalue iteration did not converge")]
    EigenNoConvergence,
}

/// The three matrices of the linearised problem (eq. 29).
#[derive(Debug, Clone)]
pub struct Linearisation {
    pub mass: DMatrix<f64>,
    pub damping: DMatrix<f64>,
    pub stiffness: DMatrix<f64>,
}

impl Linearisation {
    /// The first-order system matrix `[[0, I], [-M^-1 K, -M^-1 C]]` (states q, p).
    pub fn state_matrix(&self) -> Result<DMatrix<f64>, ModelError> {
        let ch = self.mass.clone().cholesky().ok_or(ModelError::MassNotPositiveDefinite { max_q: f64::NAN })?;
        let a = super::jacobian::first_order_matrix(&-ch.solve(&self.stiffness), &-ch.solve(&self.damping));
        Ok(a)
    }

    /// Eigenvalues Omega of the first-order system, sorted by decreasing real part.
    pub fn eigenvalues(&self) -> Result<Vec<Complex<f64>>, StabilityError> {
        let mut a = self.state_matrix()?;
        let n = a.nrows();
        let mut ev = vec![Complex::new(0.0, 0.0); n];
        eigenvalues_in_place(a.as_mut_slice(), n, &mut ev).map_err(|e| match e {
            EigenvalueError::NonFinite => StabilityError::Model(ModelError::NonFinite { what: "state matrix" }),
            EigenvalueError::NoConvergence => StabilityError::EigenNoConvergence,
        })?;
        if ev.iter().any(|z| !z.re.is_finite() || !z.im.is_finite()) {
            return Err(ModelError::NonFinite { what: "eigenvalues" }.into());
        }
        ev.sort_by(|a, b| b.re.total_cmp(&a.re).then(b.im.total_cmp(&a.im)));
        Ok(ev)
    }
}

/// `m += r phi^T`: one node's share of an integral `Int r_i phi_j` (C^d of M21 and its derivative).
pub(crate) fn add_outer(m: &mut DMatrix<f64>, r: &[f64], phi: &[f64]) {
    for (j, &pj) in phi.iter().enumerate() {
        for (i, &ri) in r.iter().enumerate() {
            m[(i, j)] += ri * pj;
        }
    }
}

/// How the rightmost eigenvalue leaves the left half-plane.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InstabilityKind {
    /// A complex pair crosses: oscillatory instability (Hopf, flutter).
    Flutter,
    /// A real eigenvalue crosses: static instability (buckling).
    Divergence,
}

/// Stability of one equilibrium.
#[derive(Debug, Clone)]
pub struct StabilityReport {
    /// Eigenvalues sorted by decreasing real part.
    pub eigenvalues: Vec<Complex<f64>>,
    /// Largest real part: positive means unstable (the FMU's `stability_margin`).
    pub max_real: f64,
    /// Flutter or divergence, for the rightmost eigenvalue.
    pub kind: InstabilityKind,
    /// |Im| of the rightmost eigenvalue (frequency in 1/tau).
    pub frequency: f64,
    /// 1-based mode number of the rightmost eigenvalue: its rank by frequency among the
    /// eigenvalues with Im > 0 (None for a real eigenvalue).
    pub mode: Option<usize>,
}

/// Relative size below which an imaginary part counts as zero.
const REAL_EIGENVALUE_TOL: f64 = 1e-8;

impl StabilityReport {
    /// The report of a set of eigenvalues (any order).
    pub fn from_eigenvalues(eigenvalues: Vec<Complex<f64>>) -> StabilityReport {
        let scale = eigenvalues.iter().map(|z| z.norm()).fold(1.0, f64::max);
        let top = eigenvalues[0];
        let real = top.im.abs() <= REAL_EIGENVALUE_TOL * scale;
        let mode = if real {
            None
        } else {
            let f = top.im.abs();
            Some(eigenvalues.iter().filter(|z| z.im > REAL_EIGENVALUE_TOL * scale && z.im < f * (1.0 - 1e-12)).count() + 1)
        };
        StabilityReport {
            max_real: top.re,
            kind: if real { InstabilityKind::Divergence } else { InstabilityKind::Flutter },
            frequency: top.im.abs(),
            mode,
            eigenvalues,
        }
    }
}

impl Model {
    /// `M^d`, `C^d`, `K^d` at the equilibrium `q_s` (eq. 30, corrected: v^2 in the last term of K).
    /// For the exact model C^d is M21's closed form, from the cumulatives Phi^c, Phi^s (M11) the
    /// mass matrix leaves; for the cubic model it is the central difference of N with unit steps
    /// in p, exact because N is a quadratic polynomial in p.
    pub fn linearise(&mut self, q_s: &[f64], loads: &Loads) -> Result<Linearisation, ModelError> {
        let n = self.disc.modes;
        let steady = Loads { v_rate: 0.0, ..*loads };
        let mass = self.mass_matrix(q_s)?;
        if self.fidelity == Fidelity::Exact {
            let damping = self.damping_matrix(steady.v);
            let mut stiffness = DMatrix::zeros(n, n);
            self.static_residual(q_s, &steady, Some(&mut stiffness))?;
            return Ok(Linearisation { mass, damping, stiffness });
        }
        let mut stiffness = DMatrix::zeros(n, n);
        self.static_residual(q_s, &steady, Some(&mut stiffness))?;
        let mut damping = DMatrix::zeros(n, n);
        let mut e = vec![0.0; n];
        for j in 0..n {
            e[j] = 1.0;
            let plus = self.generalized_forces(q_s, &e, &steady)?;
            e[j] = -1.0;
            let minus = self.generalized_forces(q_s, &e, &steady)?;
            e[j] = 0.0;
            damping.set_column(j, &(0.5 * (plus - minus)));
        }
        Ok(Linearisation { mass, damping, stiffness })
    }

    /// C^d of M21, `2 v sqrt(beta) Int [Phi^s_i sin th + Phi^c_i cos th] phi_j + mu (lambda_i^2 / 2)
    /// delta_ij`, from the cumulatives and the sin and cos of the last exact evaluation (at q_s).
    fn damping_matrix(&self, v: f64) -> DMatrix<f64> {
        let (n, nq) = (self.disc.modes, self.quad.len());
        let m = 2 * n + 2;
        let cor = 2.0 * v * self.params.beta.sqrt();
        let mut damping = DMatrix::zeros(n, n);
        if cor != 0.0 {
            let ws = &self.ws;
            let mut row = vec![0.0; n];
            for (k, g) in ws.cumulatives.chunks_exact(m).take(nq).enumerate() {
                let (s, c, wk) = (ws.s[k], ws.c[k], cor * self.quad.weights[k]);
                for (i, r) in row.iter_mut().enumerate() {
                    *r = wk * (g[n + i] * s + g[i] * c);
                }
                add_outer(&mut damping, &row, &self.phi_nodes[k * n..(k + 1) * n]);
            }
        }
        for i in 0..n {
            damping[(i, i)] += self.params.mu * self.half_lambda_sq[i];
        }
        damping
    }

    /// Stability of the equilibrium `q_s` under steady `loads`.
    pub fn stability_at(&mut self, q_s: &[f64], loads: &Loads) -> Result<StabilityReport, StabilityError> {
        let lin = self.linearise(q_s, loads)?;
        Ok(StabilityReport::from_eigenvalues(lin.eigenvalues()?))
    }

    /// Static equilibrium on the straight-pipe branch and its stability.
    pub fn stability(&mut self, loads: &Loads, warm: Option<&[f64]>) -> Result<(Vec<f64>, StabilityReport), StabilityError> {
        let sol = self.static_equilibrium(loads, warm)?;
        let rep = self.stability_at(&sol.q, loads)?;
        Ok((sol.q, rep))
    }
}

/// Options of the critical-velocity search.
#[derive(Debug, Clone, Copy)]
pub struct CriticalOptions {
    /// Scan step in v (fine enough not to skip a crossing: see tests/physics_stability.rs).
    pub step: f64,
    /// Largest v scanned.
    pub v_max: f64,
    /// Bisection tolerance in v.
    pub tolerance: f64,
}

impl Default for CriticalOptions {
    fn default() -> Self {
        CriticalOptions { step: 0.25, v_max: 30.0, tolerance: 1e-6 }
    }
}

/// Outcome of the critical-velocity search at fixed field (P, alpha).
#[derive(Debug, Clone)]
pub struct CriticalVelocity {
    /// Smallest v >= 0 at which the equilibrium loses stability (0 if unstable at rest);
    /// `None` if it stays stable up to `v_max`.
    pub v_cr: Option<f64>,
    /// The report just past the crossing (at v_cr + tolerance).
    pub report: Option<StabilityReport>,
    /// The equilibrium at v_cr.
    pub q_s: Vec<f64>,
    /// Whether the equilibrium is already unstable at v = 0.
    pub unstable_at_rest: bool,
}

impl Model {
    /// Critical flow velocity of the branch continued from the straight pipe at magnetic load
    /// `p` and angle `alpha`: scan v upward along it, then bisect the first sign change of the
    /// largest real part. No branch switching: where that branch is unstable (a buckled pipe)
    /// it reports 0; the FMU's `critical_velocity` follows the branch rule instead
    /// ([`Model::flow_path`](super::branches), docs/physics.md "Branches of equilibria").
    pub fn critical_velocity(&mut self, p: f64, alpha: f64, opts: CriticalOptions) -> Result<CriticalVelocity, StabilityError> {
        let at = |v: f64| Loads::steady(v, p, alpha);
        let (mut q_lo, rep0) = self.stability(&at(0.0), None)?;
        if rep0.max_real > 0.0 && rep0.max_real > 1e-9 * rep0.eigenvalues[0].norm().max(1.0) {
            return Ok(CriticalVelocity { v_cr: Some(0.0), report: Some(rep0), q_s: q_lo, unstable_at_rest: true });
        }
        let mut v_lo = 0.0;
        let unstable = |r: &StabilityReport| r.max_real > 1e-12;
        loop {
            let v_hi = (v_lo + opts.step).min(opts.v_max);
            if v_hi <= v_lo {
                return Ok(CriticalVelocity { v_cr: None, report: None, q_s: q_lo, unstable_at_rest: false });
            }
            let (q_hi, rep_hi) = self.stability(&at(v_hi), Some(&q_lo))?;
            if unstable(&rep_hi) {
                // Bisection between v_lo (stable) and v_hi (unstable).
                let (mut a, mut b, mut qa, mut rb) = (v_lo, v_hi, q_lo, rep_hi);
                while b - a > opts.tolerance {
                    let m = 0.5 * (a + b);
                    let (qm, rm) = self.stability(&at(m), Some(&qa))?;
                    if unstable(&rm) {
                        b = m;
                        rb = rm;
                    } else {
                        a = m;
                        qa = qm;
                    }
                }
                return Ok(CriticalVelocity { v_cr: Some(0.5 * (a + b)), report: Some(rb), q_s: qa, unstable_at_rest: false });
            }
            v_lo = v_hi;
            q_lo = q_hi;
        }
    }

    /// Largest real part of the eigenvalues at the equilibrium of `loads` (the FMU's
    /// `stability_margin`) with that equilibrium.
    pub fn stability_margin(&mut self, loads: &Loads, warm: Option<&[f64]>) -> Result<(f64, Vec<f64>), StabilityError> {
        let (q, rep) = self.stability(loads, warm)?;
        Ok((rep.max_real, q))
    }
}
