//! The branch rule (docs/physics.md, "Branches of equilibria"): the field applied at rest, then
//! the flow raised, along stable branches, switching at branch points and jumping at folds.

use nalgebra::{DMatrix, DVector};

use super::continuation::{Point, Tracer, WalkEnd};
use super::{BranchError, FlowPath, Instability, Knot, Parameter, PathCritical, PathEquilibrium, PathEvent, PathOptions, Settle};
use crate::model::stability::StabilityReport;
use crate::model::statics::NewtonOptions;
use crate::model::{Loads, Model, ModelError};

impl Model {
    /// Follow the stable branch in `par` from the stable equilibrium `q0` of `base` to the
    /// value `target`, by the branch rule (switch at branch points, jump at folds); with
    /// `watch_flutter`, stop at the first Hopf crossing. Returns the end point, its stability,
    /// the events, and the loss (parameter value and kind) if stability was lost.
    #[allow(clippy::type_complexity, clippy::too_many_arguments)]
    fn follow_rule(
        &mut self,
        par: Parameter,
        base: &Loads,
        q0: &[f64],
        target: f64,
        opts: &PathOptions,
        settle: &mut dyn Settle,
        watch_flutter: bool,
        events: &mut Vec<PathEvent>,
        knots: &mut Vec<Knot>,
    ) -> Result<(Vec<f64>, Option<(f64, Instability, Option<StabilityReport>)>), BranchError> {
        let n = self.modes();
        let mut tr = Tracer { model: self, base: *base, par, memo: None };
        let start = par.value(base);
        let dir = if target >= start { 1.0 } else { -1.0 };
        let mut x = tr.point(q0, start);
        knots.push((start, q0.to_vec()));
        let mut jumps = 0;
        loop {
            let Some(t) = tr.forward_tangent(&x, dir)? else {
                // Singular at the start: treat as a singular point with the parameter's axis.
                let mut e = DVector::zeros(n + 1);
                e[n] = dir;
                let end = tr.handle_singular(&x, &e, dir, target, opts, settle, events, &mut jumps)?;
                match end {
                    Some(xn) => {
                        knots.push((xn[n], xn.as_slice()[..n].to_vec()));
                        x = xn;
                        continue;
                    }
                    None => return Ok((x.as_slice()[..n].to_vec(), Some((x[n], Instability::Divergence, None)))),
                }
            };
            match tr.walk(x.clone(), t, target, opts, watch_flutter, knots)? {
                WalkEnd::Reached(xe) => return Ok((xe.as_slice()[..n].to_vec(), None)),
                WalkEnd::Hopf(at, xa, rep) => {
                    events.push(PathEvent::Loss { parameter: par, at, kind: Instability::Flutter });
                    return Ok((xa.as_slice()[..n].to_vec(), Some((at, Instability::Flutter, Some(rep)))));
                }
                WalkEnd::Singular(xs, ts) => match tr.handle_singular(&xs, &ts, dir, target, opts, settle, events, &mut jumps)? {
                    Some(xn) => {
                        knots.push((xn[n], xn.as_slice()[..n].to_vec()));
                        x = xn;
                    }
                    None => {
                        events.push(PathEvent::Loss { parameter: par, at: xs[n], kind: Instability::Divergence });
                        return Ok((xs.as_slice()[..n].to_vec(), Some((xs[n], Instability::Divergence, None))));
                    }
                },
            }
        }
    }

    /// The branch rule's equilibrium at the steady `loads`: the field applied gradually at
    /// rest (P from 0 at angle alpha, v = 0), then v from 0 to its value.
    pub fn path_equilibrium(&mut self, loads: &Loads, opts: &PathOptions, settle: &mut dyn Settle) -> Result<PathEquilibrium, BranchError> {
        let loads = Loads { v_rate: 0.0, ..*loads };
        loads.validate().map_err(ModelError::from)?;
        let mut events = Vec::new();
        let mut knots = Vec::new();
        let (q_rest, loss) = self.field_at_rest(loads.p, loads.alpha, opts, settle, &mut events)?;
        if let Some((at, _, _)) = loss {
            // No stable equilibrium even at rest: the unstable branch continued to the loads.
            let q = self.unstable_continuation(&Loads { v: 0.0, p: at, ..loads }, &q_rest, &loads)?;
            return Ok(PathEquilibrium { q, stable: false, events });
        }
        if loads.v == 0.0 {
            return Ok(PathEquilibrium { q: q_rest, stable: true, events });
        }
        let at_rest = Loads { v: 0.0, ..loads };
        let (q, loss) =
            self.follow_rule(Parameter::FlowVelocity, &at_rest, &q_rest, loads.v, opts, settle, true, &mut events, &mut knots)?;
        self.finish_on_path(q, loss, &loads, events)
    }

    /// The path's end: stable where no loss was met, else the unstable continuation from the
    /// loss to the loads.
    fn finish_on_path(
        &mut self,
        q: Vec<f64>,
        loss: Option<(f64, Instability, Option<StabilityReport>)>,
        loads: &Loads,
        events: Vec<PathEvent>,
    ) -> Result<PathEquilibrium, BranchError> {
        let Some((at, _, _)) = loss else {
            return Ok(PathEquilibrium { q, stable: true, events });
        };
        let q = self.unstable_continuation(&Loads { v: at, ..*loads }, &q, loads)?;
        let stable = self.is_stable(&q, loads)?;
        Ok(PathEquilibrium { q, stable, events })
    }

    /// The stable equilibrium at v = 0 for the field (P, alpha) applied gradually from P = 0.
    #[allow(clippy::type_complexity)]
    pub fn field_at_rest(
        &mut self,
        p: f64,
        alpha: f64,
        opts: &PathOptions,
        settle: &mut dyn Settle,
        events: &mut Vec<PathEvent>,
    ) -> Result<(Vec<f64>, Option<(f64, Instability, Option<StabilityReport>)>), BranchError> {
        let n = self.modes();
        let base = Loads::steady(0.0, 0.0, alpha);
        let zero = vec![0.0; n];
        let mut knots = Vec::new();
        self.follow_rule(Parameter::MagneticLoad, &base, &zero, p, opts, settle, false, events, &mut knots)
    }

    /// The branch rule's path in v from 0 to `v_max` at the field (P, alpha): its stable points
    /// and the critical velocity, the lowest v at which no stable equilibrium remains on it.
    pub fn flow_path(
        &mut self,
        p: f64,
        alpha: f64,
        v_max: f64,
        opts: &PathOptions,
        settle: &mut dyn Settle,
    ) -> Result<FlowPath, BranchError> {
        Loads::steady(v_max, p, alpha).validate().map_err(ModelError::from)?;
        let mut events = Vec::new();
        let (q_rest, loss) = self.field_at_rest(p, alpha, opts, settle, &mut events)?;
        if let Some((at, _, _)) = loss {
            let critical = PathCritical { v_cr: Some(0.0), kind: Instability::Divergence, report: None, q_s: q_rest.clone(), events };
            return Ok(FlowPath { p, alpha, rest_loss: Some(at), knots: vec![(0.0, q_rest)], critical });
        }
        let at_rest = Loads::steady(0.0, p, alpha);
        let mut knots = Vec::new();
        let (q, loss) = self.follow_rule(Parameter::FlowVelocity, &at_rest, &q_rest, v_max, opts, settle, true, &mut events, &mut knots)?;
        let critical = match loss {
            None => PathCritical { v_cr: None, kind: Instability::None, report: None, q_s: q, events },
            Some((at, kind, report)) => {
                knots.retain(|(v, _)| *v <= at);
                knots.push((at, q.clone()));
                PathCritical { v_cr: Some(at), kind, report, q_s: q, events }
            }
        };
        Ok(FlowPath { p, alpha, rest_loss: None, knots, critical })
    }

    /// The branch rule's equilibrium at flow velocity v on a computed path: one continuation
    /// from the path's last stable point at or below v (the same equilibrium as
    /// [`Model::path_equilibrium`], whatever v was asked before).
    pub fn equilibrium_on_path(
        &mut self,
        path: &FlowPath,
        v: f64,
        opts: &PathOptions,
        settle: &mut dyn Settle,
    ) -> Result<PathEquilibrium, BranchError> {
        let loads = Loads::steady(v, path.p, path.alpha);
        loads.validate().map_err(ModelError::from)?;
        let (v0, q0) = path.knots.first().cloned().ok_or(BranchError::Stalled { parameter: "v", at: v })?;
        if let Some(at) = path.rest_loss {
            let q = self.unstable_continuation(&Loads { v: 0.0, p: at, ..loads }, &q0, &loads)?;
            return Ok(PathEquilibrium { q, stable: false, events: Vec::new() });
        }
        if let Some(v_cr) = path.critical.v_cr {
            if v > v_cr {
                let q = &path.knots.last().expect("non-empty").1;
                let q = self.unstable_continuation(&Loads { v: v_cr, ..loads }, q, &loads)?;
                let stable = self.is_stable(&q, &loads)?;
                return Ok(PathEquilibrium { q, stable, events: Vec::new() });
            }
        }
        let (vk, qk) =
            if v < v0 { (v0, q0) } else { path.knots.iter().rev().find(|(vk, _)| *vk <= v).cloned().expect("the first knot is at v = 0") };
        if vk == v {
            return Ok(PathEquilibrium { q: qk, stable: true, events: Vec::new() });
        }
        let base = Loads { v: vk, ..loads };
        let mut events = Vec::new();
        let mut knots = Vec::new();
        let (q, loss) = self.follow_rule(Parameter::FlowVelocity, &base, &qk, v, opts, settle, true, &mut events, &mut knots)?;
        self.finish_on_path(q, loss, &loads, events)
    }

    /// The equilibrium reported where no stable one is left on the path: the unstable branch
    /// continued (natural parameter, Newton) from the equilibrium `q` of `from` to the loads
    /// `to`; where that branch ends at a fold, the least unstable equilibrium the branch search
    /// finds at `to` (smallest largest real part).
    fn unstable_continuation(&mut self, from: &Loads, q: &[f64], to: &Loads) -> Result<Vec<f64>, BranchError> {
        let mut x = q.to_vec();
        let steps = 64;
        let mut continued = true;
        for k in 1..=steps {
            let s = k as f64 / steps as f64;
            let l = Loads {
                v: from.v + s * (to.v - from.v),
                p: from.p + s * (to.p - from.p),
                alpha: from.alpha + s * (to.alpha - from.alpha),
                ..Loads::default()
            };
            match self.newton_static(&l, &x, NewtonOptions::default()) {
                Ok(sol) => x = sol.q,
                Err(_) => {
                    continued = false;
                    break;
                }
            }
        }
        if continued {
            return Ok(x);
        }
        self.least_unstable_equilibrium(to, &[q.to_vec()])?.ok_or(BranchError::NoEquilibrium { v: to.v, p: to.p, alpha: to.alpha })
    }

    /// Among the equilibria the branch search finds at `loads` (seeded with `known`), the one
    /// with the smallest largest real part (the least unstable); None if it finds none.
    pub fn least_unstable_equilibrium(&mut self, loads: &Loads, known: &[Vec<f64>]) -> Result<Option<Vec<f64>>, BranchError> {
        let to = Loads { v_rate: 0.0, ..*loads };
        let mut best: Option<(f64, Vec<f64>)> = None;
        for (qe, _) in self.equilibria(&to, known)? {
            let margin = if to.v == 0.0 {
                let mut kq = DMatrix::zeros(qe.len(), qe.len());
                self.static_residual(&qe, &to, Some(&mut kq))?;
                -0.5 * (&kq + kq.transpose()).symmetric_eigenvalues().min()
            } else {
                self.stability_at(&qe, &to)?.max_real
            };
            if best.as_ref().is_none_or(|(m, _)| margin < *m) {
                best = Some((margin, qe));
            }
        }
        Ok(best.map(|(_, q)| q))
    }

    /// The critical flow velocity along the branch rule's path at the field (P, alpha): the
    /// lowest v in [0, v_max] at which no stable equilibrium remains on it.
    pub fn path_critical_velocity(
        &mut self,
        p: f64,
        alpha: f64,
        v_max: f64,
        opts: &PathOptions,
        settle: &mut dyn Settle,
    ) -> Result<PathCritical, BranchError> {
        Ok(self.flow_path(p, alpha, v_max, opts, settle)?.critical)
    }
}

impl Tracer<'_> {
    /// At the singular point xs (tangent ts) of a stable branch: the stable branch to go on
    /// with (switching at a branch point), or the equilibrium the dynamics settle on after a
    /// jump; None if there is none (a loss of stability).
    #[allow(clippy::too_many_arguments)]
    fn handle_singular(
        &mut self,
        xs: &Point,
        ts: &DVector<f64>,
        dir: f64,
        target: f64,
        opts: &PathOptions,
        settle: &mut dyn Settle,
        events: &mut Vec<PathEvent>,
        jumps: &mut usize,
    ) -> Result<Option<Point>, BranchError> {
        let n = self.n();
        let mut branches = self.stable_branches_from(xs, ts, dir)?;
        if !branches.is_empty() {
            // Both sides of a symmetric branch point are stable: the side of opts.side.
            let mut best = 0;
            let mut best_eta = f64::NEG_INFINITY;
            for (i, (c, _)) in branches.iter().enumerate() {
                let eta = self.model.tip_displacement(&c.as_slice()[..n])?.eta1;
                if opts.side * eta > best_eta {
                    best_eta = opts.side * eta;
                    best = i;
                }
            }
            let (c, _) = branches.swap_remove(best);
            events.push(PathEvent::BranchPoint { parameter: self.par, at: xs[n], eta1: opts.side * best_eta });
            // If the new branch's first point is past the target, solve at the target.
            if (c[n] - target) * dir > 0.0 {
                let frac = ((target - xs[n]) / (c[n] - xs[n])).clamp(0.0, 1.0);
                let w = frac.sqrt();
                let guess: Vec<f64> = (0..n).map(|i| xs[i] + w * (c[i] - xs[i])).collect();
                let sol = self.model.newton_static(&self.loads(target), &guess, NewtonOptions::default())?;
                return Ok(Some(self.point(&sol.q, target)));
            }
            return Ok(Some(c));
        }
        // A jump: the dynamics just past the singular point, nudged along the null vector to
        // the side of opts.side (a symmetric point has no force to leave it).
        *jumps += 1;
        if *jumps > 50 {
            return Err(BranchError::Stalled { parameter: self.par.name(), at: xs[n] });
        }
        let delta = 1e-2 * xs[n].abs().max(1.0);
        let landed = if (xs[n] + dir * delta - target) * dir > 0.0 { target } else { xs[n] + dir * delta };
        let q_s: Vec<f64> = xs.as_slice()[..n].to_vec();
        let start = self.model.nudged_towards(&q_s, &self.loads(xs[n]), opts.side)?;
        let loads = self.loads(landed);
        // No stable equilibrium at all to go to (the branch search finds none): the dynamics
        // cannot come to rest, so there is nothing to integrate.
        if !self.model.has_stable_equilibrium(&loads, std::slice::from_ref(&q_s))? {
            return Ok(None);
        }
        let rest = settle.settle(self.model, &loads, &start).map_err(|reason| BranchError::Settle {
            parameter: self.par.name(),
            at: xs[n],
            reason,
        })?;
        let Some(q_rest) = rest else {
            return Ok(None);
        };
        let eta1 = self.model.tip_displacement(&q_rest)?.eta1;
        events.push(PathEvent::Jump { parameter: self.par, at: xs[n], landed, eta1 });
        Ok(Some(self.point(&q_rest, landed)))
    }
}
