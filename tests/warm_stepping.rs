//! The integrators stay warm across communication steps (docs/integrators.md, "Warm
//! stepping"): small steps take the same internal steps as large ones and cost about the same;
//! a state saved anywhere inside a warm run continues bit for bit; jumps of the inputs still
//! restart; ramps of the field (P, alpha) and the coil lag behind them follow their closed
//! forms.

use std::f64::consts::FRAC_PI_3;

use magpipe::model::{Discretisation, Loads};
use magpipe::simulation::{Reduction, SimConfig, SimState, Simulation};
use magpipe::solver::{Method, Stats};

/// The limit cycle (scene b): v = 10, P = 10, alpha = pi/3, from the straight pipe at rest.
fn limit_cycle(modes: usize, method: Method) -> Simulation {
    let cfg = SimConfig { disc: Discretisation::for_modes(modes), method, ..SimConfig::default() };
    let mut sim = Simulation::new(cfg).unwrap();
    sim.set_loads(10.0, 10.0, FRAC_PI_3, false).unwrap();
    sim
}

/// The methods at the default tolerance (RK4 with the FMU's default step).
fn methods() -> [Method; 5] {
    let (rtol, atol) = (1e-3, 1e-5);
    [
        Method::Rk4 { step: 0.01 },
        Method::Dopri5 { rtol, atol },
        Method::Dop853 { rtol, atol },
        Method::Radau5 { rtol, atol },
        Method::Auto { rtol, atol },
    ]
}

/// `span` tau in steps of `dtau`: the work, and (tau, y) every `every` steps.
fn run(sim: &mut Simulation, span: f64, dtau: f64, every: usize) -> (Stats, Vec<(f64, Vec<f64>)>) {
    let mut total = Stats::default();
    let mut samples = Vec::new();
    for k in 1..=(span / dtau).round() as usize {
        total += &sim.advance(dtau).unwrap();
        if k % every == 0 {
            samples.push((sim.state().tau, sim.state().y.clone()));
        }
    }
    (total, samples)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

fn bits(y: &[f64]) -> Vec<u64> {
    y.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn small_communication_steps_take_the_same_internal_steps_as_large_ones() {
    // 20 tau of the limit cycle with dtau = 0.001 against dtau = 0.5, sampled every 0.5 tau.
    // The internal steps never depend on where the calls end, so both runs take the same
    // steps (asserted: the same accepted and rejected steps, Jacobians and factorisations) and
    // a sample is the same step's continuous output in both. What differs is the sample time:
    // 500 additions of 0.001 are not 0.5 exactly (|dtau| up to 1e-11 by tau = 20), so a
    // sample may differ by |dtau| |dy/dtau| (the slope of the interpolant, within a few per
    // cent of the right-hand side's: twice that is asserted, plus 1e-13 of rounding), some
    // 1e-10 at most, while an integrator that restarted, or cut its steps at the calls' ends,
    // differs by the tolerance's reach (1e-4 and more at rtol 1e-3).
    for method in methods() {
        let mut coarse = limit_cycle(3, method);
        let mut fine = limit_cycle(3, method);
        let (sc, a) = run(&mut coarse, 20.0, 0.5, 1);
        let (sf, b) = run(&mut fine, 20.0, 0.001, 500);
        assert_eq!(a.len(), b.len());
        let loads = coarse.state().loads;
        let mut worst = 0.0f64;
        for ((ta, ya), (tb, yb)) in a.iter().zip(&b) {
            let dt = (ta - tb).abs();
            assert!(dt < 1e-10, "{method:?}: sample times {ta} and {tb}");
            let n = ya.len() / 2;
            let mut acc = vec![0.0; n];
            coarse.model().acceleration(&ya[..n], &ya[n..], &loads, &mut acc).unwrap();
            let slope = ya[n..].iter().chain(&acc).fold(0.0f64, |m, x| m.max(x.abs()));
            let d = max_diff(ya, yb);
            assert!(
                d <= 2.0 * dt * slope + 1e-13,
                "{method:?}: at tau = {ta} the samples differ by {d:.3e} (|dtau| {dt:.1e}, |y'| {slope:.1})"
            );
            worst = worst.max(d);
        }
        eprintln!("{method:?}: dtau 0.5 vs 0.001 differ by {worst:.2e} at most; steps {} / {}", sc.accepted, sf.accepted);
        // The same steps, but for one more at the very end where the small steps' last target
        // lies past tau = 20 by their accumulated rounding (RK4's steps end within 1e-11 of it).
        let more = |f: u64, c: u64| f >= c && f <= c + 1;
        assert!(more(sf.accepted, sc.accepted) && sf.rejected == sc.rejected, "{method:?}: internal steps {sc:?} vs {sf:?}");
        assert!(more(sf.jacobians, sc.jacobians) && more(sf.factorizations, sc.factorizations), "{method:?}: Newton work {sc:?} vs {sf:?}");
        assert!(sc.accepted > 40, "{method:?}: the steps are shorter than 0.5 tau ({} steps)", sc.accepted);
    }
}

#[test]
fn small_communication_steps_cost_at_most_one_and_a_half_times_large_ones() {
    // Right-hand sides, Jacobians and LU factorisations of the dtau = 0.001 run over those of
    // the dtau = 0.5 run (Stats counts, not times). The extra work is the continuous output:
    // DOP853's three more stages in every step that a call ends inside (all of them at
    // dtau = 0.001, about a third at 0.5); free for DOPRI5, RK4 and Radau.
    let cases: Vec<(usize, Method)> =
        methods().into_iter().map(|m| (3, m)).chain([(10, Method::Auto { rtol: 1e-3, atol: 1e-5 })]).collect();
    for (modes, method) in cases {
        let (sc, _) = run(&mut limit_cycle(modes, method), 20.0, 0.5, usize::MAX);
        let (sf, _) = run(&mut limit_cycle(modes, method), 20.0, 0.001, usize::MAX);
        eprintln!("N = {modes} {method:?}: dtau 0.5 {sc:?}\n  dtau 0.001 {sf:?}");
        let ratio = |a: u64, b: u64| a as f64 / b.max(1) as f64;
        assert!(ratio(sf.rhs_calls, sc.rhs_calls) <= 1.5, "N = {modes} {method:?}: rhs {} vs {}", sf.rhs_calls, sc.rhs_calls);
        assert!(sf.jacobians as f64 <= 1.5 * sc.jacobians as f64, "N = {modes} {method:?}: Jacobians {} vs {}", sf.jacobians, sc.jacobians);
        assert!(
            sf.factorizations as f64 <= 1.5 * sc.factorizations as f64,
            "N = {modes} {method:?}: factorisations {} vs {}",
            sf.factorizations,
            sc.factorizations
        );
        if modes == 10 {
            assert!(sc.jacobians > 0, "auto at N = 10 switches to Radau");
        }
    }
}

/// A run in steps of 0.013 tau, with a save after `at` calls (once through postcard, once a
/// clone); the y bits of every call after the save, and the final state.
fn bits_after_save(
    cfg: SimConfig,
    inputs: &dyn Fn(&mut Simulation, usize),
    at: usize,
    calls: usize,
) -> (Vec<Vec<u64>>, SimState, SimState) {
    let mut sim = Simulation::new(cfg).unwrap();
    let mut saved = None;
    let mut trace = Vec::new();
    for k in 0..calls {
        if k == at {
            saved = Some(sim.state().clone());
        }
        inputs(&mut sim, k);
        sim.advance(0.013).unwrap();
        if k >= at {
            trace.push(bits(&sim.state().y));
        }
    }
    (trace, sim.state().clone(), saved.unwrap())
}

#[test]
fn a_state_saved_inside_a_warm_run_continues_bit_identically() {
    // Saved between two calls while the integrator's last step ends past the communication
    // time (asserted), restored into a new Simulation (a clone of SimState, and a postcard
    // round trip): every later y and the final state, counters included, are the same bits.
    let inputs = |v: f64| {
        move |sim: &mut Simulation, k: usize| {
            if k == 0 {
                sim.set_loads(v, 10.0, FRAC_PI_3, false).unwrap();
            }
            // Ramps of the flow and the field now and then (each changes the right-hand side).
            if k == 60 {
                sim.set_flow_rate(0.2).unwrap();
                sim.set_field_rate(-0.5, 0.05).unwrap();
            }
            if k == 150 {
                sim.set_flow_rate(0.0).unwrap();
            }
        }
    };
    let mut cases: Vec<(String, SimConfig)> = Vec::new();
    for method in methods() {
        cases.push((format!("N = 3 {method:?}"), SimConfig { method, ..SimConfig::default() }));
    }
    let radau = Method::Radau5 { rtol: 1e-5, atol: 1e-7 };
    cases.push((
        "N = 6 radau5 (inertia residual)".into(),
        SimConfig { disc: Discretisation::for_modes(6), method: radau, ..SimConfig::default() },
    ));
    cases.push((
        "N = 10 auto (after the switch)".into(),
        SimConfig { disc: Discretisation::for_modes(10), method: Method::Auto { rtol: 1e-3, atol: 1e-5 }, ..SimConfig::default() },
    ));
    cases.push(("N = 3 dop853, coil lag".into(), SimConfig { coil_time_constant: 0.3, method: methods()[2], ..SimConfig::default() }));
    cases.push(("N = 3 linear rung".into(), SimConfig { reduction: Reduction::Linear, method: methods()[2], ..SimConfig::default() }));
    for (name, cfg) in cases {
        let at = 137;
        let calls = 260;
        // The linear rung below v_cr (its reference equilibrium is then stable).
        let loads = inputs(if cfg.reduction == Reduction::Linear { 3.0 } else { 10.0 });
        let (trace, end, saved) = bits_after_save(cfg, &loads, at, calls);
        let ahead = saved.integrator.step.as_ref().map(|s| s.t - saved.tau);
        if cfg.reduction == Reduction::Full {
            assert!(ahead.is_some_and(|d| d > 0.0), "{name}: the save is inside the last step ({ahead:?})");
        }
        let bytes = postcard::to_stdvec(&saved).unwrap();
        let decoded: SimState = postcard::from_bytes(&bytes).unwrap();
        assert_eq!(decoded, saved, "{name}: postcard round trip");
        for (how, state) in [("clone", saved.clone()), ("postcard", decoded)] {
            let mut again = Simulation::new(cfg).unwrap();
            again.restore(state).unwrap();
            let mut replay = Vec::new();
            for k in at..calls {
                loads(&mut again, k);
                again.advance(0.013).unwrap();
                replay.push(bits(&again.state().y));
            }
            assert_eq!(replay, trace, "{name}, {how}: the restored run differs");
            assert_eq!(again.state(), &end, "{name}, {how}: final state (loads, field, integrator counters)");
        }
        if name.contains("auto (after") {
            assert!(saved.integrator.stiff && saved.integrator.newton.is_some(), "{name}: saved with Radau's memory");
        }
    }
}

/// `span` tau from the state of `sim` with tight tolerance, cold (a reference).
fn reference_from(sim: &Simulation, span: f64) -> Vec<f64> {
    let cfg = SimConfig { method: Method::Dop853 { rtol: 1e-12, atol: 1e-14 }, ..*sim.config() };
    let mut r = Simulation::new(cfg).unwrap();
    let mut state = sim.state().clone();
    state.integrator = Default::default();
    r.restore(state).unwrap();
    r.advance(span).unwrap();
    r.state().y.clone()
}

#[test]
fn a_jump_of_v_or_alpha_restarts_the_integrator_and_v_keeps_its_impulse() {
    // A warm run at rtol 1e-9; between two calls, while its last step ends past the
    // communication time, alpha (then v, with the flow impulse) jumps. The run from there
    // agrees with a cold reference from the same point at rtol 1e-12 to 1e-6; continuing the
    // old step past the jump would be off by the jump's effect over the rest of that step
    // (1e-3 and more here).
    let method = Method::Dop853 { rtol: 1e-9, atol: 1e-11 };
    for jump in ["alpha", "v"] {
        let mut sim = limit_cycle(3, method);
        for _ in 0..777 {
            sim.advance(0.01).unwrap();
        }
        let before = sim.state().clone();
        assert!(before.integrator.step.as_ref().is_some_and(|s| s.t > before.tau), "{jump}: the last step ends ahead");
        let h = before.integrator.h_next;
        let (n, y0) = (sim.modes(), before.y.clone());
        match jump {
            "alpha" => sim.set_loads(10.0, 10.0, FRAC_PI_3 + 0.4, true).unwrap(),
            _ => sim.set_loads(12.5, 10.0, FRAC_PI_3, true).unwrap(),
        }
        let after = sim.state().clone();
        assert!(after.integrator.step.is_none() && after.integrator.newton.is_none(), "{jump}: restarted");
        assert_eq!(after.integrator.h_next, h, "{jump}: the step size is kept as the first guess");
        // The flow impulse M dp = -sqrt(beta) dv g(q) (docs/model.md M26), none for alpha.
        let mut p = y0[n..].to_vec();
        sim.model().apply_flow_jump(&y0[..n], &mut p, if jump == "v" { 2.5 } else { 0.0 }).unwrap();
        assert_eq!(bits(&after.y[n..]), bits(&p), "{jump}: the momentum after the jump");
        if jump == "v" {
            assert!(max_diff(&after.y[n..], &y0[n..]) > 1e-3, "the impulse moves p");
        } else {
            assert_eq!(after.y, y0);
        }
        let reference = reference_from(&sim, 0.05);
        for _ in 0..5 {
            sim.advance(0.01).unwrap();
        }
        let err = max_diff(&sim.state().y, &reference);
        assert!(err < 1e-6, "{jump}: after the jump {err:.3e} from the reference");
    }
}

#[test]
fn a_new_ramp_goes_back_to_the_communication_point() {
    // Ramps of v and alpha that change every 7 calls of 0.01 tau (and end), against the same
    // input sequence at rtol 1e-12: within 1e-6 at every call. An integrator that kept its
    // step computed with the old ramp past the communication point would be off by the
    // change of the force over the rest of that step. The step size and Radau's Jacobian are
    // kept (asserted right after a new rate).
    for method in [Method::Dop853 { rtol: 1e-9, atol: 1e-11 }, Method::Radau5 { rtol: 1e-9, atol: 1e-11 }] {
        let inputs = |sim: &mut Simulation, k: usize| {
            if k % 7 == 3 {
                let r = [0.5, -0.8, 0.0, 1.2][(k / 7) % 4];
                sim.set_flow_rate(r).unwrap();
                sim.set_field_rate(0.0, -0.3 * r).unwrap();
            }
        };
        let mut warm = limit_cycle(3, method);
        let mut reference = limit_cycle(3, Method::Dop853 { rtol: 1e-12, atol: 1e-14 });
        let mut worst = 0.0f64;
        for k in 0..120 {
            let before = warm.state().integrator.clone();
            inputs(&mut warm, k);
            inputs(&mut reference, k);
            let now = &warm.state().integrator;
            if k % 7 == 3 && k > 7 {
                assert!(now.step.is_none(), "{method:?}: gone back to the communication point");
                assert_eq!(now.h_next, before.h_next, "{method:?}: step size kept");
                assert_eq!(now.newton.as_ref().map(|m| &m.jac), before.newton.as_ref().map(|m| &m.jac), "{method:?}: Jacobian kept");
            }
            warm.advance(0.01).unwrap();
            reference.advance(0.01).unwrap();
            assert_eq!(warm.state().loads, reference.state().loads);
            worst = worst.max(max_diff(&warm.state().y, &reference.state().y));
        }
        eprintln!("{method:?}: changing ramps, {worst:.2e} from the reference");
        assert!(worst < 1e-6, "{method:?}: {worst:.3e}");
    }
}

#[test]
fn an_alpha_ramp_over_one_step_ends_at_alpha_plus_rate_times_h() {
    // alpha ramps at r = 0.8 over one step h = 0.5 from pi/3 (a warm run of the limit cycle
    // at rtol 1e-9): alpha ends at pi/3 + r h, and the state agrees with (a) the same ramp in
    // 100 calls of h/100 (the same internal steps up to rounding: 1e-9) and (b) a cold
    // reference at rtol 1e-12 (1e-7); (c) alpha held piecewise constant at its midpoint values
    // converges to the ramp at second order in the piece (error ratio > 3 per halving, from
    // 20 to 80 pieces), the ramp being the limit of held steps.
    let method = Method::Dop853 { rtol: 1e-9, atol: 1e-11 };
    let (r, h) = (0.8, 0.5);
    let mut base = limit_cycle(3, method);
    for _ in 0..30 {
        base.advance(0.1).unwrap();
    }
    let alpha0 = base.state().loads.alpha;
    let mut one = base.clone();
    one.set_field_rate(0.0, r).unwrap();
    let reference = reference_from(&one, h);
    one.advance(h).unwrap();
    let alpha1 = one.state().loads.alpha;
    assert!((alpha1 - (alpha0 + r * h)).abs() <= 4.0 * f64::EPSILON, "alpha {alpha1} after the ramp");
    assert_eq!(one.state().field, (one.state().loads.p, alpha1), "without a coil lag the field is the command");
    let mut many = base.clone();
    many.set_field_rate(0.0, r).unwrap();
    for _ in 0..100 {
        many.advance(h / 100.0).unwrap();
    }
    assert!((many.state().loads.alpha - alpha1).abs() < 1e-14);
    let d_many = max_diff(&many.state().y, &one.state().y);
    let d_ref = max_diff(&one.state().y, &reference);
    eprintln!("alpha ramp: 100 calls {d_many:.2e}, reference {d_ref:.2e}");
    assert!(d_many < 1e-9, "one step vs 100 calls of the ramp: {d_many:.3e}");
    assert!(d_ref < 1e-7, "ramp vs reference: {d_ref:.3e}");
    let held = |pieces: usize| {
        let mut s = base.clone();
        for j in 0..pieces {
            let mid = alpha0 + r * h * (j as f64 + 0.5) / pieces as f64;
            s.set_loads(10.0, 10.0, mid, false).unwrap();
            s.advance(h / pieces as f64).unwrap();
        }
        max_diff(&s.state().y, &one.state().y)
    };
    let e: Vec<f64> = [20, 40, 80].into_iter().map(held).collect();
    eprintln!("held pieces: 20, 40, 80 -> {e:?}");
    assert!(e[1] < e[0] / 3.0 && e[2] < e[1] / 3.0 && e[2] < 1e-3, "held steps do not converge to the ramp: {e:?}");
}

#[test]
fn the_coil_lag_follows_a_ramping_command_in_closed_form() {
    // tau_c x' = c - x with the command c = c0 + rate s, from x0 != c0:
    // x(s) = c0 + rate s - rate tau_c (1 - exp(-s / tau_c)) + (x0 - c0) exp(-s / tau_c).
    // The field after 1 tau in 10 calls (P and alpha ramping) equals it to 1e-12, and so does
    // an RK4 solution of the lag ODE with 10^4 steps (independent of the formula, 1e-10).
    let tau_c = 0.4;
    let cfg = SimConfig { coil_time_constant: tau_c, method: Method::Dop853 { rtol: 1e-8, atol: 1e-10 }, ..SimConfig::default() };
    let mut sim = Simulation::new(cfg).unwrap();
    sim.set_loads(3.0, 6.0, 0.4, false).unwrap();
    sim.advance(0.3).unwrap();
    let (x0, c0) = (sim.state().field, (6.0, 0.4));
    assert!(x0.0 != c0.0 && x0.1 != c0.1, "the field lags its command: {x0:?}");
    let (p_rate, alpha_rate) = (2.0, -0.7);
    sim.set_field_rate(p_rate, alpha_rate).unwrap();
    for _ in 0..10 {
        sim.advance(0.1).unwrap();
    }
    let s = 1.0;
    let closed = |x0: f64, c0: f64, rate: f64| {
        let e = (-s / tau_c).exp();
        c0 + rate * s - rate * tau_c * (1.0 - e) + (x0 - c0) * e
    };
    let rk4 = |x0: f64, c0: f64, rate: f64| {
        let f = |t: f64, x: f64| (c0 + rate * t - x) / tau_c;
        let (steps, mut x) = (10_000, x0);
        let dt = s / steps as f64;
        for i in 0..steps {
            let t = i as f64 * dt;
            let k1 = f(t, x);
            let k2 = f(t + dt / 2.0, x + dt / 2.0 * k1);
            let k3 = f(t + dt / 2.0, x + dt / 2.0 * k2);
            let k4 = f(t + dt, x + dt * k3);
            x += dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
        }
        x
    };
    let field = sim.state().field;
    let expect = (closed(x0.0, c0.0, p_rate), closed(x0.1, c0.1, alpha_rate));
    let numeric = (rk4(x0.0, c0.0, p_rate), rk4(x0.1, c0.1, alpha_rate));
    eprintln!("lagged field {field:?}, closed form {expect:?}, RK4 {numeric:?}");
    assert!((field.0 - expect.0).abs() < 1e-12 && (field.1 - expect.1).abs() < 1e-12, "{field:?} vs {expect:?}");
    assert!((numeric.0 - expect.0).abs() < 1e-10 && (numeric.1 - expect.1).abs() < 1e-10, "{numeric:?} vs {expect:?}");
    // The command itself moved along its ramp.
    let l = sim.state().loads;
    assert!((l.p - (6.0 + p_rate * s)).abs() < 1e-13 && (l.alpha - (0.4 + alpha_rate * s)).abs() < 1e-13, "{l:?}");
}

#[test]
fn the_quasistatic_rung_takes_the_loads_at_the_end_of_the_step() {
    // The field ramps over one step: the quasistatic state is the equilibrium of the loads
    // at the step's end (warm Newton from the previous one), to 1e-10.
    let cfg = SimConfig { reduction: Reduction::Quasistatic, ..SimConfig::default() };
    let mut sim = Simulation::new(cfg).unwrap();
    sim.set_loads(3.0, 8.0, 0.9, false).unwrap();
    sim.advance(0.5).unwrap();
    let q_prev = sim.q().to_vec();
    sim.set_field_rate(1.5, -0.2).unwrap();
    sim.advance(0.4).unwrap();
    let end = Loads::steady(3.0, 8.0 + 1.5 * 0.4, 0.9 - 0.2 * 0.4);
    assert!((sim.state().loads.p - end.p).abs() < 1e-14 && (sim.state().loads.alpha - end.alpha).abs() < 1e-14);
    let eq = sim.model().newton_static(&end, &q_prev, Default::default()).unwrap();
    let d = max_diff(sim.q(), &eq.q);
    assert!(d < 1e-10, "quasistatic state {:?} vs equilibrium {:?}", sim.q(), eq.q);
    assert!(max_diff(sim.q(), &q_prev) > 1e-3, "the equilibrium moved with the field");
}

#[test]
fn rates_are_validated_like_the_flow_rate() {
    let mut sim = Simulation::new(SimConfig::default()).unwrap();
    for bad in [f64::NAN, f64::INFINITY, 2e6] {
        assert!(sim.set_field_rate(bad, 0.0).is_err(), "dP/dtau = {bad}");
        assert!(sim.set_field_rate(0.0, bad).is_err(), "dalpha/dtau = {bad}");
        assert!(sim.set_flow_rate(bad).is_err(), "dv/dtau = {bad}");
    }
    assert_eq!(sim.state().loads, Loads::default(), "a refused rate changes nothing");
    assert!(Loads { p_rate: 1e6, alpha_rate: -1e6, ..Loads::default() }.validate().is_ok());
}

#[test]
fn a_restored_state_with_edited_coordinates_starts_afresh_from_them() {
    // A state whose y no longer matches its integrator's last step (edited after saving) is
    // accepted, its warm data dropped: the run continues from the edited y (within 1e-6 of a
    // cold reference at rtol 1e-12), not from the integrator's own step.
    let method = Method::Dop853 { rtol: 1e-9, atol: 1e-11 };
    let mut sim = limit_cycle(3, method);
    for _ in 0..333 {
        sim.advance(0.01).unwrap();
    }
    let mut edited = sim.state().clone();
    assert!(edited.integrator.step.is_some());
    edited.y[0] += 1e-2;
    let mut again = Simulation::new(*sim.config()).unwrap();
    again.restore(edited.clone()).unwrap();
    assert!(again.state().integrator.step.is_none(), "the warm data is dropped");
    assert_eq!(again.state().integrator.h_next, edited.integrator.h_next, "the step size stays the first guess");
    let reference = reference_from(&again, 0.1);
    for _ in 0..10 {
        again.advance(0.01).unwrap();
    }
    let err = max_diff(&again.state().y, &reference);
    assert!(err < 1e-6, "from the edited state: {err:.3e}");
    // The unedited state keeps its warm data.
    let mut same = Simulation::new(*sim.config()).unwrap();
    same.restore(sim.state().clone()).unwrap();
    assert_eq!(same.state(), sim.state());
}
