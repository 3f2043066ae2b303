//! The followed equilibrium: the branch rule's equilibrium of the current loads and its
//! stability margin, carried from the last loads by tangent-predicted Newton.
//!
//! On a path lost at a Hopf point the equilibrium is one smooth branch from rest through v_cr
//! (the branch rule's unstable continuation above v_cr is the same branch), so where the path
//! is trackable ([`super::crossing`]) and the loads moved by at most [`EQUILIBRIUM_STEP`], the
//! new equilibrium is Newton's root from the predictor `q + dq/dlambda dlambda` (M33: `K_q dq =
//! -K_lambda dlambda`). It is accepted if the correction is small beside the predicted step
//! and `det K_q` kept its sign (no fold or branch point between); within [`CROSSING_BAND`] of
//! v_cr, where the path's own bisection decides stable or not, the branch rule is asked.

use nalgebra::{DMatrix, DVector};

use super::cache::{LoadKey, EQUILIBRIUM_STEP};
use super::{AnalysisError, Equilibrium, Tracker};
use crate::model::branches::Parameter;
use crate::model::stability::StabilityReport;
use crate::model::statics::NewtonOptions;
use crate::model::Loads;
use crate::simulation::DynamicSettle;

/// Within this distance of v_cr the equilibrium is solved on the path (the path locates v_cr
/// to `PathOptions::tolerance` = 1e-7, and which side a v is on decides `stable`).
const CROSSING_BAND: f64 = 1e-6;

/// The chord iteration gives up when a step is more than this fraction of the one before (it
/// contracts by about the relative change of K_q, small between nearby loads).
const CHORD_CONTRACTION: f64 = 0.05;

/// The real part above which an equilibrium counts as unstable (the branch rule's test).
const UNSTABLE_REAL: f64 = 1e-12;

/// The followed equilibrium at one set of loads.
#[derive(Debug, Clone)]
pub(super) struct Followed {
    pub key: LoadKey,
    pub value: Equilibrium,
    det_positive: bool,
    /// `K_q` at this equilibrium (the next step's predictor and chord matrix).
    stiffness: DMatrix<f64>,
    /// The followed equilibria up to this one, oldest first, while each was carried from the
    /// one before (the predictor's points, at most [`PREDICTOR_POINTS`]).
    history: Vec<(LoadKey, Vec<f64>)>,
}

/// q at `key` extrapolated from the last followed equilibria `history` (oldest first) when
/// they and `key` lie on one line in the loads (a ramp or sweep); None otherwise.
fn extrapolate(history: &[(LoadKey, Vec<f64>)], key: LoadKey) -> Option<Vec<f64>> {
    let points: Vec<[f64; 3]> = history.iter().map(|(k, _)| [k.0, k.1, k.2]).collect();
    let w = super::predictor::weights(&points, [key.0, key.1, key.2])?;
    Some(super::predictor::combine(&w, history.iter().map(|(_, q)| &q[..])))
}

/// Equilibria the predictor extrapolates from: three, a parabola along the loads' motion.
const PREDICTOR_POINTS: usize = 3;

impl Tracker {
    /// The branch rule's equilibrium at `key` with its margin (computed, carried or cached).
    pub(super) fn equilibrium(&mut self, key: LoadKey) -> Result<Equilibrium, AnalysisError> {
        let (v, p, alpha) = key;
        self.field((p, alpha))?;
        if let Some(f) = self.followed.as_ref().filter(|f| f.key == key) {
            return Ok(f.value.clone());
        }
        let tracked = match self.followed.take() {
            Some(prev) => match self.track_equilibrium(&prev, key) {
                Ok(next) => Some(next),
                Err(why) => {
                    if self.field.as_ref().is_some_and(|f| f.trackable()) && EQUILIBRIUM_STEP.contains(prev.key, key) {
                        self.fell_back(super::Tracked::Equilibrium, key, why);
                    }
                    None
                }
            },
            None => None,
        };
        let next = match tracked {
            Some(f) => {
                self.counts.tracked_equilibria += 1;
                f
            }
            None => {
                self.counts.fresh_equilibria += 1;
                let path = &self.field.as_ref().expect("computed above").path;
                let eq = self.model.equilibrium_on_path(path, v, &self.opts, &mut DynamicSettle::default())?;
                let loads = Loads::steady(v, p, alpha);
                let margin = if self.margins {
                    self.model.stability_at(&eq.q, &loads).map_err(crate::model::branches::BranchError::from)?.max_real
                } else {
                    f64::NAN
                };
                let n = eq.q.len();
                let mut stiffness = DMatrix::zeros(n, n);
                self.model.static_residual(&eq.q, &loads, Some(&mut stiffness))?;
                let det_positive = stiffness.clone().lu().determinant() > 0.0;
                Followed {
                    key,
                    history: vec![(key, eq.q.clone())],
                    value: Equilibrium { q: eq.q, stable: eq.stable, margin },
                    det_positive,
                    stiffness,
                }
            }
        };
        let value = next.value.clone();
        self.followed = Some(next);
        Ok(value)
    }

    /// The root of K at `loads` by the chord iteration `q -= kq^-1 K(q)` from `guess` to
    /// Newton's tolerance (|K| <= 1e-12), or None if it contracts too slowly.
    fn chord(&mut self, loads: &Loads, guess: &[f64], kq: &DMatrix<f64>) -> Option<Vec<f64>> {
        let lu = kq.clone().lu();
        let mut q = guess.to_vec();
        let mut last = f64::INFINITY;
        for _ in 0..8 {
            let k = self.model.static_residual(&q, loads, None).ok()?;
            if k.amax() <= NewtonOptions::default().tolerance {
                return Some(q);
            }
            let step = lu.solve(&k)?;
            let size = step.amax();
            if !size.is_finite() || size > CHORD_CONTRACTION * last {
                return None;
            }
            for (x, d) in q.iter_mut().zip(step.iter()) {
                *x -= d;
            }
            last = size;
        }
        None
    }

    /// The equilibrium at `key` carried from `prev`, or why it cannot be.
    fn track_equilibrium(&mut self, prev: &Followed, key: LoadKey) -> Result<Followed, &'static str> {
        let field = self.field.as_ref().ok_or("no path")?;
        let v_cr = field.hopf_velocity().ok_or("the path is not lost at a Hopf point")?;
        if !EQUILIBRIUM_STEP.contains(prev.key, key) {
            return Err("the loads moved more than one continuation step");
        }
        if super::cache::reaches_axis(prev.key.2, key.2) {
            return Err("the field angle reached the pipe's axis (a multiple of pi)");
        }
        let (v, p, alpha) = key;
        if v == 0.0 || (v - v_cr).abs() <= CROSSING_BAND || (prev.key.0 - v_cr).abs() <= CROSSING_BAND {
            return Err("at rest or at the crossing, where the branch rule decides");
        }
        let from = Loads::steady(prev.key.0, prev.key.1, prev.key.2);
        let loads = Loads::steady(v, p, alpha);
        let q0 = &prev.value.q;
        // Predictor: the parabola (or secant) through the last equilibria along a ramp, else the tangent
        // K_q dq = -sum_k dK/dlambda_k dlambda_k at the last one.
        let guess = match extrapolate(&prev.history, key) {
            Some(g) => g,
            None => {
                let mut rhs = DVector::zeros(q0.len());
                for (par, d) in [
                    (Parameter::FlowVelocity, v - from.v),
                    (Parameter::MagneticLoad, p - from.p),
                    (Parameter::FieldAngle, alpha - from.alpha),
                ] {
                    if d != 0.0 {
                        rhs -= self.model.load_derivative(q0, &from, par).map_err(|_| "no load derivative")? * d;
                    }
                }
                let dq = prev.stiffness.clone().lu().solve(&rhs).ok_or("K_q is singular at the last equilibrium")?;
                q0.iter().zip(dq.iter()).map(|(a, b)| a + b).collect()
            }
        };
        let step = guess.iter().zip(q0).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        // Chord Newton: K_q of the last equilibrium, one residual an iteration; the full Newton
        // where it contracts too slowly (its K_q is then the root's).
        let (q, mut stiffness) = match self.chord(&loads, &guess, &prev.stiffness) {
            Some(q) => (q, None),
            None => {
                let sol = self.model.newton_static(&loads, &guess, NewtonOptions::default()).map_err(|_| "Newton did not converge")?;
                (sol.q, Some(sol.stiffness))
            }
        };
        // The root must stay near the predictor (another branch's roots are far): within the
        // predicted step, plus a share of the loads' step for what the first order misses (the
        // flow enters K as v^2, so at rest its first-order step is zero).
        let correction = q.iter().zip(&guess).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        if correction > step + 0.05 * EQUILIBRIUM_STEP.distance(prev.key, key) + 1e-9 {
            return Err("Newton's root is farther from the predictor than the step");
        }
        // On a path lost at a Hopf point the branch is stable below v_cr and unstable above it;
        // with eigenvalues (whose linearisation brings K_q at the root), that is checked.
        let (stable, margin) = if self.margins {
            let lin = self.model.linearise(&q, &loads).map_err(|_| "no linearisation")?;
            stiffness = Some(lin.stiffness.clone());
            let report = StabilityReport::from_eigenvalues(lin.eigenvalues().map_err(|_| "no eigenvalues")?);
            (report.max_real <= UNSTABLE_REAL, report.max_real)
        } else {
            (v < v_cr, f64::NAN)
        };
        // det K_q at the root, at every step (a fold or branch point between would flip it; the
        // chord's contraction alone does not see a simple eigenvalue of K_q pass through zero).
        let stiffness = match stiffness {
            Some(k) => k,
            None => {
                let mut k = DMatrix::zeros(q.len(), q.len());
                self.model.static_residual(&q, &loads, Some(&mut k)).map_err(|_| "no stiffness at the root")?;
                k
            }
        };
        let det_positive = stiffness.clone().lu().determinant() > 0.0;
        if det_positive != prev.det_positive {
            return Err("det K_q changed sign (a fold or branch point between the loads)");
        }
        if (v < v_cr) != stable {
            return Err("the stability does not match the side of the critical flow");
        }
        let history =
            prev.history.iter().skip(prev.history.len().saturating_sub(PREDICTOR_POINTS - 1)).cloned().chain([(key, q.clone())]).collect();
        Ok(Followed { key, value: Equilibrium { q, stable, margin }, det_positive, stiffness, history })
    }
}
