//! Pseudo-arclength continuation of `K(q; lambda) = 0` in one load: tangents from the bordered
//! system, the Newton corrector, the sign tests for folds and branch points and their location by
//! bisection, Hopf crossings, the stable branches leaving a singular point, and whole traces.

use nalgebra::{DMatrix, DVector};

use super::{BranchError, BranchTrace, Knot, Parameter, PathOptions};
use crate::model::stability::{InstabilityKind, StabilityReport};
use crate::model::statics::NewtonOptions;
use crate::model::{Loads, Model, ModelError};

/// Largest real part above which an equilibrium counts as unstable.
const UNSTABLE_REAL: f64 = 1e-12;

/// Newton tolerance of the continuation's corrector (max-norm of K).
const CORRECTOR_TOL: f64 = 1e-11;

/// A point (q, lambda) of a branch.
pub(super) type Point = DVector<f64>;

/// How a walk along a stable branch ended.
pub(super) enum WalkEnd {
    /// At the target, stable.
    Reached(Point),
    /// `det K_q` changed sign: a fold or a branch point, located at the point (with the
    /// branch's tangent there).
    Singular(Point, DVector<f64>),
    /// A complex pair crossed (only when watching for flutter): the crossing's parameter and
    /// the last stable point, with the report past the crossing.
    Hopf(f64, Point, StabilityReport),
}

/// `K`, `K_q` and `K_lambda` at a point.
pub(super) type System = (DVector<f64>, DMatrix<f64>, DVector<f64>);

/// The test function whose sign change a bisection locates.
#[derive(Debug, Clone, Copy)]
enum Test {
    /// `det K_q` had this sign at the start.
    Determinant(f64),
    /// The tangent's parameter component had the sign of this direction at the start.
    Direction(f64),
}

/// Continuation of one parameter from a base of loads.
pub(super) struct Tracer<'m> {
    pub(super) model: &'m mut Model,
    pub(super) base: Loads,
    pub(super) par: Parameter,
    /// The last point's `K`, `K_q`, `K_lambda` (the corrector, the determinant test and the
    /// tangent ask for the same point in turn).
    pub(super) memo: Option<(Point, System)>,
}

impl Tracer<'_> {
    pub(super) fn n(&self) -> usize {
        self.model.modes()
    }

    pub(super) fn loads(&self, lambda: f64) -> Loads {
        self.par.with(&self.base, lambda)
    }

    /// K, K_q and K_lambda at x.
    pub(super) fn system(&mut self, x: &Point) -> Result<System, ModelError> {
        if let Some((at, sys)) = &self.memo {
            if at == x {
                return Ok(sys.clone());
            }
        }
        let n = self.n();
        let q = x.as_slice()[..n].to_vec();
        let loads = self.loads(x[n]);
        let mut kq = DMatrix::zeros(n, n);
        let k = self.model.static_residual(&q, &loads, Some(&mut kq))?;
        let kl = self.model.load_derivative(&q, &loads, self.par)?;
        self.memo = Some((x.clone(), (k.clone(), kq.clone(), kl.clone())));
        Ok((k, kq, kl))
    }

    fn bordered(kq: &DMatrix<f64>, kl: &DVector<f64>, t: &DVector<f64>) -> DMatrix<f64> {
        let n = kq.nrows();
        let mut b = DMatrix::zeros(n + 1, n + 1);
        b.view_mut((0, 0), (n, n)).copy_from(kq);
        b.view_mut((0, n), (n, 1)).copy_from(kl);
        b.view_mut((n, 0), (1, n + 1)).copy_from(&t.transpose());
        b
    }

    /// The unit tangent at x, oriented along `t_prev`.
    pub(super) fn tangent(&mut self, x: &Point, t_prev: &DVector<f64>) -> Result<Option<DVector<f64>>, ModelError> {
        let (_, kq, kl) = self.system(x)?;
        let n = self.n();
        let mut rhs = DVector::zeros(n + 1);
        rhs[n] = 1.0;
        let Some(t) = Self::bordered(&kq, &kl, t_prev).lu().solve(&rhs) else {
            return Ok(None);
        };
        let norm = t.norm();
        Ok((norm.is_finite() && norm > 0.0).then(|| t / norm))
    }

    /// Newton's method on `K(x) = 0, t . (x - pred) = 0` (the pseudo-arclength corrector).
    pub(super) fn correct(&mut self, pred: &Point, t: &DVector<f64>, radius: f64) -> Result<Option<Point>, ModelError> {
        let n = self.n();
        let mut x = pred.clone();
        for _ in 0..15 {
            let (k, kq, kl) = match self.system(&x) {
                Ok(s) => s,
                Err(ModelError::NonFinite { .. }) => return Ok(None),
                Err(e) => return Err(e),
            };
            let mut f = DVector::zeros(n + 1);
            f.rows_mut(0, n).copy_from(&k);
            f[n] = t.dot(&(&x - pred));
            if k.amax() <= CORRECTOR_TOL && f[n].abs() <= 1e-13 {
                return Ok(((&x - pred).norm() <= radius).then_some(x));
            }
            let Some(dx) = Self::bordered(&kq, &kl, t).lu().solve(&(-f)) else {
                return Ok(None);
            };
            x += dx;
            if !x.iter().all(|v| v.is_finite()) || (&x - pred).norm() > 4.0 * radius {
                return Ok(None);
            }
        }
        Ok(None)
    }

    /// Sign of `det K_q` at x (0 if singular).
    pub(super) fn det_sign(&mut self, x: &Point) -> Result<f64, ModelError> {
        let (_, kq, _) = self.system(x)?;
        let d = kq.lu().determinant();
        Ok(if d > 0.0 {
            1.0
        } else if d < 0.0 {
            -1.0
        } else {
            0.0
        })
    }

    pub(super) fn point(&self, q: &[f64], lambda: f64) -> Point {
        let mut x = DVector::zeros(q.len() + 1);
        x.rows_mut(0, q.len()).copy_from_slice(q);
        x[q.len()] = lambda;
        x
    }

    /// The tangent at a regular point x oriented towards increasing `dir * lambda`.
    pub(super) fn forward_tangent(&mut self, x: &Point, dir: f64) -> Result<Option<DVector<f64>>, ModelError> {
        let n = self.n();
        let mut e = DVector::zeros(n + 1);
        e[n] = dir;
        let Some(mut t) = self.tangent(x, &e)? else {
            return Ok(None);
        };
        if t[n] * dir < 0.0 {
            t = -t;
        }
        Ok(Some(t))
    }

    /// Whether the equilibrium x is stable (`K_q` positive definite at v = 0, where the
    /// problem is conservative; the eigenvalues otherwise) and the report for v != 0.
    pub(super) fn stability(&mut self, x: &Point) -> Result<(bool, Option<StabilityReport>), BranchError> {
        let n = self.n();
        let loads = self.loads(x[n]);
        let q = x.as_slice()[..n].to_vec();
        if loads.v == 0.0 {
            let (_, kq, _) = self.system(x)?;
            return Ok((Model::statically_stable(&kq, 0.0), None));
        }
        let rep = self.model.stability_at(&q, &loads)?;
        Ok((rep.max_real <= UNSTABLE_REAL, Some(rep)))
    }

    /// Follow the stable branch through x0 (tangent `t0`, oriented towards the target) until
    /// `target`, a singular point, or (if `watch_flutter`) a Hopf crossing.
    pub(super) fn walk(
        &mut self,
        x0: Point,
        t0: DVector<f64>,
        target: f64,
        opts: &PathOptions,
        watch_flutter: bool,
        knots: &mut Vec<Knot>,
    ) -> Result<WalkEnd, BranchError> {
        let n = self.n();
        let dir = if target >= x0[n] { 1.0 } else { -1.0 };
        let (mut x, mut t) = (x0, t0);
        let mut max_dl = opts.max_step(self.par, x[n]);
        let mut det = self.det_sign(&x)?;
        let mut h = max_dl;
        let mut stalls = 0;
        loop {
            if (target - x[n]) * dir <= 0.0 {
                if x[n] != target {
                    // The corrector's last point passed the target (the predictor stopped short
                    // of it): the equilibrium at the target, by Newton from that point taken back
                    // along the tangent.
                    let s = (target - x[n]) / t[n];
                    let guess: Vec<f64> = (0..n).map(|i| x[i] + s * t[i]).collect();
                    let sol = self.model.newton_static(&self.loads(target), &guess, NewtonOptions::default())?;
                    x = self.point(&sol.q, target);
                }
                return Ok(WalkEnd::Reached(x));
            }
            max_dl = opts.max_step(self.par, x[n]);
            let dl = t[n].abs().max(1e-300);
            h = h.min(max_dl / dl).min(0.3 * (max_dl / opts.max_step(self.par, 0.0)));
            let mut next = None;
            if (x[n] + h * t[n] - target) * dir >= 0.0 {
                // The step reaches the target: solve at the target from the predictor.
                let s = (target - x[n]) / t[n];
                let guess: Vec<f64> = (0..n).map(|i| x[i] + s * t[i]).collect();
                let loads = self.loads(target);
                if let Ok(sol) = self.model.newton_static(&loads, &guess, NewtonOptions::default()) {
                    let xt = self.point(&sol.q, target);
                    if (&xt - &x).norm() <= 2.0 * s.abs().max(1e-9) + 1e-6 {
                        next = Some(xt);
                    }
                }
            }
            let x_new = match next {
                Some(p) => p,
                None => {
                    let pred = &x + h * &t;
                    match self.correct(&pred, &t, h)? {
                        Some(p) => {
                            stalls = 0;
                            p
                        }
                        None => {
                            h *= 0.5;
                            stalls += 1;
                            if h < 1e-9 || stalls > 60 {
                                return Err(BranchError::Stalled { parameter: self.par.name(), at: x[n] });
                            }
                            continue;
                        }
                    }
                }
            };
            let det_new = self.det_sign(&x_new)?;
            let t_new = match self.tangent(&x_new, &t)? {
                Some(tn) => tn,
                None => t.clone(),
            };
            if det_new != det && det != 0.0 {
                let (xs, ts) = self.locate_singular(&x, &t, &x_new, Test::Determinant(det))?;
                return Ok(WalkEnd::Singular(xs, ts));
            }
            if t_new[n] * dir < 0.0 {
                // The branch turned back without a sign change of det K_q: the vertex of a
                // pitchfork approached from its bifurcated side (det K_q touches zero there).
                let (xs, ts) = self.locate_singular(&x, &t, &x_new, Test::Direction(dir))?;
                return Ok(WalkEnd::Singular(xs, ts));
            }
            if watch_flutter {
                let (stable, rep) = self.stability(&x_new)?;
                if !stable {
                    let rep = rep.expect("v != 0 on a flutter watch");
                    if rep.kind == InstabilityKind::Flutter {
                        return self.locate_hopf(&x, &x_new, rep, opts);
                    }
                    // A real eigenvalue without a sign change of det K_q: two crossed at once.
                    return Ok(WalkEnd::Singular(x_new.clone(), t.clone()));
                }
            }
            knots.push((x_new[n], x_new.as_slice()[..n].to_vec()));
            x = x_new;
            t = t_new;
            det = det_new;
            h = (h * 1.5).min(max_dl / t[n].abs().max(1e-300));
        }
    }

    /// Bisection along the arc from x (tangent t) to x_new on a test function: the sign of
    /// `det K_q` (folds, branch points crossed on the primary branch) or of the tangent's
    /// parameter component (a branch turning back).
    fn locate_singular(&mut self, x: &Point, t: &DVector<f64>, x_new: &Point, test: Test) -> Result<(Point, DVector<f64>), BranchError> {
        let n = self.n();
        let total = t.dot(&(x_new - x));
        let (mut a, mut b) = (0.0, total);
        let mut best = x_new.clone();
        for _ in 0..40 {
            if (b - a).abs() <= 1e-10 * total.abs().max(1.0) {
                break;
            }
            let m = 0.5 * (a + b);
            let pred = x + m * t;
            let Some(xm) = self.correct(&pred, t, total.abs().max(1e-6))? else {
                break;
            };
            let same = match test {
                Test::Determinant(d0) => self.det_sign(&xm)? == d0,
                Test::Direction(dir) => self.tangent(&xm, t)?.is_some_and(|tm| tm[n] * dir > 0.0),
            };
            if same {
                a = m;
            } else {
                b = m;
            }
            best = xm;
        }
        // The bordered matrix is singular at a branch point: keep the tangent of the walk.
        Ok((best, t.clone()))
    }

    /// The Hopf crossing in lambda between the stable xa and the unstable xb, located by
    /// Illinois regula falsi on the largest real part (a regular stretch of the branch: Newton
    /// at fixed lambda).
    pub(super) fn locate_hopf(
        &mut self,
        xa: &Point,
        xb: &Point,
        rep_b: StabilityReport,
        opts: &PathOptions,
    ) -> Result<WalkEnd, BranchError> {
        let n = self.n();
        // Illinois (modified regula falsi) on g(v) = max Re - UNSTABLE_REAL, whose sign is the
        // stable/unstable test; a trial within tol/2 of an end is moved to tol/2, so the bracket
        // ends below the tolerance from both sides.
        let g = |rep: &Option<StabilityReport>| rep.as_ref().map_or(0.0, |r| r.max_real - UNSTABLE_REAL);
        let (mut a, mut b, mut pa, mut rb) = (xa[n], xb[n], xa.clone(), rep_b);
        let mut pb = xb.clone();
        let (_, rep_a) = self.stability(xa)?;
        let (mut ga, mut gb) = (g(&rep_a).min(0.0), rb.max_real - UNSTABLE_REAL);
        let tol = opts.tolerance;
        let mut last = 0;
        for _ in 0..200 {
            if (b - a).abs() <= tol {
                break;
            }
            let mut m = if gb > ga { b - gb * (b - a) / (gb - ga) } else { 0.5 * (a + b) };
            // The bracket decreases where the path goes to negative lambda (an aspirating pipe).
            let (lo, hi) = (a.min(b), a.max(b));
            if !m.is_finite() || m <= lo || m >= hi {
                m = 0.5 * (a + b);
            }
            m = m.clamp(lo + 0.5 * tol, hi - 0.5 * tol);
            // Newton from the chord between the bracket's points (from the stable end alone if
            // that fails: a strongly curved branch).
            let w = (m - a) / (b - a);
            let chord: Vec<f64> = (0..n).map(|i| pa[i] + w * (pb[i] - pa[i])).collect();
            let loads = self.loads(m);
            let sol = match self.model.newton_static(&loads, &chord, NewtonOptions::default()) {
                Ok(sol) => sol,
                Err(_) => self.model.newton_static(&loads, &pa.as_slice()[..n], NewtonOptions::default())?,
            };
            let pm = self.point(&sol.q, m);
            let (stable, rep) = self.stability(&pm)?;
            if stable {
                (a, ga, pa) = (m, g(&rep).min(0.0), pm);
                if last == 1 {
                    gb *= 0.5;
                }
                last = 1;
            } else {
                let r = rep.expect("v != 0 on a flutter watch");
                (b, gb, pb) = (m, r.max_real - UNSTABLE_REAL, pm);
                rb = r;
                if last == -1 {
                    ga *= 0.5;
                }
                last = -1;
            }
        }
        Ok(WalkEnd::Hopf(0.5 * (a + b), pa, rb))
    }

    /// Stable branches leaving the singular point xs forward (towards `dir`): along the second
    /// null direction of `[K_q K_lambda]` (both signs) and along the old tangent. Each comes
    /// with its tangent, oriented forward.
    pub(super) fn stable_branches_from(
        &mut self,
        xs: &Point,
        ts: &DVector<f64>,
        dir: f64,
    ) -> Result<Vec<(Point, DVector<f64>)>, BranchError> {
        let n = self.n();
        let (_, kq, kl) = self.system(xs)?;
        let mut a = DMatrix::zeros(n + 1, n + 1);
        a.view_mut((0, 0), (n, n)).copy_from(&kq);
        a.view_mut((0, n), (n, 1)).copy_from(&kl);
        let svd = a.svd(false, true);
        let vt = svd.v_t.expect("requested");
        let mut order: Vec<usize> = (0..n + 1).collect();
        order.sort_by(|&i, &j| svd.singular_values[i].total_cmp(&svd.singular_values[j]));
        let scale = svd.singular_values.amax().max(1.0);
        let mut directions = Vec::new();
        // The null directions other than the tangent (a second one at a branch point).
        for &k in order.iter().take(2) {
            if svd.singular_values[k] > 1e-6 * scale && !directions.is_empty() {
                continue;
            }
            let v: DVector<f64> = vt.row(k).transpose();
            let d = &v - v.dot(ts) * ts;
            if d.norm() > 0.5 {
                directions.push(d.normalize());
            }
        }
        let mut out = Vec::new();
        let h = 1e-2;
        let mut tries: Vec<DVector<f64>> = Vec::new();
        for d in &directions {
            tries.push(d.clone());
            tries.push(-d);
        }
        tries.push(ts.clone());
        for d in tries {
            let pred = xs + h * &d;
            let Some(c) = self.correct(&pred, &d, h)? else {
                continue;
            };
            if (c[n] - xs[n]) * dir <= 1e-12 * xs[n].abs().max(1.0) {
                continue;
            }
            if !self.stability(&c)?.0 {
                continue;
            }
            let Some(tc) = self.tangent(&c, &d)? else {
                continue;
            };
            let tc = if tc[n] * dir < 0.0 { -tc } else { tc };
            if out.iter().any(|(o, _): &(Point, DVector<f64>)| (o - &c).norm() < 1e-6) {
                continue;
            }
            out.push((c, tc));
        }
        Ok(out)
    }
}

impl Model {
    /// Trace the branch of equilibria through `q0` of `base` in `par`, starting towards
    /// increasing `dir * lambda`, through folds and branch points, until lambda leaves
    /// `[lo, hi]` or `max_points` points; with the stability of each point and the singular
    /// points located by bisection.
    #[allow(clippy::too_many_arguments)]
    pub fn trace_branch(
        &mut self,
        par: Parameter,
        base: &Loads,
        q0: &[f64],
        dir: f64,
        (lo, hi): (f64, f64),
        max_step: f64,
        max_points: usize,
    ) -> Result<BranchTrace, BranchError> {
        let n = self.modes();
        let mut tr = Tracer { model: self, base: *base, par, memo: None };
        let mut x = tr.point(q0, par.value(base));
        let mut t = tr.forward_tangent(&x, dir)?.ok_or(BranchError::Stalled { parameter: par.name(), at: x[n] })?;
        let mut trace = BranchTrace::default();
        let (mut stable, mut rep) = tr.stability(&x)?;
        trace.points.push((x[n], q0.to_vec(), stable));
        let mut det = tr.det_sign(&x)?;
        let mut h = max_step;
        while trace.points.len() < max_points && x[n] >= lo && x[n] <= hi {
            let pred = &x + h * &t;
            let Some(x_new) = tr.correct(&pred, &t, h)? else {
                h *= 0.5;
                if h < 1e-9 {
                    break;
                }
                continue;
            };
            let t_new = tr.tangent(&x_new, &t)?.unwrap_or_else(|| t.clone());
            let det_new = tr.det_sign(&x_new)?;
            let turned = t_new[n] * t[n] < 0.0;
            let crossed = det_new != det && det != 0.0;
            if crossed || turned {
                let test = if crossed { Test::Determinant(det) } else { Test::Direction(t[n].signum()) };
                let (xs, _) = tr.locate_singular(&x, &t, &x_new, test)?;
                let knot = (xs[n], xs.as_slice()[..n].to_vec());
                if crossed && turned {
                    trace.folds.push(knot);
                } else {
                    trace.branch_points.push(knot);
                }
            }
            let (stable_new, rep_new) = tr.stability(&x_new)?;
            if let (Some(a), Some(b)) = (&rep, &rep_new) {
                if stable && !stable_new && b.kind == InstabilityKind::Flutter && !crossed && a.max_real <= UNSTABLE_REAL {
                    trace.hopf_points.push((x_new[n], x_new.as_slice()[..n].to_vec()));
                }
            }
            trace.points.push((x_new[n], x_new.as_slice()[..n].to_vec(), stable_new));
            (x, t, det, stable, rep) = (x_new, t_new, det_new, stable_new, rep_new);
            h = (h * 1.5).min(max_step);
        }
        Ok(trace)
    }
}
