//! Statics and linearisation: Newton residuals, the elastica closed check, finite differences.

use std::f64::consts::PI;

use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};
use nalgebra::DMatrix;

fn model(params: Params, modes: usize) -> Model {
    Model::new(params, Discretisation::for_modes(modes), Fidelity::Exact).unwrap()
}

/// The Newton residual at a converged static solution is below 1e-12.
#[test]
fn newton_residual_below_1e_12() {
    for s in [1u32, 2, 3] {
        let mut m = model(Params { segments: s, ..Params::PAPER }, 3);
        for (v, p, alpha) in [(3.0, 10.0, PI / 3.0), (6.0, 15.0, 2.0 * PI / 3.0), (9.0, 20.0, PI / 2.0), (0.0, 5.0, 0.3)] {
            let sol = m.static_equilibrium(&Loads::steady(v, p, alpha), None).unwrap();
            let r = m.static_residual(&sol.q, &Loads::steady(v, p, alpha), None).unwrap();
            assert!(r.amax() < 1e-12, "S={s} v={v} P={p}: residual {:.2e}", r.amax());
        }
    }
}

/// Independent shooting solution of the elastica `th'' = P sin(th - alpha)`, th(0) = 0,
/// th'(1) = 0 (v = 0, gamma = 0, S = 1): integrate from the tip with RK4 (4000 steps) and solve
/// th(0; th1) = 0 for the tip angle th1 by the secant method from `guess`.
fn elastica_tip_angle(p: f64, alpha: f64, guess: f64) -> f64 {
    let th0 = |th1: f64| {
        let (mut th, mut dth) = (th1, 0.0);
        let steps = 4000;
        let h = -1.0 / steps as f64;
        let f = |t: f64, d: f64| (d, p * (t - alpha).sin());
        for _ in 0..steps {
            let k1 = f(th, dth);
            let k2 = f(th + 0.5 * h * k1.0, dth + 0.5 * h * k1.1);
            let k3 = f(th + 0.5 * h * k2.0, dth + 0.5 * h * k2.1);
            let k4 = f(th + h * k3.0, dth + h * k3.1);
            th += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            dth += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        }
        th
    };
    let (mut a, mut b) = (guess, guess * 1.01 + 1e-3);
    let (mut fa, mut fb) = (th0(a), th0(b));
    for _ in 0..60 {
        if fb == fa {
            break;
        }
        let c = b - fb * (b - a) / (fb - fa);
        a = b;
        fa = fb;
        b = c;
        fb = th0(b);
        if fb.abs() < 1e-14 {
            break;
        }
    }
    assert!(fb.abs() < 1e-12, "shooting did not converge: {fb}");
    b
}

/// v = 0, gamma = 0, S = 1 is Euler's elastica under a tip load of magnitude P; the Galerkin tip
/// angle converges to the shooting solution as N grows. Observed: error ~ N^-3 (the assertion
/// asks for a fitted rate of at least 2.5 and an error below 1e-4 at N = 16).
#[test]
fn galerkin_statics_converge_to_the_elastica() {
    let params = Params { gamma: 0.0, ..Params::PAPER };
    for (p, alpha) in [(2.0, PI / 2.0), (5.0, 2.0 * PI / 3.0)] {
        let loads = Loads::steady(0.0, p, alpha);
        let mut errs = vec![];
        let ns = [2usize, 4, 8, 16];
        let mut exact = None;
        for &n in &ns {
            let mut m = model(params, n);
            let sol = m.static_equilibrium(&loads, None).unwrap();
            let th1 = m.tip_displacement(&sol.q).unwrap().theta1;
            let e = *exact.get_or_insert_with(|| elastica_tip_angle(p, alpha, th1));
            errs.push((th1 - e).abs());
        }
        let rate = (errs[1] / errs[3]).ln() / (ns[3] as f64 / ns[1] as f64).ln();
        eprintln!("P = {p}, alpha = {alpha:.3}: tip angle {:.10}, errors {errs:?}, rate {rate:.2}", exact.unwrap());
        assert!(rate > 2.5, "observed rate {rate}");
        assert!(errs[3] < 1e-4, "N = 16 error {}", errs[3]);
        assert!(errs.windows(2).all(|w| w[1] < w[0]), "errors do not fall: {errs:?}");
    }
}

fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0f64, |a, b| a.max(b.abs()))
}

/// The stability matrices equal a central finite-difference linearisation of the nonlinear
/// forces (step 1e-6) to a relative 1e-6, and the first-order state matrix equals the
/// finite-difference Jacobian of the acceleration at the equilibrium.
#[test]
fn stability_matrices_match_finite_differences() {
    for (s, v, p, alpha) in [(1u32, 4.0, 10.0, PI / 3.0), (2, 7.0, 15.0, 2.0 * PI / 3.0), (3, 5.0, 8.0, 1.0)] {
        let mut m = model(Params { segments: s, ..Params::PAPER }, 4);
        let loads = Loads::steady(v, p, alpha);
        let q = m.static_equilibrium(&loads, None).unwrap().q;
        let lin = m.linearise(&q, &loads).unwrap();
        let n = q.len();
        let h = 1e-6;
        let zero = vec![0.0; n];
        let (mut kfd, mut cfd) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
        for j in 0..n {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[j] += h;
            qm[j] -= h;
            let d = (m.generalized_forces(&qp, &zero, &loads).unwrap() - m.generalized_forces(&qm, &zero, &loads).unwrap()) / (2.0 * h);
            kfd.set_column(j, &d);
            let (mut pp, mut pm) = (zero.clone(), zero.clone());
            pp[j] = h;
            pm[j] = -h;
            let d = (m.generalized_forces(&q, &pp, &loads).unwrap() - m.generalized_forces(&q, &pm, &loads).unwrap()) / (2.0 * h);
            cfd.set_column(j, &d);
        }
        let ek = max_abs(&(&kfd - &lin.stiffness)) / max_abs(&lin.stiffness);
        let ec = max_abs(&(&cfd - &lin.damping)) / max_abs(&lin.damping);
        assert!(ek < 1e-6 && ec < 1e-6, "S={s}: K error {ek:.1e}, C error {ec:.1e}");
        // Full first-order Jacobian of y' = [p; a(q, p)] at (q_s, 0).
        let a = lin.state_matrix().unwrap();
        let mut afd = DMatrix::zeros(2 * n, 2 * n);
        let acc = |m: &mut Model, y: &[f64]| {
            let mut out = vec![0.0; n];
            m.acceleration(&y[..n], &y[n..], &loads, &mut out).unwrap();
            out
        };
        let mut y0 = q.clone();
        y0.extend(&zero);
        for j in 0..2 * n {
            let (mut yp, mut ym) = (y0.clone(), y0.clone());
            yp[j] += h;
            ym[j] -= h;
            let (ap, am) = (acc(&mut m, &yp), acc(&mut m, &ym));
            afd[(j % n, j)] = if j >= n { 1.0 } else { 0.0 };
            if j < n {
                afd[(j, j)] = 0.0;
            }
            for i in 0..n {
                afd[(n + i, j)] = (ap[i] - am[i]) / (2.0 * h);
            }
        }
        for i in 0..n {
            for j in 0..2 * n {
                afd[(i, j)] = if j == n + i { 1.0 } else { 0.0 };
            }
        }
        let ea = max_abs(&(&afd - &a)) / max_abs(&a);
        assert!(ea < 1e-6, "S={s}: state matrix error {ea:.1e}");
    }
}

/// Newton failure is reported, never a silent answer: 0 iterations allowed cannot converge.
#[test]
fn non_convergence_is_an_error() {
    let mut m = model(Params::PAPER, 3);
    let opts = magpipe::model::statics::NewtonOptions { tolerance: 1e-12, max_iterations: 1 };
    let r = m.newton_static(&Loads::steady(5.0, 20.0, 2.0), &[0.0; 3], opts);
    assert!(r.is_err(), "{r:?}");
    let e = r.unwrap_err().to_string();
    assert!(e.contains("did not converge"), "{e}");
    let r = m.static_equilibrium(&Loads::steady(f64::NAN, 1.0, 0.0), None);
    assert!(r.unwrap_err().to_string().contains("not a finite number"));
}

/// The damping matrix C^d of `linearise` (M21's closed form from the cumulatives Phi^c, Phi^s)
/// equals the central difference of N with unit steps in p, which is exact because N is
/// quadratic in p: to 1e-13 of its largest entry, with damping mu, at N = 3, 8 (the assembly
/// for N known at compile time) and 12 (the tiled one), S = 1..3, at rest and with flow.
#[test]
fn damping_matrix_equals_the_exact_difference_of_the_force() {
    for (s, n, v, p, alpha) in [(1u32, 3, 4.0, 10.0, PI / 3.0), (2, 8, 7.0, 15.0, 2.0), (3, 12, 5.0, 8.0, 1.0), (1, 8, 0.0, 12.0, 2.5)] {
        let mut m = model(Params { segments: s, mu: 0.01, ..Params::PAPER }, n);
        let loads = Loads::steady(v, p, alpha);
        let q = m.static_equilibrium(&loads, None).unwrap().q;
        let lin = m.linearise(&q, &loads).unwrap();
        let mut cd = DMatrix::zeros(n, n);
        let mut e = vec![0.0; n];
        for j in 0..n {
            e[j] = 1.0;
            let plus = m.generalized_forces(&q, &e, &loads).unwrap();
            e[j] = -1.0;
            let minus = m.generalized_forces(&q, &e, &loads).unwrap();
            e[j] = 0.0;
            cd.set_column(j, &(0.5 * (plus - minus)));
        }
        let err = max_abs(&(&cd - &lin.damping)) / max_abs(&cd);
        assert!(err < 1e-13, "S={s} N={n} v={v}: C^d off the difference by {err:.1e}");
    }
}
