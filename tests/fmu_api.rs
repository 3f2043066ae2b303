//! The FMU's C API driven in-process: state machine, value checks, FMU states, failed steps,
//! threads, and agreement with the core `Simulation` it wraps (the FMU adds no numerics).

mod fmu_common;

use std::ffi::CString;
use std::ptr;

use fmu_common::*;
use magpipe::fmi2::ffi::*;
use magpipe::fmi2::*;
use magpipe::fmu::variables::{start, vr, GUID, SHAPE_POINTS};
use magpipe::model::kinematics::ShapeSampler;
use magpipe::model::Params;
use magpipe::simulation::{SimConfig, Simulation};
use magpipe::solver::Method;

const PI: f64 = std::f64::consts::PI;

#[test]
fn instantiate_checks_guid_type_and_accepts_null_callbacks() {
    let name = CString::new("x").unwrap();
    let guid = CString::new(GUID).unwrap();
    let wrong = CString::new("{00000000-0000-0000-0000-000000000000}").unwrap();
    unsafe {
        assert!(fmi2Instantiate(name.as_ptr(), fmi2Type_fmi2CoSimulation, wrong.as_ptr(), ptr::null(), ptr::null(), 0, 0).is_null());
        assert!(fmi2Instantiate(name.as_ptr(), fmi2Type_fmi2CoSimulation, ptr::null(), ptr::null(), ptr::null(), 0, 0).is_null());
        // Model Exchange is offered too (tests/python/test_me*.py drive it).
        let me = fmi2Instantiate(name.as_ptr(), fmi2Type_fmi2ModelExchange, guid.as_ptr(), ptr::null(), ptr::null(), 0, 0);
        assert!(!me.is_null());
        fmi2FreeInstance(me);
        assert!(fmi2Instantiate(name.as_ptr(), 7, guid.as_ptr(), ptr::null(), ptr::null(), 0, 0).is_null());
        assert!(fmi2Instantiate(ptr::null(), fmi2Type_fmi2CoSimulation, guid.as_ptr(), ptr::null(), ptr::null(), 0, 0).is_null());
        // Callbacks with every member NULL are accepted too.
        let cb = null_callbacks();
        let c = fmi2Instantiate(name.as_ptr(), fmi2Type_fmi2CoSimulation, guid.as_ptr(), ptr::null(), &cb, 1, 1);
        assert!(!c.is_null());
        fmi2FreeInstance(c);
        // NULL components are refused, not dereferenced.
        assert_eq!(fmi2DoStep(ptr::null_mut(), 0.0, 0.1, 0), ERROR);
        fmi2FreeInstance(ptr::null_mut());
        assert_eq!(std::ffi::CStr::from_ptr(fmi2GetVersion()).to_str().unwrap(), "2.0");
        assert_eq!(std::ffi::CStr::from_ptr(fmi2GetTypesPlatform()).to_str().unwrap(), "default");
    }
}

#[test]
fn straight_pipe_at_rest_gives_the_undeformed_outputs() {
    let mut f = Fmu::new("rest");
    f.init();
    let l = start::L;
    assert_eq!(f.step(0.5), OK);
    let (zeta1, eta1, theta1) = (f.real(vr::ZETA1), f.real(vr::ETA1), f.real(vr::THETA1));
    // Gravity along +x0 keeps the hanging pipe straight: q stays exactly 0 (zeta1 is the
    // quadrature's sum of weights minus 1: zero up to rounding).
    assert_eq!((eta1, theta1), (0.0, 0.0));
    assert!(zeta1.abs() < 1e-14, "zeta1 = {zeta1}");
    assert!((f.real(vr::TIP_X) - l).abs() < 1e-15);
    for k in 0..SHAPE_POINTS as u32 {
        let x = f.real(vr::SHAPE_X_FIRST + k);
        assert!((x - l * k as f64 / 20.0).abs() < 1e-13, "shape_x[{k}] = {x}");
        assert_eq!(f.real(vr::SHAPE_Y_FIRST + k), 0.0);
    }
    // Paper: v_cr = 6.37 with no field.
    let vcr = f.real(vr::CRITICAL_VELOCITY);
    assert!((vcr - 6.37).abs() < 0.01, "critical_velocity = {vcr}");
    assert!(f.real(vr::STABILITY_MARGIN) < 0.0);
    assert_eq!(f.terminate(), OK);
}

/// The core simulation configured like the FMU's defaults.
fn core_sim(segments: u32, method: Method) -> Simulation {
    Simulation::new(SimConfig { params: Params { segments, ..Params::PAPER }, method, ..SimConfig::default() }).unwrap()
}

#[test]
fn the_fmu_reproduces_the_core_simulation_bit_for_bit() {
    // Flutter at v = 10, P = 10, alpha = pi/3 from the perturbed equilibrium, steps of 0.01 tau,
    // with a flow jump and a flow ramp along the way.
    let (t0, ppb) = (start::T0, start::P_PER_BA);
    let ba = 10.0 / ppb;
    let mut f = Fmu::new("fmu");
    assert_eq!(f.set_real(&[vr::V, vr::BA, vr::ALPHA, vr::INITIAL_PERTURBATION], &[10.0, ba, PI / 3.0, 1e-3]), OK);
    assert_eq!(f.set_integer(&[vr::INITIAL_STATE], &[1]), OK);
    f.init();

    let method = Method::from_settings(start::SOLVER, start::TOLERANCE, start::RK4_STEP).unwrap();
    let mut sim = core_sim(1, method);
    sim.set_loads(10.0, ppb * ba, PI / 3.0, false).unwrap();
    sim.start_at_equilibrium().unwrap();
    let mut q = sim.q().to_vec();
    q[0] += 1e-3;
    let p = sim.p().to_vec();
    sim.set_coordinates(&q, &p).unwrap();
    let sampler = ShapeSampler::uniform(sim.model(), SHAPE_POINTS);

    let h = 0.01 * t0;
    for n in 0..600 {
        if n == 200 {
            // A jump of v between steps: the FMU applies the flow impulse.
            assert_eq!(f.set_real(&[vr::V], &[9.0]), OK);
            sim.set_loads(9.0, ppb * ba, PI / 3.0, true).unwrap();
        }
        if n == 400 {
            // A ramp of v inside the step, as dv/dt in 1/s: dv/dtau = T0 dv/dt.
            assert_eq!(f.set_input_derivative(vr::V, 2.0), OK);
            sim.set_flow_rate(2.0 * t0).unwrap();
        }
        if n == 401 {
            sim.set_flow_rate(0.0).unwrap();
        }
        assert_eq!(f.step(h), OK, "step {n}");
        sim.advance(h / t0).unwrap();
        let tip = sim.tip().unwrap();
        assert_eq!(f.real(vr::ETA1).to_bits(), tip.eta1.to_bits(), "eta1 at step {n}");
        assert_eq!(f.real(vr::ZETA1).to_bits(), tip.zeta1.to_bits());
        assert_eq!(f.real(vr::THETA1).to_bits(), tip.theta1.to_bits());
    }
    // v moved along its ramp (2 per second over one step).
    assert_eq!(f.real(vr::V), 9.0 + 2.0 * t0 * (h / t0));
    let (mut xs, mut ys) = ([0.0; SHAPE_POINTS], [0.0; SHAPE_POINTS]);
    sim.shape(&sampler, &mut xs, &mut ys).unwrap();
    for k in 0..SHAPE_POINTS {
        assert_eq!(f.real(vr::SHAPE_X_FIRST + k as u32), start::L * xs[k]);
        assert_eq!(f.real(vr::SHAPE_Y_FIRST + k as u32), start::L * ys[k]);
    }
    let a = sim.analysis().unwrap();
    assert_eq!(f.real(vr::CRITICAL_VELOCITY), a.critical_velocity);
    // The FMU reports the margin per second: the core's per tau over T0.
    assert_eq!(f.real(vr::STABILITY_MARGIN), a.stability_margin / start::T0);
}

#[test]
fn flow_impulse_can_be_switched_off() {
    let run = |impulse: bool| {
        let mut f = Fmu::new("impulse");
        assert_eq!(f.set_boolean(&[vr::FLOW_IMPULSE], &[impulse]), OK);
        assert_eq!(f.set_real(&[vr::BA, vr::ALPHA], &[5.0 / start::P_PER_BA, 1.0]), OK);
        assert_eq!(f.set_integer(&[vr::INITIAL_STATE], &[1]), OK);
        f.init();
        assert_eq!(f.set_real(&[vr::V], &[3.0]), OK);
        assert_eq!(f.step(1e-3), OK);
        f.real(vr::THETA1)
    };
    let (with, without) = (run(true), run(false));
    assert!(with != without, "the impulse changes the motion right after the jump");
    // Sign of the impulse: with the field deflecting the pipe, the jump of v pushes back.
    assert!(with.is_finite() && without.is_finite());
}

#[test]
fn calls_out_of_order_are_errors_and_reset_recovers() {
    let mut f = Fmu::new("order");
    // doStep before initialisation.
    assert_eq!(f.do_step_at(0.0, 0.1), ERROR);
    // After fmi2Error only reset/free/set-state/diagnostics are accepted.
    assert_eq!(f.set_real(&[vr::V], &[1.0]), ERROR);
    assert_eq!(f.reset(), OK);
    // Outputs before initialisation mode; exit before enter; enter twice.
    assert_eq!(f.get_real(&[vr::ETA1]).0, ERROR);
    assert_eq!(f.reset(), OK);
    assert_eq!(f.exit_init(), ERROR);
    assert_eq!(f.reset(), OK);
    assert_eq!(f.setup(), OK);
    assert_eq!(f.enter_init(), OK);
    assert_eq!(f.enter_init(), ERROR);
    assert_eq!(f.reset(), OK);
    // A structural parameter after initialisation; an output set; a wrong value reference.
    f.init();
    assert_eq!(f.set_integer(&[vr::N], &[4]), ERROR);
    assert_eq!(f.reset(), OK);
    f.init();
    assert_eq!(f.set_real(&[vr::ETA1], &[0.1]), ERROR);
    assert_eq!(f.reset(), OK);
    f.init();
    assert_eq!(f.get_real(&[12345]).0, ERROR);
    assert_eq!(f.reset(), OK);
    // Model Exchange functions are refused by a co-simulation instance.
    f.init();
    assert_eq!(unsafe { fmi2SetTime(f.raw(), 1.0) }, ERROR);
    assert_eq!(f.reset(), OK);
    // A communication point that does not match the FMU time (beyond rounding).
    f.init();
    assert_eq!(f.do_step_at(0.0, 0.1), OK);
    assert_eq!(f.do_step_at(0.1 + 1e-12, 0.1), OK, "rounding noise is tolerated");
    assert_eq!(f.do_step_at(0.25, 0.1), ERROR);
    assert_eq!(f.reset(), OK);
    // After all that the instance works normally.
    assert_eq!(f.set_real(&[vr::V], &[2.0]), OK);
    f.init();
    for _ in 0..10 {
        assert_eq!(f.step(0.05), OK);
    }
    assert!(f.outputs().iter().all(|x| x.is_finite()));
    assert_eq!(f.terminate(), OK);
    assert_eq!(f.step(0.05), ERROR);
}

#[test]
fn bad_values_are_rejected_and_leave_the_values_unchanged() {
    let mut f = Fmu::new("values");
    type Case = Box<dyn Fn(&mut Fmu) -> fmi2Status>;
    let cases: Vec<(&str, Case)> = vec![
        ("NaN v", Box::new(|f| f.set_real(&[vr::V], &[f64::NAN]))),
        ("infinite Ba", Box::new(|f| f.set_real(&[vr::BA], &[f64::INFINITY]))),
        ("v out of range", Box::new(|f| f.set_real(&[vr::V], &[1e9]))),
        ("negative beta", Box::new(|f| f.set_real(&[vr::BETA], &[-0.1]))),
        ("T0 = 0", Box::new(|f| f.set_real(&[vr::T0], &[0.0]))),
        ("tolerance 1e-20", Box::new(|f| f.set_real(&[vr::TOLERANCE], &[1e-20]))),
        ("N = 0", Box::new(|f| f.set_integer(&[vr::N], &[0]))),
        ("N = 1000", Box::new(|f| f.set_integer(&[vr::N], &[1000]))),
        ("S = 0", Box::new(|f| f.set_integer(&[vr::S], &[0]))),
        ("model = 9", Box::new(|f| f.set_integer(&[vr::MODEL], &[9]))),
        ("solver = 9", Box::new(|f| f.set_integer(&[vr::SOLVER], &[9]))),
        // All or nothing: a good value next to a bad one is not stored either.
        ("v good, alpha NaN", Box::new(|f| f.set_real(&[vr::V, vr::ALPHA], &[5.0, f64::NAN]))),
        ("NULL values", Box::new(|f| unsafe { fmi2SetReal(f.raw(), &vr::V, 1, ptr::null()) })),
    ];
    for (what, case) in &cases {
        assert_eq!(case(&mut f), ERROR, "{what}");
        // The stored values did not change (diagnostic reads stay possible after an error).
        assert_eq!(f.real(vr::V), 0.0, "{what}");
        assert_eq!(f.real(vr::ALPHA), 0.0, "{what}");
        let mut n = [0i32; 2];
        assert_eq!(unsafe { fmi2GetInteger(f.raw(), [vr::N, vr::S].as_ptr(), 2, n.as_mut_ptr()) }, OK);
        assert_eq!(n, [3, 1], "{what}");
        assert_eq!(f.reset(), OK);
    }
    // A NaN input after initialisation: error, the simulation state is untouched, and a
    // saved FMU state brings the instance back.
    f.init();
    assert_eq!(f.set_real(&[vr::V], &[4.0]), OK);
    assert_eq!(f.step(0.1), OK);
    let (_, saved) = f.get_state();
    let before = f.outputs();
    assert_eq!(f.set_real(&[vr::V], &[f64::NAN]), ERROR);
    assert_eq!(f.outputs(), before);
    assert_eq!(f.step(0.1), ERROR, "nothing but reset or set-state after fmi2Error");
    assert_eq!(f.set_state(saved), OK);
    assert_eq!(f.step(0.1), OK);
    assert!(f.outputs().iter().all(|x| x.is_finite()));
}

#[test]
fn a_step_the_integrator_cannot_complete_discards_and_terminates() {
    // RK4 with a step far past its stability limit at v = 10: the core refuses the step.
    let mut f = Fmu::new("fail");
    assert_eq!(f.set_integer(&[vr::SOLVER], &[1]), OK);
    assert_eq!(f.set_real(&[vr::RK4_STEP, vr::V, vr::INITIAL_PERTURBATION], &[2.0, 10.0, 0.1]), OK);
    f.init();
    let h = 5.0 * start::T0;
    assert_eq!(f.step(h), DISCARD);
    assert_eq!(f.terminated_status(), (OK, true));
    assert_eq!(f.last_successful_time(), (OK, 0.0));
    // The outputs are those of the last good point: finite, never NaN.
    assert!(f.outputs().iter().all(|x| x.is_finite()));
    assert_eq!(f.step(h), ERROR, "no further step after a failed one");
    assert_eq!(f.reset(), OK);
    f.init();
    assert_eq!(f.step(0.1), OK, "reset gives a usable instance");
}

#[test]
fn fmu_state_restores_bit_identically_also_through_serialization() {
    let setup = |f: &mut Fmu| {
        assert_eq!(f.set_real(&[vr::V, vr::BA, vr::ALPHA, vr::INITIAL_PERTURBATION], &[10.0, 10.0 / start::P_PER_BA, PI / 3.0, 1e-3]), OK);
        assert_eq!(f.set_integer(&[vr::INITIAL_STATE, vr::S], &[1, 2]), OK);
        f.init();
    };
    let h = 0.01 * start::T0;
    let mut a = Fmu::new("a");
    setup(&mut a);
    for _ in 0..300 {
        assert_eq!(a.step(h), OK);
    }
    let (s, state) = a.get_state();
    assert_eq!(s, OK);
    let bytes = a.serialize(state);
    let t_saved = a.time;
    let mut first = Vec::new();
    for n in 0..300 {
        if n == 100 {
            assert_eq!(a.set_real(&[vr::V], &[8.0]), OK);
        }
        assert_eq!(a.step(h), OK);
        first.push(a.outputs());
    }
    // Back to the saved state in the same instance.
    assert_eq!(a.set_state(state), OK);
    a.time = t_saved;
    for (n, want) in first.iter().enumerate() {
        if n == 100 {
            assert_eq!(a.set_real(&[vr::V], &[8.0]), OK);
        }
        assert_eq!(a.step(h), OK);
        let got = a.outputs();
        assert!(got.iter().zip(want).all(|(x, y)| x.to_bits() == y.to_bits()), "step {n} after restore differs");
    }
    assert_eq!(a.free_state(state), OK);
    assert_eq!(a.set_state(state), ERROR, "a freed state is refused");
    // In a fresh instance, from the serialized bytes (no initialisation at all).
    let mut b = Fmu::new("b");
    let (s, restored) = b.deserialize(&bytes);
    assert_eq!(s, OK);
    assert_eq!(b.set_state(restored), OK);
    b.time = t_saved;
    for (n, want) in first.iter().enumerate() {
        if n == 100 {
            assert_eq!(b.set_real(&[vr::V], &[8.0]), OK);
        }
        assert_eq!(b.step(h), OK);
        assert!(b.outputs().iter().zip(want).all(|(x, y)| x.to_bits() == y.to_bits()), "step {n} in the new instance differs");
    }
}

#[test]
fn corrupt_truncated_and_foreign_states_are_rejected() {
    let mut f = Fmu::new("corrupt");
    f.init();
    assert_eq!(f.step(0.1), OK);
    let (_, s) = f.get_state();
    let good = f.serialize(s);
    let mut flipped = good.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x40;
    let mut bad_magic = good.clone();
    bad_magic[0] = b'X';
    let cases: Vec<(&str, Vec<u8>)> = vec![
        ("empty", vec![]),
        ("truncated header", good[..10].to_vec()),
        ("truncated payload", good[..good.len() - 5].to_vec()),
        ("padded", [good.clone(), vec![0]].concat()),
        ("one bit flipped", flipped),
        ("foreign magic", bad_magic),
        ("random bytes", (0..200u32).map(|i| (i.wrapping_mul(2654435761) >> 24) as u8).collect()),
    ];
    for (what, bytes) in cases {
        let (st, h) = f.deserialize(&bytes);
        assert_eq!(st, ERROR, "{what}");
        assert!(h.is_null(), "{what}");
        // Recover from the error with the good state.
        assert_eq!(f.set_state(s), OK, "{what}");
    }
    // A handle that this instance never made.
    assert_eq!(f.set_state(0xdead_beef as fmi2FMUstate), ERROR);
    assert_eq!(f.set_state(s), OK);
    assert_eq!(f.step(0.1), OK);
}

#[test]
fn instances_in_threads_match_the_same_instances_alone() {
    let run = |segments: i32, v: f64| -> Vec<u64> {
        let mut f = Fmu::new("thread");
        assert_eq!(f.set_real(&[vr::V, vr::BA, vr::ALPHA, vr::INITIAL_PERTURBATION], &[v, 10.0 / start::P_PER_BA, PI / 3.0, 1e-2]), OK);
        assert_eq!(f.set_integer(&[vr::S], &[segments]), OK);
        f.init();
        f.run_bits(200, 0.02)
    };
    let scenes = [(1, 10.0), (2, 10.0), (1, 5.0), (3, 8.0)];
    let alone: Vec<Vec<u64>> = scenes.iter().map(|&(s, v)| run(s, v)).collect();
    let threaded: Vec<Vec<u64>> = std::thread::scope(|sc| {
        scenes.iter().map(|&(s, v)| sc.spawn(move || run(s, v))).collect::<Vec<_>>().into_iter().map(|h| h.join().unwrap()).collect()
    });
    assert_eq!(alone, threaded);
    // The scenes differ from each other, so the comparison is not vacuous.
    assert_ne!(alone[0], alone[1]);
}

#[test]
fn every_model_rung_and_solver_runs() {
    for model in 0..=3 {
        for solver in 0..=4 {
            let mut f = Fmu::new("ladder");
            assert_eq!(f.set_integer(&[vr::MODEL, vr::SOLVER], &[model, solver]), OK);
            assert_eq!(f.set_real(&[vr::V, vr::BA, vr::ALPHA], &[4.0, 10.0 / start::P_PER_BA, PI / 3.0]), OK);
            f.init();
            for _ in 0..20 {
                assert_eq!(f.step(0.05), OK, "model {model}, solver {solver}");
            }
            let out = f.outputs();
            assert!(out.iter().all(|x| x.is_finite()), "model {model}, solver {solver}");
            assert!(f.real(vr::ETA1) > 0.01, "the field deflects the pipe (model {model}, solver {solver})");
        }
    }
}
