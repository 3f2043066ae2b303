//! Branches of static equilibria (docs/model.md, "Branches of equilibria"): pseudo-arclength
//! continuation of `K(q; lambda) = 0` in one load (v, P or alpha), detection of folds and branch
//! points from the sign of `det K_q`, branch switching along the null vector, and the one rule
//! for "the equilibrium of the current inputs" that every analysis of the crate uses:
//!
//! the stable equilibrium the pipe reaches when the field is applied gradually at rest (P from 0
//! at the field's angle, v = 0) and then the flow rises from 0 to v, switching to the stable side
//! at a branch point (the side of [`PathOptions::side`] when both are stable) and, at a fold or a
//! branch point without a stable side, jumping to the stable equilibrium the dynamics settle on.

mod continuation;
mod rule;
mod search;

pub use search::{check_countable, SEARCH_VERIFIED_P};

use nalgebra::{DMatrix, DVector};
use thiserror::Error;

use super::stability::{StabilityError, StabilityReport};
use super::statics::{NewtonOptions, StaticsError};
use super::{Loads, Model, ModelError};
use continuation::Tracer;

/// The load along which a branch is continued.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Parameter {
    /// The flow velocity v.
    FlowVelocity,
    /// The magnetic load P (proportional to Ba).
    MagneticLoad,
    /// The field angle alpha.
    FieldAngle,
}

impl Parameter {
    /// The parameter's value in `loads`.
    pub fn value(self, loads: &Loads) -> f64 {
        match self {
            Parameter::FlowVelocity => loads.v,
            Parameter::MagneticLoad => loads.p,
            Parameter::FieldAngle => loads.alpha,
        }
    }

    /// `loads` with the parameter set to `x` (steady: dv/dtau = 0).
    pub fn with(self, loads: &Loads, x: f64) -> Loads {
        let mut l = Loads { v_rate: 0.0, ..*loads };
        match self {
            Parameter::FlowVelocity => l.v = x,
            Parameter::MagneticLoad => l.p = x,
            Parameter::FieldAngle => l.alpha = x,
        }
        l
    }

    pub(super) fn name(self) -> &'static str {
        match self {
            Parameter::FlowVelocity => "v",
            Parameter::MagneticLoad => "P",
            Parameter::FieldAngle => "alpha",
        }
    }
}

/// Why a branch could not be followed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BranchError {
    #[error(transparent)]
    Model(#[from] ModelError),
    #[error(transparent)]
    Statics(#[from] StaticsError),
    #[error(transparent)]
    Stability(#[from] StabilityError),
    /// The continuation step fell below its floor (a cusp or a degenerate point).
    #[error("continuation in {parameter} stalled at {parameter} = {at}")]
    Stalled { parameter: &'static str, at: f64 },
    /// No equilibrium at all at the loads: past v_cr the unstable branch ends at a fold and the
    /// branch search finds none.
    #[error("no static equilibrium at v = {v}, P = {p}, alpha = {alpha}: the unstable branch past critical_velocity ends at a fold and the branch search finds none")]
    NoEquilibrium { v: f64, p: f64, alpha: f64 },
    /// The count of stable equilibria asked for beyond the |P| where the branch search is
    /// complete ([`SEARCH_VERIFIED_P`]).
    #[error("the branch search is verified to find every stable equilibrium only for |P| <= {SEARCH_VERIFIED_P} (P = {p})")]
    SearchUnverified { p: f64 },
    /// The dynamics used for a jump failed.
    #[error("the dynamics of a jump at {parameter} = {at} failed: {reason}")]
    Settle { parameter: &'static str, at: f64, reason: String },
}

/// Integrates the dynamics for the jumps of the branch rule (implemented by the simulation
/// floor, which owns the integrators).
pub trait Settle {
    /// Integrate the pipe at the steady `loads` from rest at `q0` until it is at rest at a
    /// stable equilibrium ([`Model::rest_point`]); `None` if it is not within the budget.
    fn settle(&mut self, model: &mut Model, loads: &Loads, q0: &[f64]) -> Result<Option<Vec<f64>>, String>;
}

/// Options of the branch rule.
#[derive(Debug, Clone, Copy)]
pub struct PathOptions {
    /// +1 or -1: at a symmetric branch point with two stable sides, the side whose tip
    /// displacement `eta1` has this sign (the FMU's `buckling_side`).
    pub side: f64,
    /// Largest continuation step in P.
    pub max_step_p: f64,
    /// Largest continuation step in v (fine enough not to skip a flutter crossing).
    pub max_step_v: f64,
    /// Largest continuation step in alpha (rad).
    pub max_step_alpha: f64,
    /// Bisection tolerance of a flutter crossing in v.
    pub tolerance: f64,
}

impl Default for PathOptions {
    fn default() -> Self {
        PathOptions { side: 1.0, max_step_p: 0.5, max_step_v: 0.25, max_step_alpha: 0.1, tolerance: 1e-7 }
    }
}

impl PathOptions {
    /// The largest step in `par` at `lambda`: fixed in v and alpha; in P it grows with |P|
    /// beyond 10 (the stiffness grows like P, so the relative step is what matters).
    pub(super) fn max_step(&self, par: Parameter, lambda: f64) -> f64 {
        match par {
            Parameter::FlowVelocity => self.max_step_v,
            Parameter::MagneticLoad => self.max_step_p * (lambda.abs() / 10.0).max(1.0),
            Parameter::FieldAngle => self.max_step_alpha,
        }
    }
}

/// Something the branch rule met on its path.
#[derive(Debug, Clone, PartialEq)]
pub enum PathEvent {
    /// A branch point: the path switched to the stable branch whose tip displacement is `eta1`.
    BranchPoint { parameter: Parameter, at: f64, eta1: f64 },
    /// A fold or a branch point without a stable side: the pipe snapped, and the dynamics
    /// settled at the equilibrium with tip displacement `eta1` (at `parameter` = `landed`).
    Jump { parameter: Parameter, at: f64, landed: f64, eta1: f64 },
    /// Loss of stability with no stable equilibrium left on the path.
    Loss { parameter: Parameter, at: f64, kind: Instability },
}

/// How the path's equilibrium loses stability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Instability {
    /// Stable up to the end of the scan.
    None,
    /// A complex pair crosses (Hopf): flutter.
    Flutter,
    /// A real eigenvalue crosses (divergence) or a fold, with no stable equilibrium to go to.
    Divergence,
}

impl Instability {
    /// The FMU's Integer output `instability`: 0 none, 1 flutter, 2 divergence or fold.
    pub fn code(self) -> i32 {
        match self {
            Instability::None => 0,
            Instability::Flutter => 1,
            Instability::Divergence => 2,
        }
    }
}

/// The equilibrium the branch rule gives for one set of loads.
#[derive(Debug, Clone)]
pub struct PathEquilibrium {
    /// Generalised coordinates of the equilibrium.
    pub q: Vec<f64>,
    /// Whether it is stable; false when no stable equilibrium was left on the path (the
    /// returned one is then the unstable continuation of the last stable branch).
    pub stable: bool,
    /// Branch points, jumps and losses met on the path, in order.
    pub events: Vec<PathEvent>,
}

/// The critical flow velocity along the branch rule's path at a fixed field.
#[derive(Debug, Clone)]
pub struct PathCritical {
    /// Lowest v >= 0 with no stable equilibrium left on the path; None if stable up to `v_max`.
    pub v_cr: Option<f64>,
    /// Flutter or divergence (None if stable to `v_max`).
    pub kind: Instability,
    /// The report just past the crossing (flutter only).
    pub report: Option<StabilityReport>,
    /// The equilibrium at v_cr (or at v_max).
    pub q_s: Vec<f64>,
    /// Events met on the path.
    pub events: Vec<PathEvent>,
}

/// A stable point `(lambda, q)` of the rule's path, as the continuation accepted it.
pub type Knot = (f64, Vec<f64>);

/// The branch rule's path in v at a fixed field: its stable points from v = 0 to the loss of
/// stability (or `v_max`), from which the equilibrium at any v is one short continuation away.
#[derive(Debug, Clone)]
pub struct FlowPath {
    /// The field (P, alpha).
    pub p: f64,
    pub alpha: f64,
    /// P at which the field's application at rest lost stability with nothing stable to go to
    /// (then `knots` holds that point, at v = 0).
    pub rest_loss: Option<f64>,
    /// Stable points in increasing v; the first at v = 0, the last at the loss (or v_max).
    pub knots: Vec<Knot>,
    /// The critical velocity along the path.
    pub critical: PathCritical,
}

/// The derivative in `par` of a quantity `eval(loads)` that is linear in P cos(alpha),
/// P sin(alpha) and v^2 (K and K_q, M19-M20), from exact differences of its values.
fn load_combination<T>(par: Parameter, base: &Loads, mut eval: impl FnMut(Loads) -> Result<T, ModelError>) -> Result<T, ModelError>
where
    T: Clone + std::ops::Sub<Output = T> + std::ops::Mul<f64, Output = T>,
{
    match par {
        Parameter::MagneticLoad => {
            let k1 = eval(Loads { p: 1.0, ..*base })?;
            let k0 = eval(Loads { p: 0.0, ..*base })?;
            Ok(k1 - k0)
        }
        Parameter::FlowVelocity => {
            let k1 = eval(Loads { v: 1.0, ..*base })?;
            let k0 = eval(Loads { v: 0.0, ..*base })?;
            Ok((k1 - k0) * (2.0 * base.v))
        }
        Parameter::FieldAngle => {
            let k0 = eval(Loads { p: 0.0, ..*base })?;
            let a = eval(Loads { p: 1.0, alpha: 0.0, ..*base })? - k0.clone();
            let b = eval(Loads { p: 1.0, alpha: std::f64::consts::FRAC_PI_2, ..*base })? - k0;
            let (s, c) = base.alpha.sin_cos();
            Ok((b * c - a * s) * base.p)
        }
    }
}

/// A branch traced through folds and branch points, stable and unstable parts alike (for
/// bifurcation diagrams).
#[derive(Debug, Clone, Default)]
pub struct BranchTrace {
    /// `(lambda, q, stable)` in the order of the arclength.
    pub points: Vec<(f64, Vec<f64>, bool)>,
    /// Folds (the branch turns back in lambda, `det K_q` changes sign).
    pub folds: Vec<Knot>,
    /// Branch points (`det K_q` changes sign on a branch that goes on, or the branch turns
    /// back through the vertex of a pitchfork).
    pub branch_points: Vec<Knot>,
    /// Hopf points (a complex pair crosses), for v != 0.
    pub hopf_points: Vec<Knot>,
}

impl Model {
    /// `dK/d lambda` at q for one load (exact: K is linear in P cos(alpha), P sin(alpha) and
    /// v^2, eq. 26, so differences of residuals give the derivative without truncation).
    pub fn load_derivative(&mut self, q: &[f64], loads: &Loads, par: Parameter) -> Result<DVector<f64>, ModelError> {
        let base = Loads { v_rate: 0.0, ..*loads };
        load_combination(par, &base, |l| self.static_residual(q, &l, None))
    }

    /// `dK_q/d lambda` at q for one load (docs/model.md M33): the same exact differences as
    /// [`Model::load_derivative`], of the Jacobian M20 (also linear in P cos(alpha), P sin(alpha), v^2).
    pub fn load_derivative_of_stiffness(&mut self, q: &[f64], loads: &Loads, par: Parameter) -> Result<DMatrix<f64>, ModelError> {
        let base = Loads { v_rate: 0.0, ..*loads };
        let n = self.modes();
        load_combination(par, &base, |l| {
            let mut kq = DMatrix::zeros(n, n);
            self.static_residual(q, &l, Some(&mut kq))?;
            Ok(kq)
        })
    }

    /// The stable equilibrium near a state (q, p) of the dynamics at `loads`, if the state is
    /// at rest there: Newton from q converges to a stable q* with `|q - q*|` and `|p|` below
    /// 1e-3 (max-norm). Used to end the integration of a jump.
    pub fn rest_point(&mut self, loads: &Loads, q: &[f64], p: &[f64]) -> Result<Option<Vec<f64>>, BranchError> {
        if p.iter().any(|x| x.abs() > 1e-3) {
            return Ok(None);
        }
        let loads = Loads { v_rate: 0.0, ..*loads };
        let Ok(sol) = self.newton_static(&loads, q, NewtonOptions::default()) else {
            return Ok(None);
        };
        if sol.q.iter().zip(q).any(|(a, b)| (a - b).abs() > 1e-3) {
            return Ok(None);
        }
        Ok(self.is_stable(&sol.q, &loads)?.then_some(sol.q))
    }

    /// `q` moved by 1e-3 along the null (least singular) vector of `K_q` at `loads`, to the
    /// side where the tip displacement eta1 grows with the sign of `side`: the start of a jump's
    /// dynamics, so that a symmetric point (no force to leave it) still leaves it.
    pub fn nudged_towards(&mut self, q: &[f64], loads: &Loads, side: f64) -> Result<Vec<f64>, ModelError> {
        let n = self.modes();
        let mut kq = DMatrix::zeros(n, n);
        self.static_residual(q, &Loads { v_rate: 0.0, ..*loads }, Some(&mut kq))?;
        let svd = kq.svd(false, true);
        let k = svd.singular_values.imin();
        let phi: Vec<f64> = svd.v_t.expect("requested").row(k).iter().cloned().collect();
        let eta0 = self.tip_displacement(q)?.eta1;
        let probe: Vec<f64> = q.iter().zip(&phi).map(|(a, b)| a + 1e-3 * b).collect();
        let sign = if (self.tip_displacement(&probe)?.eta1 - eta0) * side < 0.0 { -1.0 } else { 1.0 };
        Ok(q.iter().zip(&phi).map(|(a, b)| a + sign * 1e-3 * b).collect())
    }

    /// Whether an equilibrium with stiffness matrix `kq` (= dK/dq) passes the static test:
    /// `det K_q > 0`, necessary for stability since the eigenvalues of the linearisation
    /// multiply to det(M^-1 K_q); at v = 0, where the problem is conservative, `K_q` positive
    /// definite, which is the whole test.
    pub fn statically_stable(kq: &DMatrix<f64>, v: f64) -> bool {
        if v == 0.0 {
            return (0.5 * (kq + kq.transpose())).cholesky().is_some();
        }
        kq.clone().lu().determinant() > 0.0
    }

    /// Whether the equilibrium q of the steady `loads` is stable (docs/model.md, section 6;
    /// at v = 0, K_q positive definite).
    pub fn is_stable(&mut self, q: &[f64], loads: &Loads) -> Result<bool, BranchError> {
        let mut t = Tracer { model: self, base: *loads, par: Parameter::FlowVelocity, memo: None };
        let x = t.point(q, loads.v);
        Ok(t.stability(&x)?.0)
    }
}
