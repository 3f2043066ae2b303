//! General piecewise-constant magnetisation (docs/model.md M3, M14, M19-M20, M31): five
//! consistency checks that need no new reference, plus the analytic Jacobians with a pattern.
//!
//! Each check compares the model with itself under an identity of the physics (or with an
//! independent fine quadrature) at a large-deflection, fast-moving state with every load on;
//! the tolerances are relative to the largest entry of the quantity compared and each says
//! what limits it (`MAGPIPE_MEASURE=1` prints the measured differences).

mod common;

use std::f64::consts::PI;

use magpipe::model::quadrature::{gauss_legendre, Quadrature};
use magpipe::model::{basis, Discretisation, Fidelity, Loads, Model, Params, Pattern, Segment};
use magpipe::simulation::{SimConfig, Simulation};
use magpipe::solver::Method;
use nalgebra::{DMatrix, DVector};

fn model(params: Params, modes: usize, fidelity: Fidelity) -> Model {
    Model::new(params, Discretisation::for_modes(modes), fidelity).unwrap()
}

fn pattern(segments: &[Segment]) -> Params {
    Params::PAPER.with_pattern(Pattern::new(segments).unwrap())
}

/// A severe state: tip angle about 1.6 rad (N = 3) with large rates.
fn state(n: usize) -> (Vec<f64>, Vec<f64>) {
    let q = (1..=n).map(|r| 1.3 * if r % 2 == 1 { 1.0 } else { -0.6 } / (r * r) as f64).collect();
    let p = (1..=n).map(|r| 2.5 * if r % 3 == 0 { -1.0 } else { 1.0 } / r as f64).collect();
    (q, p)
}

const LOADS: Loads = Loads { v: 7.0, v_rate: 2.0, p: 12.0, alpha: 1.1, p_rate: 0.0, alpha_rate: 0.0 };

/// Everything the model evaluates from the magnetisation at (q, p, loads): forces N, mass
/// matrix M, acceleration a, static residual K and its Jacobian, energy E, and (exact model)
/// the acceleration Jacobian.
struct Evaluation {
    force: DVector<f64>,
    mass: DMatrix<f64>,
    acceleration: Vec<f64>,
    residual: DVector<f64>,
    stiffness: DMatrix<f64>,
    energy: Option<f64>,
    jacobian: Option<(DMatrix<f64>, DMatrix<f64>)>,
}

fn evaluate(m: &mut Model, q: &[f64], p: &[f64], loads: &Loads) -> Evaluation {
    let n = q.len();
    let mut acceleration = vec![0.0; n];
    m.acceleration(q, p, loads, &mut acceleration).unwrap();
    let mut stiffness = DMatrix::zeros(n, n);
    let residual = m.static_residual(q, &Loads { v_rate: 0.0, ..*loads }, Some(&mut stiffness)).unwrap();
    let exact = m.fidelity() == Fidelity::Exact;
    Evaluation {
        force: m.generalized_forces(q, p, loads).unwrap(),
        mass: m.mass_matrix(q).unwrap(),
        acceleration,
        residual,
        stiffness,
        energy: exact.then(|| m.energy(q, p, loads).unwrap()),
        jacobian: m.acceleration_jacobian(q, p, loads).unwrap().map(|j| (j.d_dq, j.d_dp)),
    }
}

fn measure() -> bool {
    std::env::var_os("MAGPIPE_MEASURE").is_some()
}

/// max |a - b| / max(max |b|, 1e-300) over two lists of numbers.
fn rel(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0f64, |m, x| m.max(x.abs())).max(1e-300);
    a.iter().zip(b).fold(0.0f64, |m, (x, y)| m.max((x - y).abs())) / scale
}

/// The largest relative difference of every quantity of two evaluations (named in the panic).
fn compare(what: &str, a: &Evaluation, b: &Evaluation, tol: f64) -> f64 {
    let mut worst = 0.0f64;
    let mut check = |name: &str, x: &[f64], y: &[f64]| {
        let d = rel(x, y);
        assert!(d <= tol, "{what}: {name} differs by {d:e} (relative), tolerance {tol:e}");
        worst = worst.max(d);
    };
    check("N", a.force.as_slice(), b.force.as_slice());
    check("M", a.mass.as_slice(), b.mass.as_slice());
    check("a", &a.acceleration, &b.acceleration);
    check("K", a.residual.as_slice(), b.residual.as_slice());
    check("K_q", a.stiffness.as_slice(), b.stiffness.as_slice());
    if let (Some(x), Some(y)) = (a.energy, b.energy) {
        check("E", &[x], &[y]);
    }
    if let (Some((xq, xp)), Some((yq, yp))) = (&a.jacobian, &b.jacobian) {
        check("da/dq", xq.as_slice(), yq.as_slice());
        check("da/dp", xp.as_slice(), yp.as_slice());
    }
    if measure() {
        eprintln!("{what}: largest relative difference {worst:.2e}");
    }
    worst
}

/// Check 1: the pattern (+1, -1, +1) on equal segments is the paper's S = 3, to 1e-12: forces,
/// mass, acceleration, static residual and Jacobian, energy and acceleration Jacobian, exact
/// and cubic, N = 3 and 6. The two quadratures have the same panels and nodes (the pattern's
/// ends 1/3, 2/3 are the same doubles as k/S) and the same node values of chi, so only the
/// rounding of the panel edges could differ (measured: no difference at all); 1e-12 leaves
/// room for that. A 20 tau run at the paper's limit-cycle loads (flutter growing to eta1 = 0.8)
/// gives the same eta1 trace to 1e-10 (measured: identical).
#[test]
fn alternating_pattern_equals_three_segments() {
    let s3 = Params { segments: 3, ..Params::PAPER };
    let p3 = Params::PAPER.with_pattern(Pattern::alternating(3).unwrap());
    let explicit = pattern(&[Segment::tangential(1.0 / 3.0, 1.0), Segment::tangential(2.0 / 3.0, -1.0), Segment::tangential(1.0, 1.0)]);
    assert_eq!(p3, explicit);
    for n in [3, 6] {
        for fidelity in [Fidelity::Exact, Fidelity::Cubic] {
            let (mut a, mut b) = (model(s3, n, fidelity), model(p3, n, fidelity));
            assert_eq!(a.quadrature().len(), b.quadrature().len());
            let (q, p) = state(n);
            let (q, p) = if fidelity == Fidelity::Cubic { (q.iter().map(|x| 0.3 * x).collect(), p) } else { (q, p) };
            compare(
                &format!("S = 3 vs pattern, N = {n}, {fidelity:?}"),
                &evaluate(&mut b, &q, &p, &LOADS),
                &evaluate(&mut a, &q, &p, &LOADS),
                1e-12,
            );
        }
    }
    let run = |params: Params| {
        let cfg = SimConfig { params, method: Method::Dopri5 { rtol: 1e-8, atol: 1e-10 }, ..Default::default() };
        let mut sim = Simulation::new(cfg).unwrap();
        sim.set_loads(10.0, 10.0, PI / 3.0, false).unwrap();
        sim.set_coordinates(&[0.01, 0.0, 0.0], &[0.0; 3]).unwrap();
        (0..200)
            .map(|_| {
                sim.advance(0.1).unwrap();
                sim.tip().unwrap().eta1
            })
            .collect::<Vec<f64>>()
    };
    let (ta, tb) = (run(s3), run(p3));
    let d = ta.iter().zip(&tb).fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    let amplitude = ta.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if measure() {
        eprintln!("S = 3 vs pattern: eta1 traces differ by {d:.2e} (amplitude {amplitude:.3})");
    }
    assert!(amplitude > 0.1 && d <= 1e-10, "eta1 traces differ by {d:e}");
}

/// An unequal pattern with directions, used by several checks.
fn unequal() -> [Segment; 3] {
    [
        Segment { end: 0.22, strength: 1.0, angle: 0.4 },
        Segment { end: 0.71, strength: -0.6, angle: -1.2 },
        Segment { end: 1.0, strength: 0.8, angle: 2.0 },
    ]
}

/// Check 2: strengths scaled by c equal the field scaled by c, N is affine in P and the
/// magnetic terms are products P m_r: every quantity of the pattern with strengths c m_r under
/// P equals the pattern m_r under c P, for c = 2.5, -0.4 and 7 (strengths up to 5.6), exact
/// and cubic. The only difference is the rounding of P (c m_r) against (c P) m_r: measured
/// up to 1.5e-15; tolerance 1e-13.
#[test]
fn scaled_strengths_equal_a_scaled_field() {
    for c in [2.5, -0.4, 7.0] {
        let base = unequal();
        let scaled: Vec<Segment> = base.iter().map(|s| Segment { strength: c * s.strength, ..*s }).collect();
        for fidelity in [Fidelity::Exact, Fidelity::Cubic] {
            let (mut a, mut b) = (model(pattern(&scaled), 4, fidelity), model(pattern(&base), 4, fidelity));
            let (q, p) = state(4);
            let (q, p) = if fidelity == Fidelity::Cubic { (q.iter().map(|x| 0.3 * x).collect(), p) } else { (q, p) };
            let field = Loads { p: c * LOADS.p, ..LOADS };
            compare(
                &format!("strengths x {c} vs P x {c}, {fidelity:?}"),
                &evaluate(&mut a, &q, &p, &LOADS),
                &evaluate(&mut b, &q, &p, &field),
                1e-13,
            );
        }
    }
}

/// Check 3: a uniform direction phi with field angle alpha equals direction 0 with field
/// angle alpha - phi: the torque density is `m sin(th + phi - alpha)` (M14) and the potential
/// `-P m [cos(th + phi - alpha) - cos(phi - alpha)]` (M31). The general path (chi_n != 0, with
/// cos phi and sin phi rounded once) against the paper's (chi_n = 0), for phi = 0.7, -2.9, pi/2,
/// exact and cubic (the cubic model's density `chi_t S(th - alpha) + chi_n C(th - alpha)`, with
/// S, C truncated in th only, is `m [S(th) cos(alpha - phi) - C(th) sin(alpha - phi)]` as well):
/// measured up to 6e-16; tolerance 1e-13.
#[test]
fn uniform_direction_is_a_turned_field() {
    for fidelity in [Fidelity::Exact, Fidelity::Cubic] {
        for phi in [0.7, -2.9, PI / 2.0] {
            let turned: Vec<Segment> = unequal().iter().map(|s| Segment { angle: phi, ..*s }).collect();
            let along: Vec<Segment> = unequal().iter().map(|s| Segment { angle: 0.0, ..*s }).collect();
            let (mut a, mut b) = (model(pattern(&turned), 4, fidelity), model(pattern(&along), 4, fidelity));
            let (q, p) = state(4);
            let (q, p) = if fidelity == Fidelity::Cubic { (q.iter().map(|x| 0.3 * x).collect(), p) } else { (q, p) };
            let field = Loads { alpha: LOADS.alpha - phi, ..LOADS };
            let what = format!("direction {phi:.4} vs alpha - {phi:.4}, {fidelity:?}");
            compare(&what, &evaluate(&mut a, &q, &p, &LOADS), &evaluate(&mut b, &q, &p, &field), 1e-13);
        }
    }
}

/// Check 4: a segment of strength 0 is an unmagnetised piece. (a) Its direction does not
/// matter: identical results, bit for bit. (b) Superposition: the magnetic part N(P) - N(0) of
/// (1, 0, 1) plus that of (0, 1, 0) on the same ends is that of the uniformly magnetised pipe
/// (1, 1, 1), and each piece acts only where it is magnetised (the three patterns share their
/// panels; N is affine in the strengths): measured 5e-16 (exact), 1.3e-15 (cubic), tolerance
/// 1e-13. (c) All strengths 0
/// is the pipe without field: identical to P = 0, bit for bit.
#[test]
fn zero_strength_is_an_unmagnetised_piece() {
    let ends = [0.3, 0.6, 1.0];
    let with = |m: [f64; 3], angle: f64| -> Vec<Segment> { (0..3).map(|r| Segment { end: ends[r], strength: m[r], angle }).collect() };
    let (q, p) = state(3);
    let bits = |e: &Evaluation| -> Vec<u64> {
        let mut v: Vec<u64> = e
            .force
            .iter()
            .chain(e.mass.iter())
            .chain(&e.acceleration)
            .chain(e.residual.iter())
            .chain(e.stiffness.iter())
            .map(|x| x.to_bits())
            .collect();
        v.extend(e.energy.map(f64::to_bits));
        if let Some((dq, dp)) = &e.jacobian {
            v.extend(dq.iter().chain(dp.iter()).map(|x| x.to_bits()));
        }
        v
    };
    for fidelity in [Fidelity::Exact, Fidelity::Cubic] {
        // (a) The direction of the unmagnetised middle piece.
        let mid = |angle: f64| {
            let mut s = with([1.0, 0.0, 1.0], 0.0);
            s[1].angle = angle;
            evaluate(&mut model(pattern(&s), 3, fidelity), &q, &p, &LOADS)
        };
        assert_eq!(bits(&mid(1.3)), bits(&mid(0.0)), "{fidelity:?}: the direction of a zero segment matters");
        // (b) Superposition of the magnetised pieces.
        let magnetic = |m: [f64; 3]| {
            let mut model = model(pattern(&with(m, 0.0)), 3, fidelity);
            model.generalized_forces(&q, &p, &LOADS).unwrap() - model.generalized_forces(&q, &p, &Loads { p: 0.0, ..LOADS }).unwrap()
        };
        let sum = magnetic([1.0, 0.0, 1.0]) + magnetic([0.0, 1.0, 0.0]);
        let whole = magnetic([1.0, 1.0, 1.0]);
        let d = rel(sum.as_slice(), whole.as_slice());
        if measure() {
            eprintln!("{fidelity:?}: (1, 0, 1) + (0, 1, 0) vs (1, 1, 1): {d:.2e}");
        }
        assert!(d <= 1e-13, "{fidelity:?}: superposition off by {d:e}");
        // (c) No magnetisation at all is no field.
        let none = evaluate(&mut model(pattern(&with([0.0; 3], 0.9)), 3, fidelity), &q, &p, &LOADS);
        let no_field = evaluate(&mut model(pattern(&with([0.0; 3], 0.9)), 3, fidelity), &q, &p, &Loads { p: 0.0, ..LOADS });
        assert_eq!(bits(&none), bits(&no_field), "{fidelity:?}: an unmagnetised pipe feels the field");
    }
}

/// `(nodes, weights)` of a composite Gauss-Legendre rule with `panels` equal panels of `n`
/// nodes on each of the intervals between consecutive `breaks`.
fn fine_rule(breaks: &[f64], panels: usize, n: usize) -> (Vec<f64>, Vec<f64>) {
    let (xr, wr) = gauss_legendre(n);
    let (mut x, mut w) = (Vec::new(), Vec::new());
    for seg in breaks.windows(2) {
        let h = (seg[1] - seg[0]) / panels as f64;
        for k in 0..panels {
            let a = seg[0] + k as f64 * h;
            for j in 0..n {
                x.push(a + 0.5 * h * (xr[j] + 1.0));
                w.push(0.5 * h * wr[j]);
            }
        }
    }
    (x, w)
}

/// Check 5: an unequal two-segment pattern (ends 0.35, 1; strengths 1.5, -0.7; directions 0.4,
/// -1.1) against a fine-quadrature evaluation of the energy. At v = 0 the static residual K
/// (M19) is the gradient of the potential energy V (M31 without the kinetic term), written here
/// from the physics, `-P m [cos(th + phi - alpha) - cos(phi - alpha)]`, and integrated on 2 x 400
/// panels of 12 Gauss nodes, independently of the model's rule (3 panels of 11 nodes):
/// - K against the fine gradient `dV/dq_i` (its integrand differentiated by hand): measured
///   up to 3.8e-15 at three states (the model's rule is converged because the segment end is a
///   panel end); tolerance 1e-12;
/// - K against central differences of the fine V (step 1e-4, truncation error ~1e-9):
///   measured up to 1.0e-9, tolerance 1e-7;
/// - the model's `energy` against the fine V: measured up to 7.6e-15, tolerance 1e-12;
/// - a rule that ignores the segment end (one panel of the same 33 nodes) misses the jump by
///   more than 1e-5: the check is sensitive to the alignment.
#[test]
fn unequal_two_segment_pattern_against_the_energy_gradient() {
    let segs = [Segment { end: 0.35, strength: 1.5, angle: 0.4 }, Segment { end: 1.0, strength: -0.7, angle: -1.1 }];
    let params = pattern(&segs);
    let n = 3;
    let mut m = model(params, n, Fidelity::Exact);
    assert_eq!(m.quadrature().len(), 33, "3 panels of 11 nodes (0.35 needs 1 panel, 0.65 needs 2 of width <= 1/2)");
    let loads = Loads { v: 0.0, v_rate: 0.0, p: 9.0, alpha: 2.2, p_rate: 0.0, alpha_rate: 0.0 };
    let (x, w) = fine_rule(&[0.0, 0.35, 1.0], 400, 12);
    let theta = |q: &[f64], xi: f64| -> f64 { (0..n).map(|r| q[r] * basis::phi(r + 1, xi)).sum() };
    let seg_of = |xi: f64| if xi < 0.35 { segs[0] } else { segs[1] };
    let potential = |q: &[f64]| -> f64 {
        let bending: f64 = (0..n).map(|i| 0.25 * basis::lambda(i + 1).powi(2) * q[i] * q[i]).sum();
        let field: f64 = x
            .iter()
            .zip(&w)
            .map(|(&xi, &wk)| {
                let (th, s) = (theta(q, xi), seg_of(xi));
                wk * (params.gamma * (1.0 - xi) * (1.0 - th.cos())
                    - loads.p * s.strength * ((th + s.angle - loads.alpha).cos() - (s.angle - loads.alpha).cos()))
            })
            .sum();
        bending + field
    };
    let gradient = |q: &[f64]| -> Vec<f64> {
        (0..n)
            .map(|i| {
                0.5 * basis::lambda(i + 1).powi(2) * q[i]
                    + x.iter()
                        .zip(&w)
                        .map(|(&xi, &wk)| {
                            let (th, s) = (theta(q, xi), seg_of(xi));
                            wk * basis::phi(i + 1, xi)
                                * (params.gamma * (1.0 - xi) * th.sin() + loads.p * s.strength * (th + s.angle - loads.alpha).sin())
                        })
                        .sum::<f64>()
            })
            .collect()
    };
    for q in [vec![1.3, -0.15, 0.05], vec![-2.4, 0.6, -0.2], vec![0.2, 0.1, -0.05]] {
        let k = m.static_residual(&q, &loads, None).unwrap();
        let g = gradient(&q);
        let d_grad = rel(k.as_slice(), &g);
        let h = 1e-4;
        let fd: Vec<f64> = (0..n)
            .map(|i| {
                let (mut qp, mut qm) = (q.clone(), q.clone());
                qp[i] += h;
                qm[i] -= h;
                (potential(&qp) - potential(&qm)) / (2.0 * h)
            })
            .collect();
        let d_fd = rel(k.as_slice(), &fd);
        let e = m.energy(&q, &[0.0; 3], &loads).unwrap();
        let d_e = (e - potential(&q)).abs() / potential(&q).abs();
        if measure() {
            eprintln!("q = {q:?}: K vs fine gradient {d_grad:.2e}, vs differences of the fine V {d_fd:.2e}, energy {d_e:.2e}");
        }
        assert!(d_grad <= 1e-12, "K vs the fine gradient: {d_grad:e}");
        assert!(d_fd <= 1e-7, "K vs differences of the fine energy: {d_fd:e}");
        assert!(d_e <= 1e-12, "energy vs the fine energy: {d_e:e}");
    }
    // A rule that ignores the segment end (one panel of 33 nodes) is visibly worse: the check
    // above is sensitive to the alignment.
    let misaligned = Quadrature::new(1, 1, 33).unwrap();
    let (xs, ws) = (&misaligned.nodes, &misaligned.weights);
    let q = [1.3, -0.15, 0.05];
    let crude: f64 = xs
        .iter()
        .zip(ws)
        .map(|(&xi, &wk)| {
            let (th, s) = (theta(&q, xi), seg_of(xi));
            wk * basis::phi(1, xi) * s.strength * (th + s.angle - loads.alpha).sin()
        })
        .sum();
    let fine: f64 = x
        .iter()
        .zip(&w)
        .map(|(&xi, &wk)| {
            let (th, s) = (theta(&q, xi), seg_of(xi));
            wk * basis::phi(1, xi) * s.strength * (th + s.angle - loads.alpha).sin()
        })
        .sum();
    assert!((crude - fine).abs() > 1e-5 * fine.abs(), "a misaligned rule should miss the jump: {crude} vs {fine}");
}

/// The Jacobians stay analytic with a pattern: da/dq, da/dp (exact model) and the static
/// K_q (exact and cubic) equal central differences (step 1e-6) to a relative 1e-6, as for the
/// paper's S (tests/physics_jacobian.rs), for the unequal pattern with directions.
#[test]
fn jacobians_with_a_pattern_match_finite_differences() {
    let n = 4;
    let (q, p) = state(n);
    let h = 1e-6;
    let mut m = model(pattern(&unequal()), n, Fidelity::Exact);
    common::assert_acceleration_jacobian_matches_differences(&mut m, &q, &p, &LOADS, "unequal pattern");
    for fidelity in [Fidelity::Exact, Fidelity::Cubic] {
        let mut m = model(pattern(&unequal()), n, fidelity);
        let steady = Loads { v_rate: 0.0, ..LOADS };
        let mut kq = DMatrix::zeros(n, n);
        m.static_residual(&q, &steady, Some(&mut kq)).unwrap();
        for j in 0..n {
            let (mut qp, mut qm) = (q.clone(), q.clone());
            qp[j] += h;
            qm[j] -= h;
            let fd = (m.static_residual(&qp, &steady, None).unwrap() - m.static_residual(&qm, &steady, None).unwrap()) / (2.0 * h);
            for i in 0..n {
                assert!((fd[i] - kq[(i, j)]).abs() < 1e-6 * kq.amax(), "{fidelity:?} dK_{i}/dq_{j}: fd {} vs {}", fd[i], kq[(i, j)]);
            }
        }
    }
}

/// A pattern runs through the whole core: statics, stability, the branch rule's equilibrium
/// and a simulation, with finite results; the energy is conserved without damping and flow
/// (the pattern's torque is conservative), to the integrator's tolerance.
#[test]
fn a_pattern_runs_through_statics_stability_and_dynamics() {
    let params = Params { mu: 0.0, ..pattern(&unequal()) };
    let mut m = model(params, 3, Fidelity::Exact);
    let loads = Loads::steady(2.0, 8.0, 0.9);
    let (q_s, report) = m.stability(&loads, None).unwrap();
    assert!(q_s.iter().all(|x| x.is_finite()) && report.max_real.is_finite());
    let cfg = SimConfig { params, method: Method::Dopri5 { rtol: 1e-10, atol: 1e-12 }, ..Default::default() };
    let mut sim = Simulation::new(cfg).unwrap();
    sim.set_loads(0.0, 8.0, 0.9, false).unwrap();
    sim.set_coordinates(&[0.8, -0.1, 0.05], &[0.0; 3]).unwrap();
    let field = Loads::steady(0.0, 8.0, 0.9);
    let e0 = sim.model().energy(&[0.8, -0.1, 0.05], &[0.0; 3], &field).unwrap();
    sim.advance(10.0).unwrap();
    let (q, p) = (sim.q().to_vec(), sim.p().to_vec());
    let e1 = sim.model().energy(&q, &p, &field).unwrap();
    assert!((e1 - e0).abs() < 1e-7 * e0.abs().max(1.0), "energy {e0} -> {e1}");
    assert!(sim.equilibrium().unwrap().iter().all(|x| x.is_finite()));
}
