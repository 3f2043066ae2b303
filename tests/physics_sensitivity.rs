//! Sensitivities for design (src/model/sensitivity.rs, docs/model.md M32-M36) against central
//! differences of the fully re-solved model: every parameter is moved by +-h, the model rebuilt
//! (for a segment end: re-discretised, its quadrature panels moved with the end), the
//! equilibrium, the eigenvalues and the critical velocity found again by methods that use no
//! derivative of this module (Newton on K, a real Schur decomposition, secant iterations on
//! Re lambda(v), the Moore-Spence system of a fold with a difference Jacobian).
//!
//! Tolerances are relative to the largest component of the derivative compared (of all
//! parameters of a case, for the matrices); `MAGPIPE_MEASURE=1` prints the measured errors.

use std::f64::consts::PI;

use magpipe::model::branches::{FlowPath, Instability, PathOptions};
use magpipe::model::sensitivity::DesignParameter as D;
use magpipe::model::stability::Linearisation;
use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params, Pattern, Segment};
use magpipe::simulation::DynamicSettle;
use nalgebra::{Complex, DMatrix, DVector};

fn measure() -> bool {
    std::env::var_os("MAGPIPE_MEASURE").is_some()
}

/// A design and its loads.
#[derive(Debug, Clone, Copy)]
struct Case {
    name: &'static str,
    params: Params,
    p: f64,
    alpha: f64,
    v: f64,
    /// Gauss nodes per panel (0 = the default rule, M18).
    nodes: usize,
    fidelity: Fidelity,
}

impl Case {
    fn loads(&self) -> Loads {
        Loads::steady(self.v, self.p, self.alpha)
    }

    fn model(&self) -> Model {
        Model::new(self.params, Discretisation { nodes_per_panel: self.nodes, ..Discretisation::for_modes(3) }, self.fidelity).unwrap()
    }

    /// The loads and every number of the magnetisation.
    fn parameters(&self) -> Vec<D> {
        let s = self.model().magnetisation_pattern().len();
        [D::MagneticLoad, D::FieldAngle, D::FlowVelocity].into_iter().chain(D::magnetisation(s)).collect()
    }

    /// The case with `par` moved by h (a magnetisation number moves in the pattern, the paper's
    /// alternating segments written as one first).
    fn moved(&self, par: D, h: f64) -> Case {
        let mut c = *self;
        let mut segments = self.model().magnetisation_pattern();
        match par {
            D::MagneticLoad => c.p += h,
            D::FieldAngle => c.alpha += h,
            D::FlowVelocity => c.v += h,
            D::SegmentEnd(r) => segments[r].end += h,
            D::SegmentStrength(r) => segments[r].strength += h,
            D::SegmentAngle(r) => segments[r].angle += h,
        }
        if !matches!(par, D::MagneticLoad | D::FieldAngle | D::FlowVelocity) {
            c.params = c.params.with_pattern(Pattern::new(&segments).unwrap());
        }
        c
    }
}

fn alternating(segments: u32) -> Params {
    Params { segments, ..Params::PAPER }
}

/// Four unequal segments with strengths and directions of every kind.
fn four_segments() -> Params {
    let s = |end, strength, angle| Segment { end, strength, angle };
    Params::PAPER.with_pattern(Pattern::new(&[s(0.23, 1.0, 0.0), s(0.51, -0.7, 0.3), s(0.74, 1.3, -0.5), s(1.0, -0.4, 1.1)]).unwrap())
}

/// Load cases with a flow (K_q non-symmetric, Coriolis damping): S = 1..3 and the pattern, at
/// deflected equilibria. The paper's equal ends sit exactly where M17a adds a panel to a longer
/// segment, so a moved end changes the default rule and the differences would measure the jump
/// of its quadrature error (up to 5e-6 of dK_q/dxi at S = 3, 8 nodes per panel): S = 2, 3 use 16
/// nodes per panel, where that error is at the rounding level; the pattern's unequal ends (away
/// from any such threshold) are checked on the default rule.
fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "S = 1, P = 10, alpha = pi/3",
            params: alternating(1),
            p: 10.0,
            alpha: PI / 3.0,
            v: 2.0,
            nodes: 0,
            fidelity: Fidelity::Exact,
        },
        Case { name: "S = 2, P = 5, alpha = 1", params: alternating(2), p: 5.0, alpha: 1.0, v: 3.0, nodes: 16, fidelity: Fidelity::Exact },
        Case { name: "S = 3, P = 8, alpha = 2", params: alternating(3), p: 8.0, alpha: 2.0, v: 1.5, nodes: 16, fidelity: Fidelity::Exact },
        Case {
            name: "4 segments, P = 6, alpha = 0.8",
            params: four_segments(),
            p: 6.0,
            alpha: 0.8,
            v: 2.5,
            nodes: 0,
            fidelity: Fidelity::Exact,
        },
    ]
}

/// The cubic model (docs/model.md section 11) at the first and the last case: its magnetic
/// density in Taylor form (M33) and its second derivatives by differences (M34).
fn cubic_cases() -> Vec<Case> {
    let c = cases();
    [c[0], c[3]].into_iter().map(|c| Case { fidelity: Fidelity::Cubic, ..c }).collect()
}

/// The equilibrium of a case on the branch from the straight pipe (unique for these cases).
fn equilibrium(m: &mut Model, c: &Case) -> Vec<f64> {
    m.static_equilibrium(&c.loads(), None).unwrap().q
}

/// The equilibrium of a moved case by Newton from the unmoved one.
fn equilibrium_near(c: &Case, q: &[f64]) -> (Model, Vec<f64>) {
    let mut m = c.model();
    let q = m.newton_static(&c.loads(), q, Default::default()).unwrap().q;
    (m, q)
}

/// Largest |a - b| over the largest |b|.
fn rel(a: &[f64], b: &[f64]) -> f64 {
    let scale = b.iter().fold(0.0f64, |s, x| s.max(x.abs())).max(1e-300);
    a.iter().zip(b).fold(0.0f64, |s, (x, y)| s.max((x - y).abs())) / scale
}

/// `f'(0)` by the fourth-order central difference `(8 (f(h) - f(-h)) - (f(2h) - f(-2h))) / 12h`:
/// for eigenvalues, which the real Schur form gives to about 1e-12 (absolute, measured), so that
/// the step must be large (truncation h^4 |f^(5)| / 30, noise 1e-12 / h).
fn derivative4(mut f: impl FnMut(f64) -> Complex<f64>, h: f64) -> Complex<f64> {
    ((f(h) - f(-h)) * 8.0 - (f(2.0 * h) - f(-2.0 * h))) / (12.0 * h)
}

/// Step of the central differences of equilibria and residuals (Newton solves them to rounding).
const H: f64 = 1e-5;

#[test]
fn residual_partials_match_central_differences_of_the_rediscretised_model() {
    // dK/dp and dK_q/dp at fixed q (M33), ends included (Leibniz's boundary term against the
    // model rebuilt with the end moved and its panels with it).
    let mut worst = 0.0f64;
    for c in cases().into_iter().chain(cubic_cases()) {
        let mut m = c.model();
        let q = equilibrium(&mut m, &c);
        for par in c.parameters() {
            let (dk, dkq) = m.residual_partials(&q, &c.loads(), par).unwrap();
            let eval = |h: f64| {
                let moved = c.moved(par, h);
                let mut mm = moved.model();
                let mut kq = DMatrix::zeros(3, 3);
                let k = mm.static_residual(&q, &moved.loads(), Some(&mut kq)).unwrap();
                (k, kq)
            };
            let ((kp, kqp), (km, kqm)) = (eval(H), eval(-H));
            let fd_k = (kp - km) / (2.0 * H);
            let fd_kq = (kqp - kqm) / (2.0 * H);
            let (ek, ekq) = (rel(dk.as_slice(), fd_k.as_slice()), rel(dkq.as_slice(), fd_kq.as_slice()));
            if measure() {
                println!("{} {:?}: {par:?}: dK {ek:.1e}, dK_q {ekq:.1e} (|dK| {:.2e})", c.name, c.fidelity, fd_k.amax());
            }
            // Central differences with h = 1e-5: truncation h^2 |K'''| / 6 and rounding
            // 1e-16 |K| / h, both below 1e-9 of the derivative.
            assert!(ek < 1e-7 && ekq < 1e-7, "{}: {par:?}: dK {ek:.2e}, dK_q {ekq:.2e}", c.name);
            worst = worst.max(ek).max(ekq);
        }
    }
    if measure() {
        println!("residual partials: worst {worst:.1e}");
    }
}

/// `(mass, damping, stiffness)` as one vector.
fn stacked(l: &Linearisation) -> Vec<f64> {
    l.mass.iter().chain(l.damping.iter()).chain(l.stiffness.iter()).copied().collect()
}

#[test]
fn the_second_derivatives_match_central_differences_of_the_linearisation() {
    // dM, dC, dK_q along a direction in q (M34): analytic (exact model) against a fourth-order
    // central difference of Model::linearise; the cubic model's difference of order two against
    // the same.
    for fidelity in [Fidelity::Exact, Fidelity::Cubic] {
        for c in cases() {
            let c = Case { fidelity, ..c };
            let mut m = c.model();
            let q = equilibrium(&mut m, &c);
            let d = [0.7, -0.4, 0.25];
            let got = stacked(&m.linearisation_derivative(&q, &c.loads(), &d).unwrap());
            let mut lin = |s: f64| {
                let at: Vec<f64> = q.iter().zip(&d).map(|(a, b)| a + s * b).collect();
                stacked(&m.linearise(&at, &c.loads()).unwrap())
            };
            let h = 1e-3;
            let (p1, m1, p2, m2) = (lin(h), lin(-h), lin(2.0 * h), lin(-2.0 * h));
            let fd: Vec<f64> = (0..got.len()).map(|i| (8.0 * (p1[i] - m1[i]) - (p2[i] - m2[i])) / (12.0 * h)).collect();
            let e = rel(&got, &fd);
            if measure() {
                println!("{fidelity:?} {}: second derivatives {e:.1e}", c.name);
            }
            // Fourth order with h = 1e-3: truncation h^4 |f^(5)| / 30 ~ 1e-12, rounding 1e-13;
            // the cubic model's own difference (step 1e-5) adds its 1e-10.
            let tol = if fidelity == Fidelity::Exact { 1e-10 } else { 1e-8 };
            assert!(e < tol, "{fidelity:?} {}: {e:.2e}", c.name);
        }
    }
}

#[test]
fn equilibrium_and_tip_sensitivities_match_central_differences() {
    // dq*/dp = -K_q^-1 dK/dp (M32) and the static tip's derivatives, against equilibria re-solved
    // by Newton (to |K| <= 1e-12) at p +- h.
    let mut worst = 0.0f64;
    for c in cases() {
        let mut m = c.model();
        let q = equilibrium(&mut m, &c);
        let pars = c.parameters();
        let sens = m.static_sensitivity(&q, &c.loads(), &pars).unwrap();
        for (k, &par) in pars.iter().enumerate() {
            let solve = |h: f64| {
                let (mut mm, qh) = equilibrium_near(&c.moved(par, h), &q);
                let t = mm.tip_displacement(&qh).unwrap();
                (qh, [t.zeta1, t.eta1, t.theta1])
            };
            let ((qp, tp), (qm, tm)) = (solve(H), solve(-H));
            let fd_q: Vec<f64> = (0..3).map(|i| (qp[i] - qm[i]) / (2.0 * H)).collect();
            let fd_t: Vec<f64> = (0..3).map(|i| (tp[i] - tm[i]) / (2.0 * H)).collect();
            let t = sens.tip[k];
            let (eq, et) = (rel(sens.dq[k].as_slice(), &fd_q), rel(&[t.zeta1, t.eta1, t.theta1], &fd_t));
            if measure() {
                println!("{}: {par:?}: dq* {eq:.1e}, tip {et:.1e} (|dq*| {:.2e})", c.name, sens.dq[k].amax());
            }
            assert!(eq < 1e-6 && et < 1e-6, "{}: {par:?}: dq* {eq:.2e}, tip {et:.2e}", c.name);
            worst = worst.max(eq).max(et);
        }
    }
    if measure() {
        println!("equilibrium and tip: worst {worst:.1e}");
    }
}

/// The eigenvalue of the linearisation at (m, q, loads) nearest `near`.
fn eigenvalue_near(m: &mut Model, q: &[f64], loads: &Loads, near: Complex<f64>) -> Complex<f64> {
    let ev = m.linearise(q, loads).unwrap().eigenvalues().unwrap();
    *ev.iter().min_by(|a, b| (*a - near).norm().total_cmp(&(*b - near).norm())).unwrap()
}

#[test]
fn eigenvalue_and_margin_sensitivities_match_central_differences() {
    // dlambda/dp from the left and right vectors (M35), the equilibrium's motion included, for
    // the rightmost eigenvalue (the stability margin's) and the slowest-decaying other one; both
    // the real and the imaginary part against eigenvalues of re-solved equilibria.
    let mut worst = 0.0f64;
    for c in cases() {
        let mut m = c.model();
        let q = equilibrium(&mut m, &c);
        let pars = c.parameters();
        let margin = m.margin_sensitivity(&q, &c.loads(), &pars).unwrap();
        let ev = m.linearise(&q, &c.loads()).unwrap().eigenvalues().unwrap();
        let other = *ev.iter().find(|z| z.im >= 0.0 && (**z - margin.eigenvalue).norm() > 1e-3).unwrap();
        for lambda in [margin.eigenvalue, other] {
            let pt = m.eigen_point(&q, &c.loads(), lambda).unwrap();
            for (k, &par) in pars.iter().enumerate() {
                let d = m.eigenvalue_derivative(&pt, par).unwrap();
                let at = |h: f64| {
                    let moved = c.moved(par, h);
                    let (mut mm, qh) = equilibrium_near(&moved, &q);
                    eigenvalue_near(&mut mm, &qh, &moved.loads(), lambda)
                };
                let fd = derivative4(at, 1e-3);
                let e = (d - fd).norm() / fd.norm().max(1e-300);
                if measure() {
                    println!("{}: lambda {lambda:.6}: {par:?}: {e:.1e} ({d:.6e} against {fd:.6e})", c.name);
                }
                if lambda == margin.eigenvalue {
                    let em = (margin.derivatives[k] - fd.re).abs() / fd.norm().max(1e-300);
                    assert!(em < 1e-6, "{}: {par:?}: margin {em:.2e}", c.name);
                }
                if measure() {
                    println!("{}: lambda {lambda:.4}: {par:?}: {e:.1e} (|dlambda| {:.2e})", c.name, fd.norm());
                }
                assert!(e < 1e-6, "{}: lambda {lambda}: {par:?}: {e:.2e} ({d} against {fd})", c.name);
                worst = worst.max(e);
            }
        }
    }
    if measure() {
        println!("eigenvalues and margin: worst {worst:.1e}");
    }
}

fn path(m: &mut Model, c: &Case) -> FlowPath {
    m.flow_path(c.p, c.alpha, 30.0, &PathOptions::default(), &mut DynamicSettle::default()).unwrap()
}

/// The Hopf point of a case near (v0, q0, lambda0): secant iterations on Re lambda(v) of the
/// eigenvalue that continues lambda0, the equilibrium re-solved by Newton at each v; to 1e-13.
fn hopf_by_secant(c: &Case, v0: f64, q0: &[f64], lambda0: Complex<f64>) -> f64 {
    let mut m = c.model();
    let mut q = q0.to_vec();
    let mut lambda = lambda0;
    let mut re = |v: f64, q: &mut Vec<f64>, lambda: &mut Complex<f64>| {
        let loads = Loads { v, ..c.loads() };
        *q = m.newton_static(&loads, q, Default::default()).unwrap().q;
        *lambda = eigenvalue_near(&mut m, q, &loads, *lambda);
        lambda.re
    };
    let (mut a, mut b) = (v0, v0 + 1e-4);
    let (mut fa, mut fb) = (re(a, &mut q, &mut lambda), re(b, &mut q, &mut lambda));
    for _ in 0..30 {
        if (b - a).abs() < 1e-13 * b.abs() || fb == fa {
            break;
        }
        let next = b - fb * (b - a) / (fb - fa);
        (a, fa) = (b, fb);
        b = next;
        fb = re(b, &mut q, &mut lambda);
    }
    b
}

#[test]
fn critical_velocity_sensitivities_at_hopf_points_match_central_differences() {
    // dv_cr/dp = -Re(dlambda/dp) / Re(dlambda/dv) at the refined Hopf point (M36) against the
    // Hopf points of the moved designs, found by secant iterations (no derivative of M35).
    let mut worst = 0.0f64;
    for c in cases().into_iter().chain(cubic_cases()) {
        let mut m = c.model();
        let fp = path(&mut m, &c);
        assert_eq!(fp.critical.kind, Instability::Flutter, "{}", c.name);
        let pars: Vec<D> = c.parameters().into_iter().filter(|p| *p != D::FlowVelocity).collect();
        let sens = m.critical_velocity_sensitivity(&fp, &pars).unwrap();
        let path_v = fp.critical.v_cr.unwrap();
        // The path's Illinois iteration stops within its tolerance 1e-7.
        assert!((sens.v_cr - path_v).abs() < 1e-7, "{}: refined {} against the path's {path_v}", c.name, sens.v_cr);
        let lambda = {
            let loads = Loads { v: sens.v_cr, ..c.loads() };
            eigenvalue_near(&mut m, &sens.q, &loads, Complex::new(0.0, fp.critical.report.as_ref().unwrap().frequency))
        };
        assert!(lambda.re.abs() < 1e-11, "{}: Re lambda {} at the refined point", c.name, lambda.re);
        let secant = hopf_by_secant(&c, sens.v_cr, &sens.q, lambda);
        assert!((secant - sens.v_cr).abs() < 1e-11, "{}: secant {secant} against Newton {}", c.name, sens.v_cr);
        for (k, &par) in pars.iter().enumerate() {
            let fd = derivative4(|h| Complex::new(hopf_by_secant(&c.moved(par, h), sens.v_cr, &sens.q, lambda), 0.0), 1e-3).re;
            let e = (sens.derivatives[k] - fd).abs() / fd.abs().max(1e-3);
            if measure() {
                println!(
                    "{} {:?} (v_cr = {:.8}): {par:?}: dv_cr {:.6e}, difference {fd:.6e}, error {e:.1e}",
                    c.name, c.fidelity, sens.v_cr, sens.derivatives[k]
                );
            }
            // h = 1e-3: truncation h^4 |v_cr^(5)| / 30 ~ 1e-11; the roots to about 3e-12 (the
            // eigenvalues' noise over the slope of Re lambda), over h: 3e-9.
            assert!(e < 1e-6, "{}: {par:?}: {} against {fd} ({e:.2e})", c.name, sens.derivatives[k]);
            worst = worst.max(e);
        }
    }
    if measure() {
        println!("v_cr at Hopf points: worst {worst:.1e}");
    }
}

/// The fold of a case near (q0, v0): Newton's method on the Moore-Spence system
/// `K(q, v) = 0, K_q(q, v) phi = 0, phi0 . phi = 1` in (q, phi, v), with a central-difference
/// Jacobian; to a residual of 1e-13.
fn fold_by_moore_spence(c: &Case, q0: &[f64], v0: f64) -> f64 {
    let mut m = c.model();
    let n = q0.len();
    let mut kq = DMatrix::zeros(n, n);
    m.static_residual(q0, &Loads { v: v0, ..c.loads() }, Some(&mut kq)).unwrap();
    let svd = kq.svd(false, true);
    let phi0: DVector<f64> = svd.v_t.unwrap().row(svd.singular_values.imin()).transpose();
    let mut f = |x: &DVector<f64>| -> DVector<f64> {
        let loads = Loads { v: x[2 * n], ..c.loads() };
        let mut kq = DMatrix::zeros(n, n);
        let k = m.static_residual(&x.as_slice()[..n], &loads, Some(&mut kq)).unwrap();
        let phi = x.rows(n, n).into_owned();
        let mut out = DVector::zeros(2 * n + 1);
        out.rows_mut(0, n).copy_from(&k);
        out.rows_mut(n, n).copy_from(&(&kq * &phi));
        out[2 * n] = phi0.dot(&phi) - 1.0;
        out
    };
    let mut x = DVector::zeros(2 * n + 1);
    x.rows_mut(0, n).copy_from_slice(q0);
    x.rows_mut(n, n).copy_from(&phi0);
    x[2 * n] = v0;
    for _ in 0..30 {
        let r = f(&x);
        if r.amax() < 1e-13 {
            break;
        }
        let mut jac = DMatrix::zeros(2 * n + 1, 2 * n + 1);
        for j in 0..=2 * n {
            let h = 1e-6 * x[j].abs().max(1.0);
            let mut xp = x.clone();
            xp[j] += h;
            let mut xm = x.clone();
            xm[j] -= h;
            jac.set_column(j, &((f(&xp) - f(&xm)) / (2.0 * h)));
        }
        x -= jac.lu().solve(&r).unwrap();
    }
    x[2 * n]
}

#[test]
fn critical_velocity_sensitivities_at_a_fold_match_central_differences() {
    // S = 1, alpha = pi, P = 15: the buckled branch folds at v = 2.9376 with nothing stable past
    // it (instability 2). dv_cr/dp = -psi^T dK/dp / psi^T dK/dv (M36) against the folds of the
    // moved designs from the Moore-Spence system.
    let c =
        Case { name: "S = 1, alpha = pi, P = 15", params: alternating(1), p: 15.0, alpha: PI, v: 0.0, nodes: 0, fidelity: Fidelity::Exact };
    let mut m = c.model();
    let fp = path(&mut m, &c);
    assert_eq!(fp.critical.kind, Instability::Divergence);
    let pars = [D::MagneticLoad, D::FieldAngle, D::SegmentStrength(0), D::SegmentAngle(0)];
    let sens = m.critical_velocity_sensitivity(&fp, &pars).unwrap();
    let v_fold = fold_by_moore_spence(&c, &sens.q, sens.v_cr);
    assert!((v_fold - sens.v_cr).abs() < 1e-9, "Moore-Spence {v_fold} against the path's {}", sens.v_cr);
    // alpha = pi with chi_n = 0 is mirror-symmetric and the fold is on the buckled branch the
    // rule chose: alpha and phi break the symmetry (a kink of v_cr; the derivatives compared here
    // are the buckled branch's, which Moore-Spence follows), P and m keep it.
    assert_eq!(sens.kink, vec![false, true, false, true]);
    for (k, &par) in pars.iter().enumerate() {
        let fd = (fold_by_moore_spence(&c.moved(par, H), &sens.q, sens.v_cr) - fold_by_moore_spence(&c.moved(par, -H), &sens.q, sens.v_cr))
            / (2.0 * H);
        let e = (sens.derivatives[k] - fd).abs() / fd.abs().max(1e-3);
        if measure() {
            println!("fold (v_cr = {:.8}): {par:?}: dv_cr {:.6e}, difference {fd:.6e}, error {e:.1e}", sens.v_cr, sens.derivatives[k]);
        }
        assert!(e < 1e-6, "{par:?}: {} against {fd} ({e:.2e})", sens.derivatives[k]);
    }
}

#[test]
fn identities_zeros_where_v_cr_is_constant_and_misuse() {
    let mut m = Case { name: "", params: alternating(1), p: 0.0, alpha: 0.0, v: 0.0, nodes: 0, fidelity: Fidelity::Exact }.model();
    let opts = PathOptions::default();
    let pars = [D::MagneticLoad, D::FieldAngle, D::SegmentStrength(0), D::SegmentAngle(0)];
    // S = 1, alpha = pi: the straight pipe, mirror-symmetric in alpha about pi, so dv_cr/dalpha =
    // 0; and a uniform direction phi is the field turned by -phi (M3), so dv_cr/dphi =
    // -dv_cr/dalpha, and strengths times c are the field times c, so m dv_cr/dm = P dv_cr/dP.
    for (p, alpha) in [(5.0, PI), (10.0, PI / 3.0)] {
        let fp = m.flow_path(p, alpha, 30.0, &opts, &mut DynamicSettle::default()).unwrap();
        let d = m.critical_velocity_sensitivity(&fp, &pars).unwrap().derivatives;
        if alpha == PI {
            assert!(d[1].abs() < 1e-12, "dv_cr/dalpha = {} at alpha = pi", d[1]);
        }
        assert!((d[3] + d[1]).abs() < 1e-12 * d[1].abs().max(1.0), "direction {} against field angle {}", d[3], d[1]);
        assert!((d[2] - p * d[0]).abs() < 1e-10 * d[2].abs().max(1.0), "strength {} against P dv/dP {}", d[2], p * d[0]);
    }
    // S = 1, alpha = 0, P = 1000: stable up to v = 30, v_cr is v_max nearby: derivatives 0.
    let fp = m.flow_path(1000.0, 0.0, 30.0, &opts, &mut DynamicSettle::default()).unwrap();
    let s = m.critical_velocity_sensitivity(&fp, &pars).unwrap();
    assert_eq!((s.kind, s.v_cr, s.derivatives), (Instability::None, 30.0, vec![0.0; 4]));
    // A segment the magnetisation has not (S = 1 has no free end) is an error, not a number.
    let q = vec![0.3, -0.1, 0.05];
    for par in [D::SegmentEnd(0), D::SegmentStrength(1), D::SegmentAngle(1)] {
        assert!(m.residual_partials(&q, &Loads::steady(1.0, 5.0, 0.5), par).is_err(), "{par:?}");
    }
}
