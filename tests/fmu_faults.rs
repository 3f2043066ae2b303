//! Fault injection through the C API: an integrator that diverges, Newton solves that
//! do not converge, a step size that underflows, the work limit of one fmi2DoStep, and all of
//! them with a NULL logger and NULL callbacks. Each fault must give a defined status and a
//! message, leave finite outputs, and after fmi2Error (or fmi2Discard) the instance refuses
//! fmi2DoStep until fmi2Reset, which gives back an instance that runs like a fresh one.
//! docs/hardening.md ("Faults") has the table of these cases.

mod fmu_common;

use fmu_common::*;
use magpipe::fmi2::ffi::*;
use magpipe::fmi2::fmi2GetInteger;
use magpipe::fmu::variables::{start, vr};
use magpipe::model::Discretisation;
use magpipe::simulation::{SimConfig, SimError, Simulation, WorkLimit, AUTO_WORK};

/// Loads at which the static equilibrium branch from the straight pipe folds (found by a scan
/// over S, P, alpha, v): S = 3 segments, P = 100, alpha = 2.5, v = 30. Continuation stalls at
/// 0.86 of the way and Newton's method cannot converge beyond.
const FOLD_S: i32 = 3;
fn fold_inputs() -> [f64; 3] {
    [30.0, 100.0 / start::P_PER_BA, 2.5]
}

/// How an instance is created: with a recording logger, with callbacks whose logger is NULL,
/// or with NULL callbacks altogether.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Callbacks {
    Logged,
    NullLogger,
    NullFunctions,
}

fn instance(kind: Callbacks) -> Fmu {
    match kind {
        Callbacks::Logged => Fmu::logged("faults"),
        Callbacks::NullLogger => Fmu::with_callbacks("faults", Some(&null_callbacks()), None),
        Callbacks::NullFunctions => Fmu::new("faults"),
    }
}

/// One fault: set up (parameters, inputs), initialise, then the calls that fail. Returns the
/// statuses of every call made after the setup.
struct Fault {
    name: &'static str,
    run: fn(&mut Fmu) -> Vec<fmi2Status>,
    /// The statuses expected.
    statuses: &'static [fmi2Status],
    /// Words the logged message must contain.
    words: &'static [&'static str],
}

fn setup_ok(f: &mut Fmu, ints: &[(u32, i32)], reals: &[(u32, f64)]) {
    for &(r, x) in ints {
        assert_eq!(f.set_integer(&[r], &[x]), OK, "fmi2SetInteger({r})");
    }
    // (inputs outside the validated ranges, as the fold inputs are, are set with fmi2OK: the
    // warning comes where they are used, at initialisation or the next step)
    for &(r, x) in reals {
        assert_eq!(f.set_real(&[r], &[x]), OK, "fmi2SetReal({r})");
    }
}

/// setup + enter + exit where the start inputs lie outside the validated ranges (v = 100):
/// fmi2ExitInitializationMode warns.
fn init_outside_validated_ranges(f: &mut Fmu) {
    assert_eq!((f.setup(), f.enter_init(), f.exit_init()), (OK, OK, WARNING));
}

/// Steps of `h` until one does not return fmi2OK (at most `n`); the statuses of the last step
/// and of the refused step after it.
fn step_until_failure(f: &mut Fmu, h: f64, n: usize) -> Vec<fmi2Status> {
    for _ in 0..n {
        let s = f.step(h);
        if s != OK {
            return vec![s, f.step(h)];
        }
    }
    vec![OK]
}

fn faults() -> Vec<Fault> {
    vec![
        Fault {
            name: "diverging: DOPRI5 at tolerance 1, v = 100, q1 = 10",
            run: |f| {
                setup_ok(f, &[(vr::SOLVER, 2)], &[(vr::TOLERANCE, 1.0), (vr::V, 100.0), (vr::INITIAL_PERTURBATION, 10.0)]);
                init_outside_validated_ranges(f);
                step_until_failure(f, 1.0, 10)
            },
            statuses: &[DISCARD, ERROR],
            words: &["fmi2DoStep", "step size underflow", "the FMU stays at t = 0 s and asks to terminate"],
        },
        Fault {
            name: "diverging: RK4 past its stability limit (step 0.05 at v = 100)",
            run: |f| {
                setup_ok(f, &[(vr::SOLVER, 1)], &[(vr::RK4_STEP, 0.05), (vr::V, 100.0), (vr::INITIAL_PERTURBATION, 0.01)]);
                init_outside_validated_ranges(f);
                step_until_failure(f, 1.0, 10)
            },
            statuses: &[DISCARD, ERROR],
            words: &["past the stability limit", "use a step below"],
        },
        Fault {
            name: "diverging: cubic model far outside its range (q1 = 10, v = 100)",
            run: |f| {
                setup_ok(f, &[(vr::MODEL, 1)], &[(vr::V, 100.0), (vr::INITIAL_PERTURBATION, 10.0)]);
                init_outside_validated_ranges(f);
                step_until_failure(f, 0.1, 10)
            },
            statuses: &[DISCARD, ERROR],
            words: &["mass matrix is not positive definite"],
        },
        Fault {
            name: "statics: the cubic model's equilibrium at initialisation (initial_state = 1) where its mass matrix fails",
            run: |f| {
                let [v, ba, alpha] = fold_inputs();
                setup_ok(f, &[(vr::S, FOLD_S), (vr::MODEL, 1), (vr::INITIAL_STATE, 1)], &[(vr::V, v), (vr::BA, ba), (vr::ALPHA, alpha)]);
                vec![f.setup(), f.enter_init(), f.exit_init(), f.step(0.01)]
            },
            statuses: &[OK, OK, ERROR, ERROR],
            words: &["fmi2ExitInitializationMode: initialisation failed", "mass matrix is not positive definite"],
        },
        Fault {
            name: "statics: initial_state = 1 past v_cr, where no stable equilibrium is left (the README's scene)",
            run: |f| {
                let (v, ba, alpha) = (10.0, 10.0 / start::P_PER_BA, std::f64::consts::FRAC_PI_3);
                setup_ok(f, &[(vr::INITIAL_STATE, 1)], &[(vr::V, v), (vr::BA, ba), (vr::ALPHA, alpha)]);
                // A scene asked for, not a fault: fmi2OK, and the start is said in logSolver.
                assert_eq!(f.set_debug_logging(true, &["logSolver"]), OK);
                vec![f.setup(), f.enter_init(), f.exit_init(), f.step(0.01)]
            },
            statuses: &[OK, OK, OK, OK],
            words: &["initial_state = 1: no stable static equilibrium is left at v = 10", "starts at rest in the unstable one"],
        },
        Fault {
            name: "statics: initial_state = 1 at the fold inputs, outside the validated ranges",
            run: |f| {
                let [v, ba, alpha] = fold_inputs();
                setup_ok(f, &[(vr::S, FOLD_S), (vr::INITIAL_STATE, 1)], &[(vr::V, v), (vr::BA, ba), (vr::ALPHA, alpha)]);
                vec![f.setup(), f.enter_init(), f.exit_init(), f.step(0.01)]
            },
            statuses: &[OK, OK, WARNING, OK],
            words: &["v = 30 is outside the validated range [0, 20]"],
        },
        Fault {
            name: "statics: quasistatic rung (model = 3), inputs jump past v_cr",
            run: |f| {
                setup_ok(f, &[(vr::S, FOLD_S), (vr::MODEL, 3)], &[]);
                f.init();
                let ok = f.step(0.01);
                let [v, ba, alpha] = fold_inputs();
                vec![ok, f.set_real(&[vr::V, vr::BA, vr::ALPHA], &[v, ba, alpha]), f.step(0.01), f.step(0.01)]
            },
            statuses: &[OK, OK, WARNING, OK],
            words: &[
                "outside the validated range [0, 20]",
                "no stable static equilibrium at v = 30",
                "the quasistatic model (model = 3) is not valid here",
            ],
        },
        Fault {
            name: "statics: linear rung (model = 2) about an unstable equilibrium",
            run: |f| {
                setup_ok(f, &[(vr::S, FOLD_S), (vr::MODEL, 2)], &[]);
                f.init();
                let [v, ba, alpha] = fold_inputs();
                vec![f.set_real(&[vr::V, vr::BA, vr::ALPHA], &[v, ba, alpha]), f.step(0.01), f.step(0.01)]
            },
            statuses: &[OK, WARNING, OK],
            words: &["outside the validated range [0, 20]", "no stable static equilibrium at v = 30", "linearised about the unstable one"],
        },
        Fault {
            name: "statics: stability outputs of the cubic model where its mass matrix fails",
            run: |f| {
                setup_ok(f, &[(vr::S, FOLD_S), (vr::MODEL, 1)], &[]);
                f.init();
                let [v, ba, alpha] = fold_inputs();
                let set = f.set_real(&[vr::V, vr::BA, vr::ALPHA], &[v, ba, alpha]);
                let (read, values) = f.get_real(&[vr::CRITICAL_VELOCITY, vr::STABILITY_MARGIN]);
                // critical_velocity is known (the path up to it is fine); the equilibrium at the
                // loads is not: stability_margin reads its unknown value 0. A step still works
                // (and warns of the inputs outside the validated ranges, which it is the first to
                // use).
                assert!(values[0] > 0.0 && values[1] == 0.0, "{values:?}");
                vec![set, read, f.step(0.01)]
            },
            statuses: &[OK, WARNING, WARNING],
            words: &[
                "outside the validated range [0, 20]",
                "the stability analysis failed at v = 30",
                "stability_margin reads 0 (unknown)",
            ],
        },
        Fault {
            name: "step-size underflow: 1e13 s at rest, then the field on at tau ~ 1e13",
            run: |f| {
                f.init();
                let rest = f.step(1e13);
                let field = f.set_real(&[vr::BA, vr::ALPHA], &[10.0 / magpipe::fmu::variables::start::P_PER_BA, 1.0]);
                vec![rest, field, f.step(1.0), f.step(1.0)]
            },
            statuses: &[OK, OK, DISCARD, ERROR],
            words: &["(tau = 10508604186703.598)", "step size underflow at t = 10508604186703.598 (h = 1.051e-1)"],
        },
        Fault {
            name: "work limit: max_rhs_per_step = 1000, one 10 s step of flutter",
            run: |f| {
                setup_ok(f, &[(vr::MAX_RHS_PER_STEP, 1000)], &[(vr::V, 10.0), (vr::INITIAL_PERTURBATION, 0.01)]);
                f.init();
                vec![f.step(0.01), f.step(10.0), f.step(0.01)]
            },
            statuses: &[OK, DISCARD, ERROR],
            words: &["work limit reached", "more than 1000 right-hand-side evaluations", "raise the parameter max_rhs_per_step"],
        },
    ]
}

#[test]
fn every_fault_gives_its_status_and_a_message_with_any_callbacks() {
    for fault in faults() {
        for kind in [Callbacks::Logged, Callbacks::NullLogger, Callbacks::NullFunctions] {
            let mut f = instance(kind);
            let statuses = (fault.run)(&mut f);
            assert_eq!(statuses, fault.statuses, "{} ({kind:?})", fault.name);
            // Outputs read after the fault are finite (or refused, where no state exists).
            let (s, out) = f.get_real(&output_vrs());
            assert!(s <= WARNING || s == ERROR, "{}: fmi2GetReal returned {s}", fault.name);
            if s <= WARNING {
                assert!(out.iter().all(|x| x.is_finite()), "{} ({kind:?}): {out:?}", fault.name);
            }
            let messages = f.take_messages();
            if kind == Callbacks::Logged {
                let text: String = messages.iter().map(|(_, m)| m.as_str()).collect::<Vec<_>>().join("\n");
                for w in fault.words {
                    assert!(text.contains(w), "{}: {w:?} missing from the messages:\n{text}", fault.name);
                }
                // The message of a failed call carries the status the call returned.
                let worst = *fault.statuses.iter().max().unwrap();
                assert!(messages.iter().any(|(s, _)| *s == worst), "{}: no message with status {worst}: {messages:?}", fault.name);
            }
            // After the fault, fmi2Reset gives an instance that runs like a fresh one.
            assert_eq!(f.reset(), OK, "{}", fault.name);
            assert_eq!(reference_scene(&mut f), reference_scene(&mut Fmu::new("fresh")), "{} ({kind:?}): reset", fault.name);
        }
    }
}

/// A short flutter run (v = 10, P = 10, alpha = pi/3 from q1 = 0.01): every output at every
/// step, as bits.
fn reference_scene(f: &mut Fmu) -> Vec<u64> {
    setup_ok(
        f,
        &[],
        &[(vr::V, 10.0), (vr::BA, 10.0 / start::P_PER_BA), (vr::ALPHA, std::f64::consts::FRAC_PI_3), (vr::INITIAL_PERTURBATION, 1e-2)],
    );
    f.init();
    f.run_bits(50, 0.02)
}

#[test]
fn after_an_error_only_reset_or_a_saved_state_bring_the_instance_back() {
    let [v, ba, alpha] = fold_inputs();
    let mut f = Fmu::logged("error");
    setup_ok(&mut f, &[(vr::S, FOLD_S), (vr::MODEL, 1), (vr::INITIAL_STATE, 1)], &[(vr::V, v), (vr::BA, ba), (vr::ALPHA, alpha)]);
    assert!(f.take_messages().is_empty(), "set calls only refuse, they never warn");
    let (s, before_init) = f.get_state();
    assert_eq!(s, OK);
    assert_eq!(f.setup(), OK);
    assert_eq!(f.enter_init(), OK);
    assert_eq!(f.exit_init(), ERROR, "the cubic model's equilibrium cannot be computed");
    let failed = f.take_messages();
    assert!(failed.len() == 1 && failed[0].1.contains("initialisation failed"), "{failed:?}");
    // In the Error state every call that would change or advance the instance is refused.
    assert_eq!(f.step(0.01), ERROR);
    assert_eq!(f.do_step_at(0.0, 0.0), ERROR);
    assert_eq!(f.set_real(&[vr::V], &[1.0]), ERROR);
    assert_eq!(f.set_integer(&[vr::INITIAL_STATE], &[0]), ERROR);
    assert_eq!(f.setup(), ERROR);
    assert_eq!(f.enter_init(), ERROR);
    assert_eq!(f.exit_init(), ERROR);
    assert_eq!(f.terminate(), ERROR);
    assert_eq!(f.get_state().0, ERROR, "no FMU state of an instance in the Error state");
    let refused = f.take_messages();
    assert!(refused.iter().all(|(s, m)| *s == ERROR && m.contains("not allowed in state Error")), "{refused:?}");
    // fmi2SetFMUstate back to a state saved before is the other way out.
    assert_eq!(f.set_state(before_init), OK);
    assert_eq!(f.set_integer(&[vr::INITIAL_STATE], &[0]), OK, "the instance takes parameters again");
    assert_eq!(f.free_state(before_init), OK);
    // And fmi2Reset: the start values, a usable instance identical to a fresh one.
    assert_eq!(f.reset(), OK);
    let mut n = [0i32; 2];
    assert_eq!(unsafe { fmi2GetInteger(f.raw(), [vr::S, vr::INITIAL_STATE].as_ptr(), 2, n.as_mut_ptr()) }, OK);
    assert_eq!(n, [start::S, start::INITIAL_STATE], "fmi2Reset restores the start values");
    assert_eq!(reference_scene(&mut f), reference_scene(&mut Fmu::new("fresh")));
}

/// Quadrature nodes of the default rule for N modes (S = 1).
fn default_nodes(modes: usize) -> usize {
    let mut sim = Simulation::new(SimConfig { disc: Discretisation::for_modes(modes), ..SimConfig::default() }).unwrap();
    sim.model().quadrature().len()
}

#[test]
fn the_automatic_work_limit_bounds_one_step_and_leaves_normal_steps_alone() {
    // N = 32 (the largest), flutter, one communication step of 100 s (105 tau): without the
    // limit it runs for minutes; with the automatic limit (5e7 / (N Q) evaluations, 13020 at
    // the default Q = 120) it returns fmi2Discard in about 1-2.5 s.
    let mut f = Fmu::logged("limit");
    setup_ok(
        &mut f,
        &[(vr::N, 32)],
        &[(vr::V, 10.0), (vr::BA, 10.0 / start::P_PER_BA), (vr::ALPHA, 1.0), (vr::INITIAL_PERTURBATION, 1e-2)],
    );
    f.init();
    let before = f.outputs();
    for _ in 0..5 {
        assert_eq!(f.step(0.01), OK, "steps of the default size stay far below the limit");
    }
    let mid = f.outputs();
    assert_ne!(mid, before);
    let started = std::time::Instant::now();
    assert_eq!(f.step(100.0), DISCARD);
    let took = started.elapsed().as_secs_f64();
    let text = f.take_messages().into_iter().map(|(_, m)| m).collect::<Vec<_>>().join("\n");
    let limit = AUTO_WORK / (32 * default_nodes(32) as u64);
    assert!(text.contains(&format!("more than {limit} right-hand-side evaluations")), "{text}");
    // Deterministic bound, loosely timed (a loaded CI machine may be slower).
    assert!(took < 60.0, "the bounded step took {took:.1} s");
    // The FMU stays at the start of the failed step.
    assert_eq!(f.outputs(), mid);
    assert_eq!(f.last_successful_time(), (OK, 0.05));
}

#[test]
fn the_work_limit_of_the_core_fails_cleanly_and_is_deterministic() {
    let run = |limit: WorkLimit| {
        let mut sim = Simulation::new(SimConfig { work_limit: limit, ..SimConfig::default() }).unwrap();
        sim.set_loads(10.0, 10.0, 1.0, false).unwrap();
        sim.set_coordinates(&[1e-2, 0.0, 0.0], &[0.0; 3]).unwrap();
        sim.advance(1.0).unwrap();
        let state = sim.state().clone();
        let result = sim.advance(50.0);
        (sim, state, result)
    };
    let (sim, before, result) = run(WorkLimit::Rhs(2000));
    match result {
        Err(SimError::WorkLimit { limit: 2000, tau, tau_end }) => {
            assert!(tau > 1.0 && tau < tau_end && tau_end == 51.0, "tau = {tau}, tau_end = {tau_end}");
        }
        other => panic!("expected the work limit, got {other:?}"),
    }
    assert_eq!(sim.state(), &before, "a failed advance leaves the state as it was");
    // The limit fires at the same point every time (it counts evaluations, not seconds).
    let (_, _, again) = run(WorkLimit::Rhs(2000));
    assert_eq!(again.unwrap_err().to_string(), result.unwrap_err().to_string());
    // Unlimited and a generous limit give the same, bit-identical, result.
    let (a, _, ra) = run(WorkLimit::Unlimited);
    let (b, _, rb) = run(WorkLimit::Rhs(10_000_000));
    assert_eq!(ra.unwrap(), rb.unwrap());
    assert_eq!(a.state(), b.state());
    // Auto resolves to AUTO_WORK / (N Q).
    let sim =
        Simulation::new(SimConfig { work_limit: WorkLimit::Auto, disc: Discretisation::for_modes(32), ..SimConfig::default() }).unwrap();
    assert_eq!(sim.rhs_limit(), Some(AUTO_WORK / (32 * default_nodes(32) as u64)));
    assert_eq!(Simulation::new(SimConfig::default()).unwrap().rhs_limit(), None, "the core is unlimited by default");
}
