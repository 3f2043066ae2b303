//! The tip tracker (src/controller/) closed around the exact nonlinear pipe (the library's
//! `Simulation`, S = 1), designed from the model's own linearisation at v = 4, Ba = 40 mT,
//! alpha = 0.8 rad with examples/control_tracking.py's weights at h = 0.01 s: the tip reaches
//! each set point, rejects a step of the flow, and an unreachable set point holds the command at
//! its limit without winding the integral up. (The gains against the Python design:
//! tests/python/test_controller_design.py.)

use magpipe::controller::design::{TipTrackerDesign, Weights};
use magpipe::controller::law::{Limits, TipTracker};
use magpipe::fmu::variables::start::{P_PER_BA, T0};
use magpipe::model::branches::PathOptions;
use magpipe::model::{Discretisation, Fidelity, Loads, Model, Params};
use magpipe::simulation::{DynamicSettle, SimConfig, Simulation};

const H: f64 = 0.01;
const OP: (f64, f64, f64) = (4.0, 0.04, 0.8);
const LIMITS: Limits = Limits { lower: [0.0, -std::f64::consts::FRAC_PI_2], upper: [0.08, std::f64::consts::FRAC_PI_2] };

fn tracker() -> TipTracker {
    let (v, ba, alpha) = OP;
    let mut model = Model::new(Params::PAPER, Discretisation::for_modes(3), Fidelity::Exact).unwrap();
    let loads = Loads::steady(v, P_PER_BA * ba, alpha);
    let eq = model.path_equilibrium(&loads, &PathOptions::default(), &mut DynamicSettle::default()).unwrap();
    assert!(eq.stable);
    let ss = model.state_space(&eq.q, &loads).unwrap().in_seconds(T0, [1.0, P_PER_BA, 1.0], [1.0, 1.0, 1.0]);
    let design = TipTrackerDesign::new(&ss, [ba, alpha], H, 0.0, &Weights::DEFAULT).unwrap();
    assert!(design.closed_loop_radius < 1.0 && design.estimator_radius < 1.0);
    TipTracker::new(design, LIMITS)
}

/// One sample of a closed-loop run: the time, eta1, the command and the tracker's integral.
type Sample = (f64, f64, [f64; 2], f64);

/// Every sample of `t_end` seconds under `reference(t)` and the flow `flow(t)`, from rest at the
/// operating point's equilibrium.
fn closed_loop(ctrl: &mut TipTracker, t_end: f64, reference: impl Fn(f64) -> f64, flow: impl Fn(f64) -> f64) -> Vec<Sample> {
    let (v, ba, alpha) = OP;
    let mut sim = Simulation::new(SimConfig::default()).unwrap();
    sim.set_loads(v, P_PER_BA * ba, alpha, false).unwrap();
    assert!(sim.start_at_equilibrium().unwrap());
    let mut rows = Vec::new();
    for k in 0..(t_end / H).round() as usize {
        let t = k as f64 * H;
        let tip = sim.tip().unwrap();
        let u = ctrl.update([tip.zeta1, tip.eta1, tip.theta1], reference(t));
        sim.set_loads(flow(t), P_PER_BA * u[0], u[1], true).unwrap();
        sim.advance(H / T0).unwrap();
        rows.push((t, tip.eta1, u, ctrl.z));
    }
    rows
}

/// The first time after `t0` from which |eta1 - target| stays within `band` up to `t1`.
fn settling(rows: &[Sample], t0: f64, t1: f64, target: f64, band: f64) -> Option<f64> {
    let seg: Vec<_> = rows.iter().filter(|r| r.0 >= t0 && r.0 < t1).collect();
    let last_out = seg.iter().rposition(|r| (r.1 - target).abs() > band);
    match last_out {
        None => Some(0.0),
        Some(i) if i + 1 < seg.len() => Some(seg[i + 1].0 - t0),
        Some(_) => None,
    }
}

#[test]
fn the_tip_tracks_its_set_points_and_rejects_a_step_of_the_flow() {
    let mut ctrl = tracker();
    let reference = |t: f64| if t < 6.0 { 0.15 } else { 0.30 };
    let flow = |t: f64| if t < 12.0 { 4.0 } else { 4.5 };
    let rows = closed_loop(&mut ctrl, 18.0, reference, flow);
    // Each set point within +-0.005 in at most 2.5 s (the Python loop: 1.2-1.4 s).
    for (t0, t1, target) in [(0.0, 6.0, 0.15), (6.0, 12.0, 0.30)] {
        let ts = settling(&rows, t0, t1, target, 0.005).expect("settles");
        eprintln!("eta1 -> {target}: settles in {ts} s");
        assert!(ts <= 2.5, "eta1 -> {target}: settles in {ts} s");
    }
    // The flow step 4 -> 4.5 moves the tip by less than 0.02 and it is back within 1.5 s.
    let peak = rows.iter().filter(|r| r.0 >= 12.0).map(|r| (r.1 - 0.30).abs()).fold(0.0, f64::max);
    let back = settling(&rows, 12.0, 18.0, 0.30, 0.005).expect("recovers");
    eprintln!("flow step: peak {peak}, back within 0.005 after {back} s");
    assert!(peak < 0.02 && back <= 1.5, "peak {peak}, back within 0.005 after {back} s");
    assert!(rows.iter().all(|r| (0..2).all(|j| (LIMITS.lower[j]..=LIMITS.upper[j]).contains(&r.2[j]))));
}

#[test]
fn an_unreachable_set_point_holds_the_command_at_its_limit_and_the_integral_does_not_wind_up() {
    let mut ctrl = tracker();
    // eta1 = 1.2 is beyond any tip (|eta1| <= 1): for 4 s, then back to 0.15.
    let reference = |t: f64| if (1.0..5.0).contains(&t) { 1.2 } else { 0.15 };
    let rows = closed_loop(&mut ctrl, 10.0, reference, |_| OP.0);
    // Held at a limit for most of the unreachable phase.
    let held = rows
        .iter()
        .filter(|r| (2.0..5.0).contains(&r.0))
        .filter(|r| (0..2).any(|j| r.2[j] == LIMITS.lower[j] || r.2[j] == LIMITS.upper[j]))
        .count();
    assert!(held >= 290, "{held} of 300 samples at a limit");
    // Without anti-windup the integral would grow by about h (1.2 - eta1) a sample (over 2 in
    // 4 s); with it, it moves only while the commands are free.
    let grown = (rows[499].3 - rows[100].3).abs();
    eprintln!("held {held} of 300 samples; the integral moved by {grown}");
    assert!(grown < 0.2, "the integral moved by {grown} while the command was held");
    // Back to 0.15 within 2.5 s of the set point's return.
    let ts = settling(&rows, 5.0, 10.0, 0.15, 0.005).expect("recovers");
    eprintln!("recovers in {ts} s");
    assert!(ts <= 2.5, "recovers in {ts} s");
}

/// Flutter suppression: above the open-loop v_cr = 7.36 of the same field the equilibrium is
/// unstable (the loop open, a kick of 0.05 rad in q1 grows into flutter); the tracker designed at
/// that unstable equilibrium, its tip as the set point, brings the pipe back to it, at 15 % and
/// 30 % above v_cr (`cargo run --release --example flutter_suppression_margin`: up to 1.30 v_cr
/// with this kick, 1.5 v_cr with 1e-3).
#[test]
fn the_tracker_holds_the_unstable_equilibrium_30_percent_above_the_open_loop_critical_velocity() {
    let (ba, alpha) = (OP.1, OP.2);
    let p = P_PER_BA * ba;
    let v_cr = magpipe::analysis::OutputAnalysis::new(&SimConfig::default())
        .unwrap()
        .critical(&Loads::steady(0.0, p, alpha))
        .unwrap()
        .critical_velocity;
    assert!((v_cr - 7.36).abs() < 0.01, "v_cr = {v_cr}");
    for f in [1.15, 1.30] {
        let v = f * v_cr;
        let mut model = Model::new(Params::PAPER, Discretisation::for_modes(3), Fidelity::Exact).unwrap();
        let loads = Loads::steady(v, p, alpha);
        let eq = model.path_equilibrium(&loads, &PathOptions::default(), &mut DynamicSettle::default()).unwrap();
        assert!(!eq.stable, "unstable above v_cr");
        let ss = model.state_space(&eq.q, &loads).unwrap().in_seconds(T0, [1.0, P_PER_BA, 1.0], [1.0, 1.0, 1.0]);
        let target = ss.y_s[1];
        let mut ctrl = TipTracker::new(TipTrackerDesign::new(&ss, [ba, alpha], H, 0.0, &Weights::DEFAULT).unwrap(), LIMITS);
        let mut closed = Simulation::new(SimConfig::default()).unwrap();
        closed.set_loads(v, p, alpha, false).unwrap();
        closed.start_at_equilibrium().unwrap();
        let mut q = closed.q().to_vec();
        q[0] += 0.05;
        closed.set_coordinates(&q, &vec![0.0; q.len()]).unwrap();
        let mut open = closed.clone();
        let mut open_peak: f64 = 0.0;
        for _ in 0..1000 {
            let tip = closed.tip().unwrap();
            let u = ctrl.update([tip.zeta1, tip.eta1, tip.theta1], target);
            closed.set_loads(v, P_PER_BA * u[0], u[1], true).unwrap();
            closed.advance(H / T0).unwrap();
            open.advance(H / T0).unwrap();
            open_peak = open_peak.max((open.tip().unwrap().eta1 - target).abs());
        }
        let closed_dev = (closed.tip().unwrap().eta1 - target).abs();
        assert!(open_peak > 0.1, "{f} v_cr: the open loop flutters (peak {open_peak})");
        assert!(closed_dev < 1e-6, "{f} v_cr: the closed loop is {closed_dev} from the equilibrium after 10 s");
    }
}
