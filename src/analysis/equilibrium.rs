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

use nalgebra::DVector;

use super::cache::{LoadKey, EQUILIBRIUM_STEP};
use super::{AnalysisError, Equilibrium, Tracker};
use crate::model::branches::Parameter;
use crate::model::statics::NewtonOptions;
use crate::model::Loads;
use crate::simulation::DynamicSettle;

/// Within this distance of v_cr the equilibrium is solved on the path (the path locates v_cr
/// to `PathOptions::tolerance` = 1e-7, and which side a v is on decides `stable`).
const CROSSING_BAND: f64 = 1e-6;

/// The real part above which an equilibrium counts as unstable (the branch rule's test).
const UNSTABLE_REAL: f64 = 1e-12;

/// The followed equilibrium at one set of loads.
#[derive(Debug, Clone)]
pub(super) struct Followed {
    pub key: LoadKey,
    pub value: Equilibrium,
    det_positive: bool,
}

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
                        self.fell_back("the followed equilibrium", key, why);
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
                let det_positive = self.det_positive(&eq.q, &loads)?;
                Followed { key, value: Equilibrium { q: eq.q, stable: eq.stable, margin }, det_positive }
            }
        };
        let value = next.value.clone();
        self.followed = Some(next);
        Ok(value)
    }

    /// Whether `det K_q > 0` at the equilibrium q of `loads`.
    fn det_positive(&mut self, q: &[f64], loads: &Loads) -> Result<bool, AnalysisError> {
        let n = q.len();
        let mut kq = nalgebra::DMatrix::zeros(n, n);
        self.model.static_residual(q, loads, Some(&mut kq))?;
        Ok(kq.lu().determinant() > 0.0)
    }

    /// The equilibrium at `key` carried from `prev`, or why it cannot be.
    fn track_equilibrium(&mut self, prev: &Followed, key: LoadKey) -> Result<Followed, &'static str> {
        let field = self.field.as_ref().ok_or("no path")?;
        let v_cr = field.hopf_velocity().ok_or("the path is not lost at a Hopf point")?;
        if !EQUILIBRIUM_STEP.contains(prev.key, key) {
            return Err("the loads moved more than one continuation step");
        }
        let (v, p, alpha) = key;
        if v == 0.0 || (v - v_cr).abs() <= CROSSING_BAND || (prev.key.0 - v_cr).abs() <= CROSSING_BAND {
            return Err("at rest or at the crossing, where the branch rule decides");
        }
        let from = Loads::steady(prev.key.0, prev.key.1, prev.key.2);
        let loads = Loads::steady(v, p, alpha);
        let q0 = &prev.value.q;
        // Predictor: K_q dq = -sum_k dK/dlambda_k dlambda_k at the last equilibrium.
        let n = q0.len();
        let mut kq = nalgebra::DMatrix::zeros(n, n);
        self.model.static_residual(q0, &from, Some(&mut kq)).map_err(|_| "no stiffness at the last equilibrium")?;
        let mut rhs = DVector::zeros(n);
        for (par, d) in
            [(Parameter::FlowVelocity, v - from.v), (Parameter::MagneticLoad, p - from.p), (Parameter::FieldAngle, alpha - from.alpha)]
        {
            if d != 0.0 {
                rhs -= self.model.load_derivative(q0, &from, par).map_err(|_| "no load derivative")? * d;
            }
        }
        let dq = kq.lu().solve(&rhs).ok_or("K_q is singular at the last equilibrium")?;
        let guess: Vec<f64> = q0.iter().zip(dq.iter()).map(|(a, b)| a + b).collect();
        let sol = self.model.newton_static(&loads, &guess, NewtonOptions::default()).map_err(|_| "Newton did not converge")?;
        // The root must stay near the predictor (another branch's roots are far): within the
        // predicted step, plus a share of the loads' step for what the first order misses (the
        // flow enters K as v^2, so at rest its first-order step is zero).
        let correction = sol.q.iter().zip(&guess).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        if correction > dq.amax() + 0.05 * EQUILIBRIUM_STEP.distance(prev.key, key) + 1e-9 {
            return Err("Newton's root is farther from the predictor than the step");
        }
        let det_positive = sol.stiffness.clone().lu().determinant() > 0.0;
        if det_positive != prev.det_positive {
            return Err("det K_q changed sign (a fold or branch point between the loads)");
        }
        // On a path lost at a Hopf point the branch is stable below v_cr and unstable above it;
        // with eigenvalues, that is checked.
        let (stable, margin) = if self.margins {
            let report = self.model.stability_at(&sol.q, &loads).map_err(|_| "no eigenvalues")?;
            (report.max_real <= UNSTABLE_REAL, report.max_real)
        } else {
            (v < v_cr, f64::NAN)
        };
        if (v < v_cr) != stable {
            return Err("the stability does not match the side of v_cr");
        }
        Ok(Followed { key, value: Equilibrium { q: sol.q, stable, margin }, det_positive })
    }
}
