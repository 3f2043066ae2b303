//! The flow path of a field and its critical velocity, tracked across fields as a Hopf point.
//!
//! The full search is the branch rule's path ([`Model::flow_path`]: the field applied at rest,
//! then a continuation in v with a Hopf search at every step). Where the last full path was
//! simple (no branch point and no jump on it, stability lost at a Hopf point) and the new field
//! lies within [`FIELD_TRUST`] of that path's field, the path keeps its shape, so the new one
//! is carried over: the rest equilibrium by Newton from the last one, and v_cr by Newton on the
//! Hopf system `Re lambda(v) = 0` ([`Model::refine_hopf`], M35) from the last crossing,
//! predicted along the direction the field moved. The tracked crossing is accepted only if it
//! is still the rightmost pair of eigenvalues with a gap to the rest, else the full search runs.

use nalgebra::Complex;

use super::cache::{FieldKey, FIELD_TRUST};
use super::{AnalysisError, Critical, Tracker};
use crate::model::branches::{FlowPath, Instability, Parameter, PathCritical, PathEvent};
use crate::model::sensitivity::{CriticalSensitivity, DesignParameter, SensitivityError};
use crate::model::stability::StabilityReport;
use crate::model::statics::NewtonOptions;
use crate::model::{Loads, Model};
use crate::simulation::DynamicSettle;

/// The real part below which the eigenvalues other than the crossing pair must stay for a
/// tracked crossing to be the path's first loss (per tau).
const EIGENVALUE_GAP: f64 = 1e-6;

/// A tracked crossing is accepted once Newton's step on the Hopf system is below this (times
/// max(1, v)): the step applied, the error left is of the order of its square, far below the
/// path's own tolerance of 1e-7 (the sensitivities refine it further, to 1e-12).
const TRACK_STEP: f64 = 1e-5;

/// Crossings the predictor extrapolates from: three, a quadratic in the distance along the
/// field's motion (its error is of the order of the field's step cubed).
const PREDICTOR_POINTS: usize = 3;

/// v_cr and the equilibrium at `key` extrapolated from the last crossings `history` (oldest
/// first) when they and `key` lie on one line in the field (a sweep); None otherwise.
fn predict(history: &[(FieldKey, f64, Vec<f64>)], key: FieldKey) -> Option<(f64, Vec<f64>)> {
    let points: Vec<[f64; 2]> = history.iter().map(|(f, _, _)| [f.0, f.1]).collect();
    let w = super::predictor::weights(&points, [key.0, key.1])?;
    let v = history.iter().zip(&w).map(|((_, v, _), w)| w * v).sum();
    Some((v, super::predictor::combine(&w, history.iter().map(|(_, _, q)| &q[..]))))
}

/// A Hopf crossing: v_cr, the equilibrium there and the crossing eigenvalue (Im > 0).
#[derive(Debug, Clone)]
pub(super) struct HopfCrossing {
    pub v: f64,
    pub q: Vec<f64>,
    pub lambda: Complex<f64>,
}

/// The path of one field and what tracking needs of it.
#[derive(Debug, Clone)]
pub(super) struct FieldAnalysis {
    pub key: FieldKey,
    /// The branch rule's path: computed in full, or carried over (then its knots are the rest
    /// equilibrium and the crossing).
    pub path: FlowPath,
    /// The field of the last full path this one descends from.
    anchor: FieldKey,
    /// The crossing to track from (None: the path cannot be tracked).
    crossing: Option<HopfCrossing>,
    /// The last crossings (field, v_cr, equilibrium), oldest first, this one last: the
    /// predictor's points (at most [`PREDICTOR_POINTS`]).
    history: Vec<(FieldKey, f64, Vec<f64>)>,
    /// dv_cr/d(P, alpha), computed on request.
    sensitivity: Option<Result<CriticalSensitivity, SensitivityError>>,
}

impl FieldAnalysis {
    /// Whether the path has the shape a tracker can follow: lost at a Hopf point, with no
    /// branch point, jump or loss at rest before it.
    pub fn trackable(&self) -> bool {
        self.crossing.is_some()
    }

    /// The critical velocity along the path, if stability is lost at a Hopf point.
    pub fn hopf_velocity(&self) -> Option<f64> {
        self.crossing.as_ref().map(|c| c.v)
    }
}

/// The Hopf crossing of a full path, if it has the shape a tracker can follow.
fn crossing_of(path: &FlowPath) -> Option<HopfCrossing> {
    let c = &path.critical;
    let simple = path.rest_loss.is_none() && c.events.iter().all(|e| matches!(e, PathEvent::Loss { .. }));
    if !simple || c.kind != Instability::Flutter {
        return None;
    }
    let top = c.report.as_ref()?.eigenvalues.first().copied()?;
    let lambda = if top.im < 0.0 { top.conj() } else { top };
    Some(HopfCrossing { v: c.v_cr?, q: c.q_s.clone(), lambda })
}

impl Tracker {
    /// The path of the field `key` (computed, carried over or cached).
    pub(super) fn field(&mut self, key: FieldKey) -> Result<&FieldAnalysis, AnalysisError> {
        if self.field.as_ref().is_some_and(|f| f.key == key) {
            return Ok(self.field.as_ref().expect("checked"));
        }
        let tracked = match self.field.take() {
            Some(prev) => match self.track_field(&prev, key) {
                Ok(next) => Some(next),
                Err(why) => {
                    if prev.trackable() && FIELD_TRUST.contains((0.0, prev.anchor.0, prev.anchor.1), (0.0, key.0, key.1)) {
                        self.fell_back(super::Tracked::CriticalVelocity, (f64::NAN, key.0, key.1), why);
                    }
                    None
                }
            },
            None => None,
        };
        let next = match tracked {
            Some(f) => {
                self.counts.tracked_crossings += 1;
                f
            }
            None => {
                self.counts.full_paths += 1;
                let path = self.model.flow_path(key.0, key.1, self.v_max, &self.opts, &mut DynamicSettle::default())?;
                let crossing = crossing_of(&path);
                let history = crossing.iter().map(|c| (key, c.v, c.q.clone())).collect();
                FieldAnalysis { key, crossing, path, anchor: key, history, sensitivity: None }
            }
        };
        self.field = Some(next);
        Ok(self.field.as_ref().expect("just set"))
    }

    /// The path at `key` carried over from `prev`, or why it cannot be.
    fn track_field(&mut self, prev: &FieldAnalysis, key: FieldKey) -> Result<FieldAnalysis, &'static str> {
        let crossing = prev.crossing.as_ref().ok_or("the last path is not lost at a Hopf point")?;
        if !FIELD_TRUST.contains((0.0, prev.anchor.0, prev.anchor.1), (0.0, key.0, key.1)) {
            return Err("the field moved beyond one continuation step of the last full path");
        }
        if super::cache::reaches_axis(prev.key.1, key.1) {
            return Err("the field angle reached the pipe's axis (a multiple of pi)");
        }
        let (p, alpha) = key;
        // The rest equilibrium, by Newton from the last one; still stable at rest.
        let rest_loads = Loads::steady(0.0, p, alpha);
        let rest_prev = &prev.path.knots.first().ok_or("no rest point")?.1;
        let rest = self.model.newton_static(&rest_loads, rest_prev, NewtonOptions::default()).map_err(|_| "Newton failed at rest")?;
        if !Model::statically_stable(&rest.stiffness, 0.0) {
            return Err("the rest equilibrium lost its stability");
        }
        // v_cr and the equilibrium there predicted along the field's motion (a polynomial
        // through the last crossings while the field keeps its direction), then Newton on the
        // Hopf system.
        let (v_pred, q_pred) = predict(&prev.history, key).unwrap_or((crossing.v, crossing.q.clone()));
        let hopf = self
            .model
            .refine_hopf_to(p, alpha, v_pred, &q_pred, crossing.lambda, TRACK_STEP)
            .map_err(|_| "Newton on the Hopf system did not converge")?;

        let v = hopf.v_cr;
        if !(v > 0.0 && v < self.v_max) {
            return Err("the tracked crossing left the scanned range of the flow");
        }
        let report = StabilityReport::from_eigenvalues(hopf.eigenvalues);
        let lambda = hopf.point.eigenvalue;
        // The crossing pair must be the rightmost, with every other eigenvalue clearly stable.
        let others = report.eigenvalues.iter().filter(|z| (**z - lambda).norm() > 1e-8 && (**z - lambda.conj()).norm() > 1e-8);
        if others.map(|z| z.re).fold(f64::NEG_INFINITY, f64::max) > -EIGENVALUE_GAP {
            return Err("another eigenvalue nears the imaginary axis at the crossing");
        }
        let q = hopf.point.q;
        let critical = PathCritical {
            v_cr: Some(v),
            kind: Instability::Flutter,
            report: Some(report),
            q_s: q.clone(),
            events: vec![PathEvent::Loss { parameter: Parameter::FlowVelocity, at: v, kind: Instability::Flutter }],
        };
        let path = FlowPath { p, alpha, rest_loss: None, knots: vec![(0.0, rest.q), (v, q.clone())], critical };
        Ok(FieldAnalysis {
            key,
            path,
            anchor: prev.anchor,
            crossing: Some(HopfCrossing { v, q: q.clone(), lambda }),
            history: prev
                .history
                .iter()
                .skip(prev.history.len().saturating_sub(PREDICTOR_POINTS - 1))
                .cloned()
                .chain([(key, v, q)])
                .collect(),
            sensitivity: None,
        })
    }

    /// v_cr and its kind at the field `key`.
    pub(super) fn critical(&mut self, key: FieldKey) -> Result<Critical, AnalysisError> {
        let v_max = self.v_max;
        let c = &self.field(key)?.path.critical;
        Ok(Critical { critical_velocity: c.v_cr.unwrap_or(v_max), stable_to_v_max: c.v_cr.is_none(), instability: c.kind.code() })
    }

    /// `dv_cr/dP` and `dv_cr/dalpha` at the field `key`, from the path's crossing.
    pub(super) fn critical_velocity_sensitivity(&mut self, key: FieldKey) -> Result<CriticalSensitivity, AnalysisError> {
        self.field(key)?;
        let f = self.field.as_mut().expect("computed");
        if f.sensitivity.is_none() {
            self.counts.sensitivities += 1;
            let pars = [DesignParameter::MagneticLoad, DesignParameter::FieldAngle];
            f.sensitivity = Some(self.model.critical_velocity_sensitivity(&f.path, &pars));
        }
        Ok(f.sensitivity.clone().expect("computed")?)
    }
}
