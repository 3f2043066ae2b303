//! Branches of equilibria and the branch rule (src/model/branches/), against values computed
//! independently of the continuation: the one-mode Rayleigh quotient of the straight pipe,
//! the extended system `K = 0, det K_q = 0` solved directly, energy minima, and the exact
//! dynamics.

use std::f64::consts::PI;

use magpipe::model::branches::{Instability, PathEvent, PathOptions};
use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};
use magpipe::simulation::{DynamicSettle, Reduction, SimConfig, Simulation};
use magpipe::solver::Method;
use nalgebra::DMatrix;

fn model(segments: u32, modes: usize) -> Model {
    Model::new(Params { segments, ..Params::PAPER }, Discretisation::for_modes(modes), Fidelity::Exact).unwrap()
}

fn opts() -> PathOptions {
    PathOptions::default()
}

/// P at which the field at rest (alpha = pi, S = 1) leaves the straight pipe: the first branch
/// point of the path.
fn branch_point_at_rest(m: &mut Model) -> f64 {
    let mut events = Vec::new();
    m.field_at_rest(12.0, PI, &opts(), &mut DynamicSettle::default(), &mut events).unwrap();
    match events.first() {
        Some(PathEvent::BranchPoint { at, .. }) => *at,
        e => panic!("expected a branch point first, got {e:?}"),
    }
}

/// `det K_q` of the straight pipe at rest under (P, alpha = pi).
fn straight_det(m: &mut Model, p: f64) -> f64 {
    let n = m.modes();
    let mut kq = DMatrix::zeros(n, n);
    m.static_residual(&vec![0.0; n], &Loads::steady(0.0, p, PI), Some(&mut kq)).unwrap();
    kq.determinant()
}

/// The extended system on the straight pipe: `K(0, P) = 0` holds for every P at alpha = pi,
/// so `det K_q(0, P) = 0` alone fixes the branch point; solved by bisection.
fn extended_system_branch_point(m: &mut Model) -> f64 {
    let (mut a, mut b) = (1.0, 20.0);
    assert!(straight_det(m, a) > 0.0 && straight_det(m, b) < 0.0);
    for _ in 0..80 {
        let c = 0.5 * (a + b);
        if straight_det(m, c) > 0.0 {
            a = c;
        } else {
            b = c;
        }
    }
    0.5 * (a + b)
}

#[test]
fn branch_point_at_alpha_pi_matches_rayleigh_and_the_extended_system() {
    // One-mode Rayleigh quotient with phi_1 = sin(pi xi / 2): bending pi^2/8, gravity
    // gamma (1/4 - 1/pi^2), load P/2 (for S = 1 the field is a dead tip-like load).
    let gamma = Params::PAPER.gamma;
    let rayleigh = PI * PI / 4.0 + gamma * (0.5 - 2.0 / (PI * PI));
    assert!((rayleigh - 8.0875).abs() < 1e-3);
    // N = 1 is the Rayleigh quotient itself.
    let p1 = branch_point_at_rest(&mut model(1, 1));
    assert!((p1 - rayleigh).abs() < 1e-8, "N = 1: {p1} against the Rayleigh quotient {rayleigh}");
    // Ritz: the threshold falls with N, stays below the bound, converges; the continuation's
    // branch point is the extended system's root.
    let mut last = rayleigh;
    let mut values = Vec::new();
    for n in [2, 3, 4, 6, 8, 10] {
        let mut m = model(1, n);
        let p = branch_point_at_rest(&mut m);
        let direct = extended_system_branch_point(&mut m);
        assert!((p - direct).abs() < 1e-8, "N = {n}: continuation {p} against the extended system {direct}");
        assert!(p <= last + 1e-9, "N = {n}: {p} above N - 1's {last}");
        last = p;
        values.push(p);
    }
    assert!((values[1] - 7.4533).abs() < 1e-3, "N = 3: {}", values[1]);
    let (p8, p10) = (values[4], values[5]);
    assert!((p8 - p10).abs() < 1e-4, "N = 8 {p8} against N = 10 {p10}");
}

/// Solve the extended system `K(q, v) = 0, det K_q(q, v) = 0` for (q, v) by Newton's method
/// with a finite-difference Jacobian, from `(q0, v0)`.
fn extended_system_fold(m: &mut Model, p: f64, alpha: f64, q0: &[f64], v0: f64) -> (Vec<f64>, f64) {
    let n = m.modes();
    let f = |m: &mut Model, x: &[f64]| -> Vec<f64> {
        let loads = Loads::steady(x[n], p, alpha);
        let mut kq = DMatrix::zeros(n, n);
        let k = m.static_residual(&x[..n], &loads, Some(&mut kq)).unwrap();
        let mut out: Vec<f64> = k.iter().cloned().collect();
        out.push(kq.determinant());
        out
    };
    let mut x: Vec<f64> = q0.iter().cloned().chain([v0]).collect();
    for _ in 0..50 {
        let r = f(m, &x);
        if r.iter().map(|v| v.abs()).fold(0.0, f64::max) < 1e-12 {
            break;
        }
        let mut jac = DMatrix::zeros(n + 1, n + 1);
        for j in 0..=n {
            let h = 1e-7 * x[j].abs().max(1.0);
            let mut xp = x.clone();
            xp[j] += h;
            let mut xm = x.clone();
            xm[j] -= h;
            let (rp, rm) = (f(m, &xp), f(m, &xm));
            for i in 0..=n {
                jac[(i, j)] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        let dx = jac.lu().solve(&nalgebra::DVector::from_vec(r.iter().map(|v| -v).collect())).unwrap();
        for j in 0..=n {
            x[j] += dx[j];
        }
    }
    (x[..n].to_vec(), x[n])
}

#[test]
fn a_fold_in_v_agrees_with_the_extended_system() {
    // S = 1, alpha = pi, P = 12.5: the buckled branch folds back in v before it reaches the
    // straight pipe; the path jumps there.
    let mut m = model(1, 3);
    let path = m.flow_path(12.5, PI, 30.0, &opts(), &mut DynamicSettle::default()).unwrap();
    let at = path
        .critical
        .events
        .iter()
        .find_map(|e| match e {
            PathEvent::Jump { at, .. } => Some(*at),
            _ => None,
        })
        .expect("a jump on the path");
    // The last stable knot before the fold seeds the extended system, 0.05 below it in v.
    let (vk, qk) = path.knots.iter().rev().find(|(v, _)| *v < at - 0.05).cloned().unwrap();
    let (q_fold, v_fold) = extended_system_fold(&mut m, 12.5, PI, &qk, vk);
    assert!((v_fold - at).abs() < 1e-7, "extended system v = {v_fold}, continuation {at}");
    assert!(q_fold.iter().any(|x| x.abs() > 1e-2), "the fold is on the buckled branch: {q_fold:?}");
    // After the snap the path is on the straight pipe, which then flutters.
    assert_eq!(path.critical.kind, Instability::Flutter);
    assert!(path.critical.v_cr.unwrap() > at);
}

/// The Fig. 5 grid: S = 1..4, alpha in {0, pi/3, 2pi/3, pi}, P = 0, 2.5, .., 15.
fn fig5_grid() -> Vec<(u32, f64, f64)> {
    let mut g = Vec::new();
    for s in 1..=4 {
        for a in [0.0, PI / 3.0, 2.0 * PI / 3.0, PI] {
            for k in 0..=6 {
                g.push((s, a, 2.5 * k as f64));
            }
        }
    }
    g
}

#[test]
fn fig5_grid_has_no_spurious_zeros_and_keeps_the_unique_branch_values() {
    let mut unchanged = 0;
    let mut changed = Vec::new();
    for (s, alpha, p) in fig5_grid() {
        let mut m = model(s, 3);
        let path = m.flow_path(p, alpha, 30.0, &opts(), &mut DynamicSettle::default()).unwrap();
        let v_cr = path.critical.v_cr.expect("every grid point loses stability below v = 30");
        // A stable equilibrium exists at rest everywhere on the grid: v_cr > 0.
        assert!(path.rest_loss.is_none() && v_cr > 1.0, "S = {s}, alpha = {alpha}, P = {p}: v_cr = {v_cr}");
        let old = m.critical_velocity(p, alpha, Default::default()).unwrap().v_cr.unwrap();
        let switched = path.critical.events.iter().any(|e| !matches!(e, PathEvent::Loss { .. }));
        if switched {
            changed.push((s, alpha, p, old, v_cr));
        } else {
            // The branch from the straight pipe is the path: the old scan's value, to 1e-6.
            assert!((v_cr - old).abs() < 1e-6, "S = {s}, alpha = {alpha}, P = {p}: {v_cr} against {old}");
            unchanged += 1;
        }
    }
    // The 10 points where the old scan gave 0, and S = 2 at alpha = pi, P = 12.5 and 15, where
    // the straight pipe diverges into a stable buckled branch (a pitchfork in v) instead of
    // losing stability.
    assert_eq!(unchanged, 100, "changed: {changed:?}");
    assert_eq!(changed.len(), 12);
}

#[test]
fn equilibria_at_rest_are_energy_minima() {
    for (s, alpha, p) in
        [(1, PI, 10.0), (1, PI, 15.0), (1, 2.3, 15.0), (1, 2.8, 15.0), (2, 0.0, 12.5), (3, PI, 15.0), (4, 0.0, 15.0), (2, 1.0, 7.0)]
    {
        let mut m = model(s, 3);
        let loads = Loads::steady(0.0, p, alpha);
        let eq = m.path_equilibrium(&loads, &opts(), &mut DynamicSettle::default()).unwrap();
        assert!(eq.stable);
        let n = m.modes();
        let mut kq = DMatrix::zeros(n, n);
        let k = m.static_residual(&eq.q, &loads, Some(&mut kq)).unwrap();
        assert!(k.amax() < 1e-10);
        // K_q is the Hessian of the potential at v = 0: symmetric and positive definite.
        assert!((&kq - kq.transpose()).amax() < 1e-12);
        let lowest = kq.clone().symmetric_eigenvalues().min();
        assert!(lowest > 0.0, "S = {s}, alpha = {alpha}, P = {p}: lowest Hessian eigenvalue {lowest}");
        // A local minimum of the energy (kinetic part zero at rest): every nearby state is higher.
        let e0 = m.energy(&eq.q, &vec![0.0; n], &loads).unwrap();
        for i in 0..n {
            for d in [-1e-3, 1e-3] {
                let mut q = eq.q.clone();
                q[i] += d;
                assert!(m.energy(&q, &vec![0.0; n], &loads).unwrap() > e0);
            }
        }
    }
}

fn dynamics(segments: u32) -> Simulation {
    let params = Params { segments, ..Params::PAPER };
    Simulation::new(SimConfig { params, method: Method::Dop853 { rtol: 1e-10, atol: 1e-12 }, ..SimConfig::default() }).unwrap()
}

fn max_dev(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn the_dynamics_stay_at_the_stable_equilibria_and_leave_the_unstable_straight_pipe_for_them() {
    // (S, alpha, P, v): buckled at rest and with flow, and S = 2 past its pitchfork in v.
    for (s, alpha, p, v) in [(1, PI, 10.0, 1.0), (1, PI, 8.0, 0.5), (2, PI, 12.5, 6.0)] {
        let mut sim = dynamics(s);
        sim.set_loads(v, p, alpha, false).unwrap();
        assert!(sim.start_at_equilibrium().unwrap());
        let q_eq = sim.q().to_vec();
        assert!(q_eq.iter().any(|x| x.abs() > 1e-2), "a buckled equilibrium: {q_eq:?}");
        let eta = sim.tip().unwrap().eta1;
        assert!(eta > 0.0, "buckling_side = +1 gives eta1 > 0: {eta}");
        // Next to it: stays within 1e-6.
        let mut q = q_eq.clone();
        q[0] += 1e-8;
        sim.set_coordinates(&q, &vec![0.0; q.len()]).unwrap();
        let mut worst: f64 = 0.0;
        for _ in 0..100 {
            sim.advance(1.0).unwrap();
            worst = worst.max(max_dev(sim.q(), &q_eq));
        }
        assert!(worst < 1e-6, "S = {s}, P = {p}, v = {v}: drifted {worst:.2e}");
        // From the straight pipe nudged to the +eta1 side: settles on that equilibrium.
        let mut sim = dynamics(s);
        sim.set_loads(v, p, alpha, false).unwrap();
        let n = sim.modes();
        let mut q0 = vec![0.0; n];
        q0[0] = 1e-3;
        sim.set_coordinates(&q0, &vec![0.0; n]).unwrap();
        let mut settled = false;
        for _ in 0..300 {
            sim.advance(5.0).unwrap();
            if max_dev(sim.q(), &q_eq) < 1e-5 && sim.p().iter().all(|x| x.abs() < 1e-5) {
                settled = true;
                break;
            }
        }
        assert!(settled, "S = {s}, P = {p}, v = {v}: ended at {:?}, not {q_eq:?}", sim.q());
    }
}

#[test]
fn buckling_side_picks_the_mirror_image() {
    let mut plus = dynamics(1);
    let mut minus = Simulation::new(SimConfig { buckling_side: -1.0, ..*plus.config() }).unwrap();
    for sim in [&mut plus, &mut minus] {
        sim.set_loads(0.0, 10.0, PI, false).unwrap();
        sim.start_at_equilibrium().unwrap();
    }
    assert!(plus.tip().unwrap().eta1 > 0.1);
    assert!(max_dev(plus.q(), &minus.q().iter().map(|x| -x).collect::<Vec<_>>()) < 1e-12);
    assert!(Simulation::new(SimConfig { buckling_side: 0.0, ..SimConfig::default() }).is_err());
}

#[test]
fn the_stability_outputs_do_not_depend_on_history() {
    let target = (1.5, 12.5, PI);
    let mut fresh = dynamics(1);
    fresh.set_loads(target.0, target.1, target.2, false).unwrap();
    let a = fresh.analysis().unwrap();
    let k = fresh.stable_equilibria().unwrap();
    let q = fresh.equilibrium().unwrap();
    // The same inputs reached by steps: the field swept through the other side, v above the
    // fold and back, with the analyses read at every step.
    let mut stepped = dynamics(1);
    for (v, p, alpha) in [(0.0, 5.0, 0.0), (0.0, 12.5, 2.0), (3.0, 12.5, 3.5), (4.0, 12.5, PI), (2.6, 12.5, PI), target] {
        stepped.set_loads(v, p, alpha, false).unwrap();
        stepped.analysis().unwrap();
        stepped.stable_equilibria().unwrap();
    }
    let b = stepped.analysis().unwrap();
    assert_eq!(a.critical_velocity.to_bits(), b.critical_velocity.to_bits());
    assert_eq!(a.instability, b.instability);
    assert!((a.stability_margin - b.stability_margin).abs() < 1e-12);
    assert!(max_dev(&q, &stepped.equilibrium().unwrap()) < 1e-12);
    assert_eq!(k, stepped.stable_equilibria().unwrap());
    assert_eq!(k, 2, "buckled to either side at v = 1.5, P = 12.5");
}

#[test]
fn the_path_equilibrium_is_the_same_from_the_cached_path() {
    let mut m = model(1, 3);
    for p in [10.0, 12.5, 15.0] {
        let path = m.flow_path(p, PI, 30.0, &opts(), &mut DynamicSettle::default()).unwrap();
        for k in 0..=20 {
            let v = 0.2 * k as f64;
            let direct = m.path_equilibrium(&Loads::steady(v, p, PI), &opts(), &mut DynamicSettle::default()).unwrap();
            let cached = m.equilibrium_on_path(&path, v, &opts(), &mut DynamicSettle::default()).unwrap();
            assert_eq!(direct.stable, cached.stable);
            assert!(max_dev(&direct.q, &cached.q) < 1e-10, "P = {p}, v = {v}");
        }
    }
}

#[test]
fn deflation_finds_both_buckled_equilibria_and_the_straight_pipe() {
    let mut m = model(1, 3);
    let found = m.equilibria(&Loads::steady(0.0, 10.0, PI), &[]).unwrap();
    assert_eq!(found.len(), 3, "{found:?}");
    let straight = found.iter().find(|(q, _)| q.iter().all(|x| x.abs() < 1e-9)).expect("the straight pipe");
    assert!(!straight.1, "the straight pipe is unstable past P = 7.45");
    assert_eq!(found.iter().filter(|(_, s)| *s).count(), 2);
    // Below the branch point only the straight pipe.
    let found = m.equilibria(&Loads::steady(0.0, 5.0, PI), &[]).unwrap();
    assert_eq!(found.len(), 1);
}

#[test]
fn quasistatic_rung_snaps_through_a_fold_to_where_the_dynamics_go() {
    // S = 1, P = 15, v = 1: alpha swept from 2.6 past pi; the pipe, deflected to eta1 > 0,
    // stays on its branch past pi (bistable) until that branch folds, then snaps to eta1 < 0.
    let base = SimConfig { method: Method::Dop853 { rtol: 1e-8, atol: 1e-10 }, ..SimConfig::default() };
    let mut qs = Simulation::new(SimConfig { reduction: Reduction::Quasistatic, ..base }).unwrap();
    let mut exact = Simulation::new(base).unwrap();
    let (p, v) = (15.0, 1.0);
    for sim in [&mut qs, &mut exact] {
        sim.set_loads(v, p, 2.6, false).unwrap();
        sim.start_at_equilibrium().unwrap();
    }
    let steps = 400;
    let mut jumped_at = None;
    for k in 1..=steps {
        let alpha = 2.6 + 1.4 * k as f64 / steps as f64;
        for sim in [&mut qs, &mut exact] {
            sim.set_loads(v, p, alpha, false).unwrap();
            sim.advance(1.0).unwrap();
        }
        if let Some(note) = qs.take_quasistatic_note() {
            assert!(matches!(note, magpipe::simulation::QuasistaticNote::Jump { .. }), "{note:?}");
            jumped_at.get_or_insert(alpha);
        }
    }
    let alpha_jump = jumped_at.expect("the quasistatic rung snapped");
    assert!(alpha_jump > PI, "past pi: {alpha_jump}");
    assert!(qs.tip().unwrap().eta1 < 0.0);
    // The exact dynamics snapped too and, after settling, are where the quasistatic rung is.
    for _ in 0..200 {
        exact.advance(1.0).unwrap();
    }
    assert!(max_dev(exact.q(), qs.q()) < 1e-4, "exact {:?} quasistatic {:?}", exact.q(), qs.q());
}

#[test]
fn continuation_in_alpha_finds_the_fold_where_the_quasistatic_rung_snaps() {
    // S = 1, P = 15, v = 1: the branch deflected to eta1 > 0, continued in alpha from 2.6 up,
    // folds past pi; the extended system `K = 0, det K_q = 0` in (q, alpha) agrees.
    let mut m = model(1, 3);
    let base = Loads::steady(1.0, 15.0, 2.6);
    let q0 = m.path_equilibrium(&base, &opts(), &mut DynamicSettle::default()).unwrap().q;
    let trace = m.trace_branch(magpipe::model::branches::Parameter::FieldAngle, &base, &q0, 1.0, (2.0, 4.5), 0.05, 400).unwrap();
    let (alpha_fold, q_fold) = trace.folds.first().cloned().expect("a fold in alpha");
    assert!(alpha_fold > PI && alpha_fold < 4.0, "{alpha_fold}");
    // The extended system in (q, alpha), by Newton with a finite-difference Jacobian.
    let n = m.modes();
    let f = |m: &mut Model, x: &[f64]| -> Vec<f64> {
        let loads = Loads::steady(1.0, 15.0, x[n]);
        let mut kq = DMatrix::zeros(n, n);
        let k = m.static_residual(&x[..n], &loads, Some(&mut kq)).unwrap();
        k.iter().cloned().chain([kq.determinant()]).collect()
    };
    let mut x: Vec<f64> = q_fold.iter().map(|v| v * 0.98).chain([alpha_fold - 0.02]).collect();
    for _ in 0..50 {
        let r = f(&mut m, &x);
        let mut jac = DMatrix::zeros(n + 1, n + 1);
        for j in 0..=n {
            let h = 1e-7;
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[j] += h;
            xm[j] -= h;
            let (rp, rm) = (f(&mut m, &xp), f(&mut m, &xm));
            for i in 0..=n {
                jac[(i, j)] = (rp[i] - rm[i]) / (2.0 * h);
            }
        }
        let dx = jac.lu().solve(&nalgebra::DVector::from_vec(r.iter().map(|v| -v).collect())).unwrap();
        x.iter_mut().zip(dx.iter()).for_each(|(a, d)| *a += d);
    }
    assert!((x[n] - alpha_fold).abs() < 1e-7, "extended system alpha = {}, continuation {alpha_fold}", x[n]);
    // The stable part before the fold, the unstable part after it.
    let before: Vec<_> = trace.points.iter().take_while(|(a, _, _)| *a < alpha_fold - 0.05).collect();
    assert!(before.len() > 5 && before.iter().all(|(_, _, stable)| *stable));
    // The first point after which alpha decreases: the turn at the fold.
    let turn = (0..trace.points.len() - 1).find(|&i| trace.points[i + 1].0 < trace.points[i].0).expect("the branch turns back");
    let after: Vec<_> = trace.points[turn..].iter().take_while(|(a, _, _)| *a > alpha_fold - 0.05).skip(1).collect();
    let around: Vec<(f64, bool)> =
        trace.points[turn.saturating_sub(2)..(turn + 3).min(trace.points.len())].iter().map(|(a, _, s)| (*a, *s)).collect();
    assert!(!after.is_empty() && after.iter().all(|(_, _, stable)| !*stable), "past the fold {alpha_fold}: {around:?}");
}

#[test]
fn linear_rung_reference_follows_the_inputs_through_the_fold_and_restores_bit_identically() {
    // The alpha sweep of the quasistatic test with the linear rung: its reference snaps with the
    // field (ending on the eta1 < 0 side) and a state saved mid-run continues bit for bit.
    let cfg = SimConfig { reduction: Reduction::Linear, method: Method::Dop853 { rtol: 1e-8, atol: 1e-10 }, ..SimConfig::default() };
    let mut sim = Simulation::new(cfg).unwrap();
    sim.set_loads(1.0, 15.0, 2.6, false).unwrap();
    sim.start_at_equilibrium().unwrap();
    let steps = 400;
    let mut saved = None;
    let mut snapped = false;
    let mut after_save = Vec::new();
    for k in 1..=steps {
        let alpha = 2.6 + 1.4 * k as f64 / steps as f64;
        sim.set_loads(1.0, 15.0, alpha, false).unwrap();
        sim.advance(1.0).unwrap();
        snapped |= matches!(sim.take_quasistatic_note(), Some(magpipe::simulation::QuasistaticNote::Jump { .. }));
        if k == 150 {
            saved = Some(sim.state().clone());
        }
        if k > 150 {
            after_save.extend(sim.state().y.iter().map(|x| x.to_bits()));
        }
    }
    assert!(snapped, "the reference snapped through the fold");
    assert!(sim.tip().unwrap().eta1 < -0.5, "{}", sim.tip().unwrap().eta1);
    let mut again = Simulation::new(cfg).unwrap();
    again.restore(saved.unwrap()).unwrap();
    let mut replay = Vec::new();
    for k in 151..=steps {
        let alpha = 2.6 + 1.4 * k as f64 / steps as f64;
        again.set_loads(1.0, 15.0, alpha, false).unwrap();
        again.advance(1.0).unwrap();
        replay.extend(again.state().y.iter().map(|x| x.to_bits()));
    }
    assert_eq!(replay, after_save);
}

/// An aspirating pipe (v < 0): the branch rule walks v from 0 down to the target, so a Hopf
/// crossing on the way is bracketed from above, and the bracket must not be taken as
/// increasing (the groups of a random pipe of tests/fmu_fuzz_calls.rs at U = -8.3 m/s).
#[test]
fn a_hopf_crossing_at_negative_flow_velocity_is_located() {
    let params = Params { beta: 0.318_642_173_025_231_1, gamma: 4.755_381_849_102_481_5, mu: 5.235_923_346_293_818e-4, ..Params::PAPER };
    let mut m = Model::new(params, Discretisation::for_modes(3), Fidelity::Exact).unwrap();
    let v = -8.309_733_834_450_647;
    let e = m.path_equilibrium(&Loads::steady(v, 0.0, 0.0), &opts(), &mut DynamicSettle::default()).unwrap();
    // Past the crossing the straight pipe is unstable (flutter of the aspirating pipe).
    assert!(!e.stable);
    assert!(e.q.iter().all(|x| x.abs() < 1e-9), "{:?}", e.q);
}

/// The branch search is closed under continuation up to `SEARCH_VERIFIED_P`: over a full turn of
/// alpha in 2-degree steps, every equilibrium that Newton's method continues from the roots found
/// at either neighbouring angle is among the roots found at the angle itself (S = 1..4, P = 15
/// and 20, v = 0 and 2). With the seeds along the first mode up to 3 rad only, 14 stable
/// equilibria were missed at S = 2, P = 20, v = 2 alone. Beyond it the count is an error.
#[test]
fn the_branch_search_finds_every_equilibrium_continued_from_neighbouring_angles() {
    use magpipe::model::branches::SEARCH_VERIFIED_P;
    use magpipe::model::statics::NewtonOptions;
    let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 1e-6);
    let n = 180;
    let mut missed = Vec::new();
    let mut searched = 0;
    for s in 1..=4u32 {
        let mut m = model(s, 3);
        for p in [15.0, SEARCH_VERIFIED_P] {
            for v in [0.0, 2.0] {
                let alphas: Vec<f64> = (0..n).map(|k| 2.0 * PI * k as f64 / n as f64).collect();
                let sets: Vec<Vec<(Vec<f64>, bool)>> = alphas
                    .iter()
                    .map(|&alpha| {
                        let l = Loads::steady(v, p, alpha);
                        let q = m.path_equilibrium(&l, &opts(), &mut DynamicSettle::default()).unwrap().q;
                        m.equilibria(&l, &[q]).unwrap()
                    })
                    .collect();
                searched += n;
                for i in 0..n {
                    let l = Loads::steady(v, p, alphas[i]);
                    for j in [(i + n - 1) % n, (i + 1) % n] {
                        for (r, _) in &sets[j] {
                            if let Ok(sol) = m.newton_static(&l, r, NewtonOptions::default()) {
                                if !sets[i].iter().any(|(f, _)| same(f, &sol.q)) {
                                    missed.push(format!("S = {s}, P = {p}, v = {v}, alpha = {:.4}: {:?}", alphas[i], sol.q));
                                }
                            }
                        }
                    }
                }
                // Every root found is one: |K| <= 1e-10.
                for (set, &alpha) in sets.iter().zip(&alphas) {
                    for (q, _) in set {
                        let k = m.static_residual(q, &Loads::steady(v, p, alpha), None).unwrap();
                        assert!(k.amax() <= 1e-10, "a root with |K| = {:e}", k.amax());
                    }
                }
            }
        }
        let beyond = m.stable_equilibrium_count(&Loads::steady(0.0, 1.01 * SEARCH_VERIFIED_P, 1.0), &[]);
        assert!(matches!(beyond, Err(magpipe::model::branches::BranchError::SearchUnverified { .. })), "{beyond:?}");
    }
    assert!(missed.is_empty(), "{} roots missed over {searched} searches:\n{}", missed.len(), missed.join("\n"));
}
