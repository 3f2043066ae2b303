//! model = auto: the cheapest rung within model_tolerance at each step. Against the
//! exact model at a tight tolerance: the mixed scene of the benchmark (examples/mixed_scene.rs)
//! within the tolerance up to the flutter onset and in the limit cycle's range after it, a
//! snap-through of a fold in alpha within the tolerance; no quasistatic rung above v_cr or near
//! the fold; the first-order lag the criterion predicts against the measured one; hand-overs
//! without jumps; bit-identical restore inside an auto run; bad tolerances refused.

use std::f64::consts::PI;

use magpipe::model::branches::{Parameter, PathOptions};
use magpipe::model::{Loads, Params};
use magpipe::simulation::{DynamicSettle, Reduction, SimConfig, Simulation, DEFAULT_MODEL_TOLERANCE};
use magpipe::solver::Method;

const DTAU: f64 = 0.1;
const ALPHA_END: f64 = 2.0 * PI / 3.0;

fn s1() -> SimConfig {
    SimConfig { params: Params { segments: 1, ..Params::PAPER }, ..SimConfig::default() }
}

/// The exact model at rtol 1e-10 (the reference).
fn reference() -> SimConfig {
    SimConfig { method: Method::Dop853 { rtol: 1e-10, atol: 1e-12 }, ..s1() }
}

/// model = auto with the FMU's default integrator tolerance for its exact rung.
fn auto() -> SimConfig {
    SimConfig { reduction: Reduction::Auto, method: Method::Auto { rtol: 1e-6, atol: 1e-8 }, ..s1() }
}

/// The inputs (v, P, alpha) of the mixed scene at tau and their rates: 300 tau of the field
/// sweep at v = 3, v ramped 3 -> 10 over 50 tau, 50 tau at v = 10.
fn mixed_inputs(tau: f64) -> ([f64; 3], [f64; 3]) {
    if tau < 300.0 - 1e-9 {
        ([3.0, 10.0 * tau / 300.0, ALPHA_END * tau / 300.0], [0.0, 10.0 / 300.0, ALPHA_END / 300.0])
    } else if tau < 350.0 - 1e-9 {
        ([3.0 + 0.14 * (tau - 300.0), 10.0, ALPHA_END], [0.14, 0.0, 0.0])
    } else {
        ([10.0, 10.0, ALPHA_END], [0.0; 3])
    }
}

/// One step of the mixed scene from step k: the inputs held over the step (a zero-order
/// hold) or ramping inside it.
fn mixed_step(s: &mut Simulation, k: usize, ramps: bool) {
    let tau = k as f64 * DTAU;
    let (u, rate) = mixed_inputs(tau);
    if ramps {
        s.set_flow_rate(rate[0]).unwrap();
        s.set_field_rate(rate[1], rate[2]).unwrap();
        if [0.0, 300.0, 350.0].iter().any(|t| (tau - t).abs() < 1e-9) {
            s.set_loads(u[0], u[1], u[2], true).unwrap();
        }
    } else {
        s.set_loads(u[0], u[1], u[2], true).unwrap();
    }
    s.advance(DTAU).unwrap();
}

/// eta1 after each of the 4000 steps of the mixed scene, and the rung of each step.
fn mixed_scene(cfg: SimConfig, ramps: bool) -> (Vec<f64>, Vec<Reduction>, Vec<f64>) {
    let mut s = Simulation::new(cfg).unwrap();
    s.set_loads(3.0, 0.0, 0.0, false).unwrap();
    s.start_at_equilibrium().unwrap();
    let (mut eta, mut rung, mut v) = (vec![], vec![], vec![]);
    for k in 0..4000 {
        v.push(mixed_inputs(k as f64 * DTAU).0[0]);
        mixed_step(&mut s, k, ramps);
        eta.push(s.tip().unwrap().eta1);
        rung.push(s.active_rung());
    }
    (eta, rung, v)
}

/// The range of a sampled oscillation, each extreme refined by a parabola through it and its
/// neighbours.
fn range(x: &[f64]) -> f64 {
    let peak = |x: &[f64], s: f64| {
        (1..x.len() - 1)
            .filter(|&i| s * x[i] >= s * x[i - 1] && s * x[i] >= s * x[i + 1])
            .map(|i| {
                let (a, b, c) = (s * x[i - 1], s * x[i], s * x[i + 1]);
                let d = a - 2.0 * b + c;
                if d < 0.0 {
                    b - (a - c).powi(2) / (8.0 * d)
                } else {
                    b
                }
            })
            .fold(f64::MIN, f64::max)
    };
    peak(x, 1.0) + peak(x, -1.0)
}

/// v_cr at the end of the sweep's field (P = 10, alpha = 2 pi / 3).
fn v_cr() -> f64 {
    let mut probe = Simulation::new(s1()).unwrap();
    probe.set_loads(3.0, 10.0, ALPHA_END, false).unwrap();
    probe.analysis().unwrap().critical_velocity
}

/// The mixed scene, held inputs and ramps: auto within model_tolerance (1e-3) of the exact
/// model pointwise up to the flutter onset (v = v_cr at tau = 318.5) and in the range of the
/// limit cycle over tau 375..400 (relative to it); the sweep runs on the quasistatic rung
/// (>= 95 % of its steps) and no quasistatic step has v >= v_cr.
#[test]
fn auto_follows_the_mixed_scene_within_its_tolerance() {
    let tol = DEFAULT_MODEL_TOLERANCE;
    let v_cr = v_cr();
    let onset = 300.0 + (v_cr - 3.0) / 0.14;
    let n_onset = (onset / DTAU) as usize;
    for ramps in [false, true] {
        let (exact, _, _) = mixed_scene(reference(), ramps);
        let (eta, rung, v) = mixed_scene(auto(), ramps);
        let err = eta[..n_onset].iter().zip(&exact).fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
        assert!(err <= tol, "ramps {ramps}: max |d eta1| to the onset {err:.3e}");
        let (r_auto, r_exact) = (range(&eta[3750..]), range(&exact[3750..]));
        assert!(r_exact > 1.0, "the limit cycle: range {r_exact}");
        assert!((r_auto - r_exact).abs() <= tol * r_exact, "ramps {ramps}: ranges {r_auto} and {r_exact}");
        let sweep_quasistatic = rung[..3000].iter().filter(|r| **r == Reduction::Quasistatic).count();
        eprintln!("mixed scene, ramps {ramps}: error to the onset {err:.2e}, range {r_auto:.5} / {r_exact:.5}, quasistatic sweep steps {sweep_quasistatic}");
        assert!(sweep_quasistatic >= 2850, "ramps {ramps}: {sweep_quasistatic} quasistatic steps of 3000 in the sweep");
        // The load of step k is v[k] at its start and v[k + 1] at its end.
        for k in 0..3999 {
            assert!(rung[k] != Reduction::Quasistatic || v[k + 1] < v_cr, "quasistatic at v = {} >= v_cr = {v_cr}", v[k + 1]);
        }
    }
}

/// The first-order lag `-A^-2 B u'` the criterion predicts (`Estimates::lag`) is what the
/// plain quasistatic rung misses: on the field sweep (ramps, tau 50..300) the measured tip
/// error of a pinned plain quasistatic rung against the exact model is 0.99..1.01 of it.
#[test]
fn the_predicted_lag_is_the_plain_quasistatic_error() {
    let mut exact = Simulation::new(reference()).unwrap();
    let mut plain = Simulation::new(auto()).unwrap();
    plain.pin_rung(Some(Reduction::Quasistatic)).unwrap();
    for s in [&mut exact, &mut plain] {
        s.set_loads(3.0, 0.0, 0.0, false).unwrap();
        s.start_at_equilibrium().unwrap();
    }
    let mut ratios = vec![];
    for k in 0..3000 {
        for s in [&mut exact, &mut plain] {
            if k == 0 {
                mixed_step(s, 0, true);
            } else {
                s.advance(DTAU).unwrap();
            }
        }
        if k >= 500 && k % 100 == 0 {
            let lag = plain.auto_estimates(DTAU).unwrap().unwrap().lag;
            exact.advance(DTAU).unwrap();
            plain.advance(DTAU).unwrap();
            let (a, b) = (exact.tip().unwrap(), plain.tip().unwrap());
            ratios.push(((a.eta1 - b.eta1).hypot(a.zeta1 - b.zeta1) / lag, lag));
        }
    }
    eprintln!("measured / predicted lag: {:?}", ratios.iter().map(|(r, _)| format!("{r:.3}")).collect::<Vec<_>>());
    assert!(ratios.iter().all(|&(r, lag)| (0.99..=1.01).contains(&r) && lag > 5e-5), "{ratios:?}");
}

/// S = 1, v = 1, P = 15: alpha swept 2.6 -> 4 over 400 tau (ramps, and held over steps of
/// 1 tau) through the fold of the branch with eta1 > 0 at alpha_f = 3.8505 (continuation), then
/// held 200 tau. Auto is within model_tolerance of the exact model all along, snaps with it,
/// runs quasistatic most of the time (>= 90 % of the steps) but never within 0.02 of alpha_f
/// before the snap, and never on the unstable side.
#[test]
fn auto_snaps_through_a_fold_with_the_exact_model() {
    let (v, p) = (1.0, 15.0);
    let mut m = magpipe::model::Model::new(
        Params { segments: 1, ..Params::PAPER },
        magpipe::model::Discretisation::for_modes(3),
        magpipe::model::Fidelity::Exact,
    )
    .unwrap();
    let start = Loads::steady(v, p, 2.6);
    let q0 = m.path_equilibrium(&start, &PathOptions::default(), &mut DynamicSettle::default()).unwrap().q;
    let trace = m.trace_branch(Parameter::FieldAngle, &start, &q0, 1.0, (2.0, 4.5), 0.05, 400).unwrap();
    let alpha_fold = trace.folds.iter().map(|f| f.0).find(|a| *a > PI).expect("the fold past pi");
    for (dtau, ramps) in [(0.5, true), (1.0, false)] {
        let mut exact = Simulation::new(SimConfig { method: Method::Dop853 { rtol: 1e-9, atol: 1e-11 }, ..s1() }).unwrap();
        let mut au = Simulation::new(auto()).unwrap();
        for s in [&mut exact, &mut au] {
            s.set_loads(v, p, 2.6, false).unwrap();
            s.start_at_equilibrium().unwrap();
        }
        let steps = (400.0 / dtau) as usize;
        let rate = 1.4 / 400.0;
        let (mut err, mut quasistatic, mut total) = (0.0f64, 0, 0);
        for k in 0..steps + (200.0 / dtau) as usize {
            let alpha = if k < steps { 2.6 + rate * k as f64 * dtau } else { 4.0 };
            for s in [&mut exact, &mut au] {
                if ramps && k < steps {
                    s.set_field_rate(0.0, rate).unwrap();
                } else {
                    s.set_field_rate(0.0, 0.0).unwrap();
                    s.set_loads(v, p, alpha, false).unwrap();
                }
                s.advance(dtau).unwrap();
            }
            err = err.max((exact.tip().unwrap().eta1 - au.tip().unwrap().eta1).abs());
            let end_alpha = au.state().loads.alpha;
            if au.active_rung() == Reduction::Quasistatic {
                quasistatic += 1;
                if au.tip().unwrap().eta1 > 0.0 {
                    assert!(
                        end_alpha < alpha_fold - 0.02,
                        "dtau {dtau}: quasistatic at alpha = {end_alpha}, {} before the fold",
                        alpha_fold - end_alpha
                    );
                }
            }
            total += 1;
        }
        eprintln!("snap-through, dtau {dtau}, ramps {ramps}: error {err:.2e}, {quasistatic} quasistatic steps of {total}, fold at alpha {alpha_fold:.5}");
        assert!(err <= DEFAULT_MODEL_TOLERANCE, "dtau {dtau}: max |d eta1| {err:.3e}");
        assert!(au.tip().unwrap().eta1 < -0.5, "snapped: eta1 = {}", au.tip().unwrap().eta1);
        assert!(quasistatic * 10 >= 9 * total, "dtau {dtau}: {quasistatic} quasistatic steps of {total}");
    }
}

/// Above v_cr auto runs the exact model: from the straight pipe at v = 8 > v_cr = 6.375 (P = 0)
/// with a perturbation, the flutter of auto is the exact model's, step for step (same rung,
/// same integrator), and no step is reduced.
#[test]
fn above_v_cr_auto_is_the_exact_model() {
    let exact_cfg = SimConfig { method: Method::Auto { rtol: 1e-6, atol: 1e-8 }, ..s1() };
    let mut exact = Simulation::new(exact_cfg).unwrap();
    let mut au = Simulation::new(auto()).unwrap();
    for s in [&mut exact, &mut au] {
        s.set_loads(8.0, 0.0, 0.0, false).unwrap();
        s.set_coordinates(&[1e-3, 0.0, 0.0], &[0.0; 3]).unwrap();
    }
    for _ in 0..600 {
        exact.advance(DTAU).unwrap();
        au.advance(DTAU).unwrap();
        assert_eq!(au.active_rung(), Reduction::Full);
    }
    assert!(exact.tip().unwrap().eta1.abs() > 1e-2, "flutter grew: eta1 = {}", exact.tip().unwrap().eta1);
    assert_eq!(au.q(), exact.q());
}

/// Hand-overs without jumps: at every switch of the mixed scene (held inputs) the state's
/// position and velocity across the switch step move as the exact model's do, within the
/// tolerance (tip); before it the velocities agree within 2 % of the exact one's largest
/// component (+ 1e-4).
#[test]
fn hand_overs_move_as_the_exact_model() {
    let mut exact = Simulation::new(reference()).unwrap();
    let mut au = Simulation::new(auto()).unwrap();
    for s in [&mut exact, &mut au] {
        s.set_loads(3.0, 0.0, 0.0, false).unwrap();
        s.start_at_equilibrium().unwrap();
    }
    let mut switches = 0;
    for k in 0..3185 {
        let before = au.active_rung();
        let (pa, pe) = (au.p().to_vec(), exact.p().to_vec());
        let (ta, te) = (au.tip().unwrap(), exact.tip().unwrap());
        mixed_step(&mut exact, k, false);
        mixed_step(&mut au, k, false);
        if au.active_rung() != before {
            switches += 1;
            let (ta2, te2) = (au.tip().unwrap(), exact.tip().unwrap());
            let moved = ((ta2.eta1 - ta.eta1) - (te2.eta1 - te.eta1)).abs();
            assert!(moved <= DEFAULT_MODEL_TOLERANCE, "step {k}: {before:?} -> {:?}: eta1 moved {moved:.3e} apart", au.active_rung());
            let dp = pa.iter().zip(&pe).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            let scale = pe.iter().fold(0.0f64, |m, x| m.max(x.abs()));
            assert!(dp <= 2e-2 * scale + 1e-4, "step {k}: velocities {pa:?} and {pe:?} before the switch");
        }
    }
    assert!(switches >= 3, "{switches} switches");
}

/// A state saved inside an auto run (on the quasistatic rung, after switches) continues bit
/// for bit in another simulation, switches and all.
#[test]
fn auto_restores_bit_identically() {
    let mut s = Simulation::new(auto()).unwrap();
    s.set_loads(3.0, 0.0, 0.0, false).unwrap();
    s.start_at_equilibrium().unwrap();
    let mut saved = None;
    let mut tail = vec![];
    for k in 0..3200 {
        if k == 3010 {
            saved = Some(s.state().clone());
            assert_ne!(s.state().auto.switches, 0);
        }
        mixed_step(&mut s, k, false);
        if k >= 3010 {
            tail.push((s.state().y.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), s.active_rung()));
        }
    }
    let mut again = Simulation::new(auto()).unwrap();
    again.restore(saved.unwrap()).unwrap();
    for (i, k) in (3010..3200).enumerate() {
        mixed_step(&mut again, k, false);
        assert_eq!(again.state().y.iter().map(|x| x.to_bits()).collect::<Vec<_>>(), tail[i].0, "step {k}");
        assert_eq!(again.active_rung(), tail[i].1);
    }
    assert_eq!(again.state(), s.state());
}

#[test]
fn bad_model_tolerances_are_refused() {
    for tol in [0.0, -1e-3, f64::NAN, f64::INFINITY, 0.2] {
        assert!(Simulation::new(SimConfig { model_tolerance: tol, ..auto() }).is_err(), "{tol}");
    }
    let mut s = Simulation::new(s1()).unwrap();
    assert!(s.pin_rung(Some(Reduction::Quasistatic)).is_err(), "pinning needs model = auto");
    let mut a = Simulation::new(auto()).unwrap();
    assert!(a.pin_rung(Some(Reduction::Auto)).is_err());
}
