//! Deterministic fuzz-style test of the C boundary: a seeded xorshift PRNG drives
//! thousands of arbitrary FMI call sequences through the exported C functions, with valid and
//! invalid value references, sizes, NaN/inf/huge/negative values, zero/negative/NaN step sizes,
//! NULL pointers where FMI 2.0 allows checking, foreign component pointers, and corrupted,
//! truncated, re-checksummed and random serialized FMU states.
//!
//! Invariants checked on every call: the status is a valid fmi2Status, no panic happened inside
//! the FMU (a panic hook counts them, even the ones `catch_unwind` turns into fmi2Error), every
//! fmi2GetReal that returns fmi2OK/fmi2Warning gives finite values and writes nothing past `nvr`,
//! and an instance that returned fmi2Error accepts fmi2Reset and then reproduces a fresh
//! instance's outputs bit-identically.
//!
//! The generator and the checks live in `tests/fuzz_harness/mod.rs`, shared with the
//! cargo-fuzz targets (`fuzz/`) and their regression replay (`tests/fuzz_regressions.rs`).
//!
//! A quarter of the sequences drive MagPipePhysical instances with their own variables (the flow
//! speed U, the pipe's properties, U_per_v and the outputs in m/s); `random_pipes_...` sets random
//! pipes, and the bad-input table has MagPipePhysical's rows.
//!
//! `MAGPIPE_FUZZ_SEQUENCES=N` runs N sequences instead of the default (for a longer soak);
//! `MAGPIPE_FUZZ_SEED=S` changes the seed. The bad-input table of docs/hardening.md is
//! checked against `bad_input_table` (`MAGPIPE_BLESS=1` rewrites it).

mod fmu_common;
mod fuzz_harness;

use std::ffi::CString;
use std::ptr;

use fmu_common::*;
use fuzz_harness::*;
use magpipe::fmi2::ffi::*;
use magpipe::fmi2::*;
use magpipe::fmu::state::{self, HEADER_LEN};
use magpipe::fmu::variables::{vr, GUID};
use magpipe::fmu::Phase;

#[test]
fn thousands_of_random_call_sequences_keep_every_invariant() {
    let seed = env_or("MAGPIPE_FUZZ_SEED", 0x006d_6167_7069_7065_u64);
    let sequences = env_or("MAGPIPE_FUZZ_SEQUENCES", 800usize);
    let start = std::time::Instant::now();
    let stats = run_sequences(seed, sequences, 40);
    eprintln!("fuzz: {stats:?} in {:.1} s", start.elapsed().as_secs_f64());
    assert_eq!(stats.sequences, sequences);
    // The sequences reach every kind of outcome (so the generator is not stuck in one state).
    assert!(stats.by_status[OK as usize] > stats.calls / 10, "{stats:?}");
    assert!(stats.by_status[ERROR as usize] > stats.calls / 10, "{stats:?}");
    assert!(stats.deserialize_accepted > sequences / 50 && stats.deserialize_refused > sequences, "{stats:?}");
    assert!(stats.resets_checked >= sequences, "{stats:?}");
    // A quarter of them on MagPipePhysical instances.
    assert!(stats.physical > sequences / 8 && stats.physical < sequences / 2, "{stats:?}");
}

/// MagPipePhysical: random pipes (each property the default, a value within two decades of it,
/// or an arbitrary number, set in a random order, with a random U): either a property is refused
/// when it is set, or the combination at fmi2ExitInitializationMode, each with fmi2Error and a
/// message, or the pipe initialises with the groups of `PhysicalPipe::derive` (within MagPipe's
/// ranges; fmi2Warning exactly for a pipe shorter than 10 outer diameters or inputs outside the
/// validated ranges) and steps with finite outputs; after each, fmi2Reset gives a usable instance.
#[test]
fn random_pipes_are_refused_with_a_message_or_simulated() {
    use magpipe::fmu::variables::{start, PipeParameter, PipeParameters};
    install_panic_counter();
    let p0 = panics();
    let mut rng = Rng::new(env_or("MAGPIPE_FUZZ_SEED", 0x7069_7065_u64));
    let mut f = Fmu::logged_physical("pipes");
    let (mut refused_when_set, mut refused_at_init, mut simulated, mut warned) = (0, 0, 0, 0);
    let outputs = [vr::TIP_X, vr::TIP_Y, vr::ETA1, vr::STABILITY_MARGIN, vr::CRITICAL_FLOW_SPEED];
    for k in 0..env_or("MAGPIPE_FUZZ_PIPES", 300usize) {
        assert_eq!(f.reset(), OK);
        let default = PipeParameters::default();
        let mut values: Vec<(PipeParameter, f64)> = PipeParameter::ALL
            .iter()
            .map(|&var| {
                let d = default.real(var);
                let x = match rng.below(12) {
                    0 => weird_real(&mut rng),
                    1..=3 => d,
                    _ => match var {
                        PipeParameter::ParticleVolumeFraction => rng.uniform(0.0, 0.75),
                        PipeParameter::Gravity => rng.uniform(-20.0, 20.0),
                        PipeParameter::CompositeRemanence => rng.uniform(-0.5, 0.5),
                        _ => d * 10f64.powf(rng.uniform(-2.0, 2.0)),
                    },
                };
                (var, x)
            })
            .collect();
        // A random order (each value is checked alone when it is set, whatever the others).
        for i in (1..values.len()).rev() {
            values.swap(i, rng.below(i + 1));
        }
        let u = if rng.chance(10) { weird_real(&mut rng) } else { rng.uniform(0.0, 20.0) };
        let mut refused = None;
        for &(var, x) in &values {
            let s = f.set_real(&[var.vr()], &[x]);
            assert!(s == OK || s == ERROR, "pipe {k}: {} = {x}: status {s}", var.name());
            if s == ERROR {
                refused = Some(var.name());
                break;
            }
        }
        if refused.is_none() && f.set_real(&[vr::U], &[u]) == ERROR {
            refused = Some("U");
        }
        let message = |f: &mut Fmu| f.take_messages().last().map(|(_, m)| m.clone()).unwrap_or_default();
        if let Some(name) = refused {
            let m = message(&mut f);
            assert!(m.contains(&format!("{name} = ")) && m.contains("rejected"), "pipe {k}: {m}");
            refused_when_set += 1;
        } else {
            assert_eq!((f.setup(), f.enter_init()), (OK, OK));
            let s = f.exit_init();
            assert!(s == OK || s == WARNING || s == ERROR, "pipe {k}: fmi2ExitInitializationMode returned {s}");
            let mut pipe = PipeParameters::default();
            values.iter().for_each(|&(var, x)| pipe.set_real(var, x));
            let derived = pipe.pipe().derive();
            if s != ERROR {
                // fmi2Warning only for what the FMU cannot vouch for: a pipe too short or thick
                // for a slender beam (exactly where L / outer_diameter < 10), a flow or field
                // outside the validated ranges.
                let warnings = f.take_messages();
                let slender = warnings.iter().any(|(_, m)| m.starts_with("L / outer_diameter = "));
                assert_eq!(slender, pipe.length / pipe.outer_diameter < 10.0, "pipe {k}: {warnings:?}");
                assert_eq!(s == WARNING, !warnings.is_empty(), "pipe {k}: {warnings:?}");
                assert!(
                    warnings
                        .iter()
                        .all(|(st, m)| *st == WARNING && (m.starts_with("L / outer_diameter = ") || m.contains(" outside the validated"))),
                    "pipe {k}: {warnings:?}"
                );
                warned += usize::from(s == WARNING);
            }
            if s == ERROR {
                let m = message(&mut f);
                assert!(m.starts_with("fmi2ExitInitializationMode: ") && m.len() > 40, "pipe {k}: {m}");
                refused_at_init += 1;
            } else {
                // The groups are derive()'s, bit for bit, within MagPipe's ranges.
                let d = derived.unwrap_or_else(|e| panic!("pipe {k} initialised but derive() refuses it: {e}"));
                let (gs, g) = f.get_real(&[vr::BETA, vr::GAMMA, vr::MU, vr::P_PER_BA, vr::T0]);
                assert_eq!(gs, OK);
                assert_eq!(g, [d.beta, d.gamma, d.mu, d.p_per_tesla, d.t0], "pipe {k}");
                assert!(
                    (0.0..=1.0).contains(&g[0]) && g[1].abs() <= 1e4 && (0.0..=10.0).contains(&g[2]) && g[4] >= 1e-9,
                    "pipe {k}: {g:?}"
                );
                let st = f.step(1e-3 * d.t0);
                assert!(st == OK || st == WARNING || st == DISCARD, "pipe {k}: fmi2DoStep returned {st}");
                let (os, out) = f.get_real(&outputs);
                if os == OK || os == WARNING {
                    assert!(out.iter().all(|x| x.is_finite()), "pipe {k}: {out:?}");
                }
                simulated += 1;
            }
        }
        assert_eq!(panics(), p0, "pipe {k}: a panic inside the FMU");
    }
    // And the instance is as good as new: the default pipe gives the defaults.
    assert_eq!(f.reset(), OK);
    f.init();
    assert_eq!(f.real(vr::T0), magpipe::model::PhysicalPipe::ELASTOMER_WATER.derive().unwrap().t0);
    assert!((f.real(vr::T0) - start::T0).abs() < 1e-12);
    eprintln!(
        "pipes: {refused_when_set} refused when set, {refused_at_init} at initialisation, {simulated} simulated ({warned} with fmi2Warning)"
    );
    assert!(refused_when_set > 20 && refused_at_init > 20 && simulated > 20, "{refused_when_set} {refused_at_init} {simulated}");
    assert!(warned > 0 && warned < simulated, "{warned} of {simulated}");
}

// ----- fixed regression cases ------------------------------------------------------------------

/// Crafted (well-formed, correctly checksummed) states with extreme values: each is refused
/// or, if accepted, gives finite outputs and a defined status on the next step.
#[test]
fn crafted_states_with_extreme_values_are_refused_or_safe() {
    install_panic_counter();
    let p0 = panics();
    let (mut f, good) = stepped_with_state();
    let mut cases: Vec<(&str, Vec<u8>)> = Vec::new();
    let mut edit = |name: &'static str, e: &dyn Fn(&mut state::Snapshot)| {
        let mut s = state::decode(&good).unwrap();
        e(&mut s);
        cases.push((name, state::encode(&s).unwrap()));
    };
    edit("q1 = 1e300", &|s| s.sim.as_mut().unwrap().y[0] = 1e300);
    edit("q1 = 1e10", &|s| s.sim.as_mut().unwrap().y[0] = 1e10);
    edit("q1 = 1e4 (the bound)", &|s| s.sim.as_mut().unwrap().y[0] = magpipe::simulation::MAX_COORDINATE);
    edit("static_q = 2e4", &|s| s.sim.as_mut().unwrap().analysis.static_q = vec![2e4, 0.0, 0.0]);
    edit("p1 = 1e300", &|s| s.sim.as_mut().unwrap().y[3] = 1e300);
    edit("q1 = NaN", &|s| s.sim.as_mut().unwrap().y[0] = f64::NAN);
    edit("y of the wrong length", &|s| s.sim.as_mut().unwrap().y.push(0.0));
    edit("static_q of the wrong length", &|s| s.sim.as_mut().unwrap().analysis.static_q = vec![1.0; 7]);
    edit("static_q NaN", &|s| s.sim.as_mut().unwrap().analysis.static_q = vec![f64::NAN; 3]);
    edit("critical_velocity NaN", &|s| s.sim.as_mut().unwrap().analysis.critical_velocity = f64::NAN);
    edit("instability = 7", &|s| s.sim.as_mut().unwrap().analysis.instability = 7);
    edit("stable_equilibria = -1", &|s| s.sim.as_mut().unwrap().analysis.stable_equilibria = -1);
    edit("buckling_side = 0", &|s| s.params.buckling_side = 0);
    edit("h_next = 1e300", &|s| s.sim.as_mut().unwrap().integrator.h_next = 1e300);
    edit("h_next negative", &|s| s.sim.as_mut().unwrap().integrator.h_next = -1.0);
    edit("tau = 1e300", &|s| s.sim.as_mut().unwrap().tau = 1e300);
    edit("time = 1e300", &|s| s.time = 1e300);
    edit("field NaN", &|s| s.sim.as_mut().unwrap().field = (f64::NAN, 0.0));
    edit("v_rate = inf", &|s| s.sim.as_mut().unwrap().loads.v_rate = f64::INFINITY);
    edit("N = 0", &|s| s.params.modes = 0);
    edit("N = 4 with 3-mode y", &|s| s.params.modes = 4);
    edit("phase Error", &|s| s.phase = Phase::Error);
    edit("phase Instantiated with a simulation", &|s| s.phase = Phase::Instantiated);
    // Refused by fmi2DeSerializeFMUstate itself, not only by a later fmi2SetFMUstate (the
    // coordinates beyond MAX_COORDINATE would make a work-limited step take seconds).
    let refused = [
        "instability = 7",
        "stable_equilibria = -1",
        "buckling_side = 0",
        "q1 = 1e300",
        "q1 = 1e10",
        "static_q = 2e4",
        "q1 = NaN",
        "y of the wrong length",
        "static_q of the wrong length",
        "static_q NaN",
        "field NaN",
        "v_rate = inf",
        "N = 4 with 3-mode y",
        "h_next negative",
        "N = 0",
        "phase Error",
        "phase Instantiated with a simulation",
    ];
    for (name, bytes) in &cases {
        let (s, h) = f.deserialize(bytes);
        assert!(s == OK || s == ERROR, "{name}: fmi2DeSerializeFMUstate returned {s}");
        assert_eq!(s == ERROR, refused.contains(name), "{name}: fmi2DeSerializeFMUstate returned {s}");
        if s == OK {
            let st = f.set_state(h);
            assert!(is_status(st), "{name}");
            if st == OK {
                let (gs, out) = f.get_real(&output_vrs());
                assert!(is_status(gs), "{name}");
                if gs <= WARNING {
                    assert!(out.iter().all(|x| x.is_finite()), "{name}: fmi2GetReal returned {gs} with {out:?}");
                }
                let t = f.last_successful_time().1;
                let ds = f.do_step_at(t, 0.01);
                assert!(is_status(ds), "{name}");
                let (gs, out) = f.get_real(&output_vrs());
                if gs <= WARNING {
                    assert!(out.iter().all(|x| x.is_finite()), "{name}: after a step fmi2GetReal returned {gs} with {out:?}");
                }
            }
            assert_eq!(f.free_state(h), OK);
        }
        eprintln!("{name}: fmi2DeSerializeFMUstate -> {s}");
        assert_eq!(panics(), p0, "{name}: a panic inside the FMU");
        assert_eq!(f.reset(), OK);
        f.init();
    }
}

// ----- the bad-input table of docs/hardening.md ------------------------------------------------

fn status_name(s: fmi2Status) -> &'static str {
    ["fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal", "fmi2Pending"].get(s as usize).copied().unwrap_or("invalid")
}

/// Every kind of bad input the fuzzer tries, one representative each: (input, status, the
/// message logged). The rows of docs/hardening.md are this table.
fn bad_input_table() -> Vec<(String, String, String)> {
    let log = Box::new(Log::default());
    let cb = callbacks(&log);
    let mut rows = Vec::new();
    let mut c = instantiate(fmi2Type_fmi2CoSimulation, Some(&cb));
    let good = {
        let (_f, g) = stepped_with_state();
        g
    };
    // Each case runs on a fresh (or freshly reset and initialised) instance.
    type Case = (&'static str, bool, Box<dyn Fn(fmi2Component) -> fmi2Status>);
    let nan = f64::NAN;
    let g1 = good.clone();
    let g2 = good.clone();
    let g3 = good.clone();
    let g4 = good.clone();
    let g5 = good.clone();
    let cases: Vec<Case> = vec![
        ("fmi2SetReal(v = NaN)", false, Box::new(move |c| unsafe { fmi2SetReal(c, &vr::V, 1, &nan) })),
        ("fmi2SetReal(v = +inf)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::V, 1, &f64::INFINITY) })),
        ("fmi2SetReal(v = 1e300)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::V, 1, &1e300) })),
        // Warnings where the values are used, with the final values (a set call only refuses).
        ("fmi2SetReal(v = -1, an aspirating pipe)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::V, 1, &-1.0) })),
        (
            "fmi2ExitInitializationMode(v = -1, an aspirating pipe)",
            false,
            Box::new(|c| unsafe { init_with_values(c, &[(vr::V, -1.0)], &[]) }),
        ),
        ("fmi2DoStep after fmi2SetReal(v = 25)", true, Box::new(|c| unsafe { step_after(c, &[(vr::V, 25.0)]) })),
        (
            "fmi2ExitInitializationMode(Ba = 10, millitesla typed as tesla)",
            false,
            Box::new(|c| unsafe { init_with_values(c, &[(vr::BA, 10.0)], &[]) }),
        ),
        (
            "fmi2ExitInitializationMode(Ba = 0.5 T: P = 121 beyond the validated 100, no millitesla hint)",
            false,
            Box::new(|c| unsafe { init_with_values(c, &[(vr::BA, 0.5)], &[]) }),
        ),
        (
            "fmi2ExitInitializationMode(Ba = 50 T: P beyond 1e4)",
            false,
            Box::new(|c| unsafe { init_with_values(c, &[(vr::BA, 50.0)], &[]) }),
        ),
        ("fmi2SetReal(Ba = 50 T) after initialisation", true, Box::new(|c| unsafe { fmi2SetReal(c, &vr::BA, 1, &50.0) })),
        (
            "fmi2ExitInitializationMode(Ba = 14 set before P_per_Ba = 1: P = 14)",
            false,
            Box::new(|c| unsafe { init_with_values(c, &[(vr::BA, 14.0), (vr::P_PER_BA, 1.0)], &[]) }),
        ),
        (
            "fmi2ExitInitializationMode(Ba = 50 set before P_per_Ba = 0.2: P = 10)",
            false,
            Box::new(|c| unsafe { init_with_values(c, &[(vr::BA, 50.0), (vr::P_PER_BA, 0.2)], &[]) }),
        ),
        (
            "fmi2ExitInitializationMode(alpha = 45, degrees typed as radians)",
            false,
            Box::new(|c| unsafe { init_with_values(c, &[(vr::ALPHA, 45.0)], &[]) }),
        ),
        ("fmi2DoStep after fmi2SetReal(alpha = -90)", true, Box::new(|c| unsafe { step_after(c, &[(vr::ALPHA, -90.0)]) })),
        (
            "fmi2ExitInitializationMode(initial_state = 1 past v_cr: the README's scene)",
            false,
            Box::new(|c| unsafe {
                let scene =
                    [(vr::V, 10.0), (vr::BA, 10.0 / magpipe::fmu::variables::start::P_PER_BA), (vr::ALPHA, std::f64::consts::FRAC_PI_3)];
                init_with_values(c, &scene, &[(vr::INITIAL_STATE, 1)])
            }),
        ),
        (
            "fmi2ExitInitializationMode(target_accuracy = 1e-12: beyond the largest N)",
            false,
            Box::new(|c| unsafe { init_with_values(c, &[(vr::TARGET_ACCURACY, 1e-12)], &[]) }),
        ),
        ("fmi2SetReal(T0 = -1)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::T0, 1, &-1.0) })),
        ("fmi2SetReal(tolerance = 0)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::TOLERANCE, 1, &0.0) })),
        ("fmi2SetReal(target_accuracy = -1)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::TARGET_ACCURACY, 1, &-1.0) })),
        ("fmi2SetReal(target_accuracy = 0.5)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::TARGET_ACCURACY, 1, &0.5) })),
        ("fmi2SetReal(model_tolerance = 0)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::MODEL_TOLERANCE, 1, &0.0) })),
        ("fmi2SetReal(model_tolerance = NaN)", false, Box::new(move |c| unsafe { fmi2SetReal(c, &vr::MODEL_TOLERANCE, 1, &nan) })),
        ("fmi2SetReal(model_tolerance = 0.5)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::MODEL_TOLERANCE, 1, &0.5) })),
        ("fmi2SetInteger(model = 5)", false, Box::new(|c| unsafe { fmi2SetInteger(c, &vr::MODEL, 1, &5) })),
        ("fmi2SetInteger(output active_model)", false, Box::new(|c| unsafe { fmi2SetInteger(c, &vr::ACTIVE_MODEL, 1, &3) })),
        ("fmi2SetReal(unknown vr 9999)", false, Box::new(|c| unsafe { fmi2SetReal(c, &9999, 1, &1.0) })),
        ("fmi2SetReal(output eta1)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::ETA1, 1, &1.0) })),
        ("fmi2SetReal(vr = NULL, nvr = 1)", false, Box::new(|c| unsafe { fmi2SetReal(c, ptr::null(), 1, &1.0) })),
        ("fmi2SetReal(parameter beta after initialisation)", true, Box::new(|c| unsafe { fmi2SetReal(c, &vr::BETA, 1, &0.2) })),
        ("fmi2SetInteger(N = 0)", false, Box::new(|c| unsafe { fmi2SetInteger(c, &vr::N, 1, &0) })),
        ("fmi2SetInteger(N = 33)", false, Box::new(|c| unsafe { fmi2SetInteger(c, &vr::N, 1, &33) })),
        ("fmi2SetInteger(solver = -1)", false, Box::new(|c| unsafe { fmi2SetInteger(c, &vr::SOLVER, 1, &-1) })),
        ("fmi2SetInteger(buckling_side = 0)", false, Box::new(|c| unsafe { fmi2SetInteger(c, &vr::BUCKLING_SIDE, 1, &0) })),
        ("fmi2SetInteger(buckling_side = 2)", false, Box::new(|c| unsafe { fmi2SetInteger(c, &vr::BUCKLING_SIDE, 1, &2) })),
        ("fmi2SetInteger(output modes_used)", false, Box::new(|c| unsafe { fmi2SetInteger(c, &vr::MODES_USED, 1, &5) })),
        ("fmi2SetInteger(output stable_equilibria)", false, Box::new(|c| unsafe { fmi2SetInteger(c, &vr::STABLE_EQUILIBRIA, 1, &1) })),
        (
            "fmi2GetInteger(stable_equilibria) at P = 40, beyond the complete branch search",
            true,
            Box::new(|c| unsafe {
                let solver = CString::new("logSolver").unwrap();
                assert_eq!(fmi2SetDebugLogging(c, 1, 1, &solver.as_ptr()), OK);
                assert_eq!(fmi2SetReal(c, &vr::BA, 1, &(40.0 / magpipe::fmu::variables::start::P_PER_BA)), OK);
                let mut k = 0;
                let status = fmi2GetInteger(c, &vr::STABLE_EQUILIBRIA, 1, &mut k);
                assert_eq!(k, -1, "stable_equilibria reads -1 (unknown)");
                status
            }),
        ),
        (
            "fmi2SetInteger(magnetisation_segments = 17)",
            false,
            Box::new(|c| unsafe { fmi2SetInteger(c, &vr::MAGNETISATION_SEGMENTS, 1, &17) }),
        ),
        (
            "fmi2SetInteger(magnetisation_segments = -1)",
            false,
            Box::new(|c| unsafe { fmi2SetInteger(c, &vr::MAGNETISATION_SEGMENTS, 1, &-1) }),
        ),
        ("fmi2SetReal(segment_end[1] = 0)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::SEGMENT_END_FIRST, 1, &0.0) })),
        ("fmi2SetReal(segment_end[2] = 1.5)", false, Box::new(|c| unsafe { fmi2SetReal(c, &(vr::SEGMENT_END_FIRST + 1), 1, &1.5) })),
        ("fmi2SetReal(segment_end[3] = NaN)", false, Box::new(move |c| unsafe { fmi2SetReal(c, &(vr::SEGMENT_END_FIRST + 2), 1, &nan) })),
        (
            "fmi2SetReal(magnetisation[1] = +inf)",
            false,
            Box::new(|c| unsafe { fmi2SetReal(c, &vr::MAGNETISATION_FIRST, 1, &f64::INFINITY) }),
        ),
        (
            "fmi2SetReal(magnetisation[2] = -11, beyond the strength bound)",
            false,
            Box::new(|c| unsafe { fmi2SetReal(c, &(vr::MAGNETISATION_FIRST + 1), 1, &-11.0) }),
        ),
        (
            "fmi2SetReal(magnetisation_angle[16] = 1e4)",
            false,
            Box::new(|c| unsafe { fmi2SetReal(c, &(vr::MAGNETISATION_ANGLE_FIRST + 15), 1, &1e4) }),
        ),
        (
            "fmi2SetReal(magnetisation_angle[1] = NaN)",
            false,
            Box::new(move |c| unsafe { fmi2SetReal(c, &vr::MAGNETISATION_ANGLE_FIRST, 1, &nan) }),
        ),
        (
            "fmi2ExitInitializationMode(magnetisation_segments = 2 with the default ends 1, 1)",
            false,
            Box::new(|c| unsafe { init_with_pattern(c, &[1.0, 1.0]) }),
        ),
        (
            "fmi2ExitInitializationMode(segment ends 0.5, 0.4, 1: not increasing)",
            false,
            Box::new(|c| unsafe { init_with_pattern(c, &[0.5, 0.4, 1.0]) }),
        ),
        (
            "fmi2ExitInitializationMode(segment ends 0.5, 0.9: the last not 1)",
            false,
            Box::new(|c| unsafe { init_with_pattern(c, &[0.5, 0.9]) }),
        ),
        (
            "fmi2ExitInitializationMode(segment ends 0.5, 0.5 + 1e-7, 1: a segment shorter than 1e-6)",
            false,
            Box::new(|c| unsafe { init_with_pattern(c, &[0.5, 0.5 + 1e-7, 1.0]) }),
        ),
        ("fmi2GetReal(unknown vr 9999)", true, Box::new(|c| unsafe { fmi2GetReal(c, &9999, 1, &mut 0.0) })),
        ("fmi2GetReal(value = NULL, nvr = 1)", true, Box::new(|c| unsafe { fmi2GetReal(c, &vr::ETA1, 1, ptr::null_mut()) })),
        ("fmi2GetReal(eta1) before initialisation", false, Box::new(|c| unsafe { fmi2GetReal(c, &vr::ETA1, 1, &mut 0.0) })),
        ("fmi2DoStep before initialisation", false, Box::new(|c| unsafe { fmi2DoStep(c, 0.0, 0.01, 0) })),
        ("fmi2DoStep(h = -0.01)", true, Box::new(|c| unsafe { fmi2DoStep(c, 0.0, -0.01, 0) })),
        ("fmi2DoStep(h = NaN)", true, Box::new(move |c| unsafe { fmi2DoStep(c, 0.0, nan, 0) })),
        ("fmi2DoStep(h = +inf)", true, Box::new(|c| unsafe { fmi2DoStep(c, 0.0, f64::INFINITY, 0) })),
        ("fmi2DoStep(h = 1e300) at rest", true, Box::new(|c| unsafe { fmi2DoStep(c, 0.0, 1e300, 0) })),
        ("fmi2DoStep(h = 0)", true, Box::new(|c| unsafe { fmi2DoStep(c, 0.0, 0.0, 0) })),
        ("fmi2DoStep(t = 5, FMU at t = 0)", true, Box::new(|c| unsafe { fmi2DoStep(c, 5.0, 0.01, 0) })),
        ("fmi2DoStep(t = NaN)", true, Box::new(move |c| unsafe { fmi2DoStep(c, nan, 0.01, 0) })),
        ("fmi2SetupExperiment(startTime = NaN)", false, Box::new(move |c| unsafe { fmi2SetupExperiment(c, 0, 0.0, nan, 0, 0.0) })),
        ("fmi2SetupExperiment(stopTime < startTime)", false, Box::new(|c| unsafe { fmi2SetupExperiment(c, 0, 0.0, 1.0, 1, 0.5) })),
        ("fmi2SetupExperiment(tolerance = -1)", false, Box::new(|c| unsafe { fmi2SetupExperiment(c, 1, -1.0, 0.0, 0, 0.0) })),
        ("fmi2ExitInitializationMode without Enter", false, Box::new(|c| unsafe { fmi2ExitInitializationMode(c) })),
        ("fmi2Terminate before initialisation", false, Box::new(|c| unsafe { fmi2Terminate(c) })),
        ("fmi2SetFMUstate(NULL)", true, Box::new(|c| unsafe { fmi2SetFMUstate(c, ptr::null_mut()) })),
        (
            "fmi2SetFMUstate(foreign handle 0xdeadbeef)",
            true,
            Box::new(|c| unsafe { fmi2SetFMUstate(c, 0xdead_beef_usize as fmi2FMUstate) }),
        ),
        ("fmi2FreeFMUstate(NULL)", true, Box::new(|c| unsafe { fmi2FreeFMUstate(c, ptr::null_mut()) })),
        ("fmi2GetFMUstate(NULL)", true, Box::new(|c| unsafe { fmi2GetFMUstate(c, ptr::null_mut()) })),
        (
            "fmi2SerializedFMUstateSize(size = NULL)",
            true,
            Box::new(|c| unsafe {
                let mut s = ptr::null_mut();
                fmi2GetFMUstate(c, &mut s);
                fmi2SerializedFMUstateSize(c, s, ptr::null_mut())
            }),
        ),
        (
            "fmi2SerializeFMUstate(buffer 1 byte too short)",
            true,
            Box::new(|c| unsafe {
                let mut s = ptr::null_mut();
                fmi2GetFMUstate(c, &mut s);
                let mut n = 0;
                fmi2SerializedFMUstateSize(c, s, &mut n);
                let mut buf = vec![0 as fmi2Byte; n];
                fmi2SerializeFMUstate(c, s, buf.as_mut_ptr(), n - 1)
            }),
        ),
        (
            "fmi2DeSerializeFMUstate(0 bytes)",
            true,
            Box::new(|c| unsafe { fmi2DeSerializeFMUstate(c, ptr::null(), 0, &mut ptr::null_mut()) }),
        ),
        (
            "fmi2DeSerializeFMUstate(random bytes)",
            true,
            Box::new(|c| unsafe {
                let b = b"PK\x03\x04 not an FMU state at all, 40 bytes";
                fmi2DeSerializeFMUstate(c, b.as_ptr() as *const fmi2Byte, b.len(), &mut ptr::null_mut())
            }),
        ),
        (
            "fmi2DeSerializeFMUstate(truncated by 1 byte)",
            true,
            Box::new(move |c| unsafe { fmi2DeSerializeFMUstate(c, g1.as_ptr() as *const fmi2Byte, g1.len() - 1, &mut ptr::null_mut()) }),
        ),
        (
            "fmi2DeSerializeFMUstate(one payload byte flipped)",
            true,
            Box::new(move |c| unsafe {
                let mut b = g2.clone();
                let i = b.len() - 5;
                b[i] ^= 0x40;
                fmi2DeSerializeFMUstate(c, b.as_ptr() as *const fmi2Byte, b.len(), &mut ptr::null_mut())
            }),
        ),
        (
            "fmi2DeSerializeFMUstate(declared length u64::MAX)",
            true,
            Box::new(move |c| unsafe {
                let mut b = g3[..HEADER_LEN].to_vec();
                b[12..20].copy_from_slice(&u64::MAX.to_le_bytes());
                fmi2DeSerializeFMUstate(c, b.as_ptr() as *const fmi2Byte, b.len(), &mut ptr::null_mut())
            }),
        ),
        (
            "fmi2DeSerializeFMUstate(checksummed state with q1 = -9.8e8)",
            true,
            Box::new(move |c| unsafe {
                let mut s = state::decode(&g5).unwrap();
                s.sim.as_mut().unwrap().y[0] = -9.8e8;
                let b = state::encode(&s).unwrap();
                fmi2DeSerializeFMUstate(c, b.as_ptr() as *const fmi2Byte, b.len(), &mut ptr::null_mut())
            }),
        ),
        (
            "fmi2DeSerializeFMUstate(checksummed state with q1 = NaN)",
            true,
            Box::new(move |c| unsafe {
                let mut s = state::decode(&g4).unwrap();
                s.sim.as_mut().unwrap().y[0] = f64::NAN;
                let b = state::encode(&s).unwrap();
                fmi2DeSerializeFMUstate(c, b.as_ptr() as *const fmi2Byte, b.len(), &mut ptr::null_mut())
            }),
        ),
        (
            "fmi2DeSerializeFMUstate(serializedState = NULL, size 100)",
            true,
            Box::new(|c| unsafe { fmi2DeSerializeFMUstate(c, ptr::null(), 100, &mut ptr::null_mut()) }),
        ),
        (
            "fmi2GetRealStatus(value = NULL)",
            true,
            Box::new(|c| unsafe { fmi2GetRealStatus(c, fmi2StatusKind_fmi2LastSuccessfulTime, ptr::null_mut()) }),
        ),
        ("fmi2SetRealInputDerivatives(order 2)", true, Box::new(|c| unsafe { fmi2SetRealInputDerivatives(c, &vr::V, 1, &2, &1.0) })),
        (
            "fmi2DoStep in the Error state (after a bad fmi2SetReal)",
            true,
            Box::new(move |c| unsafe {
                fmi2SetReal(c, &vr::V, 1, &nan);
                fmi2DoStep(c, 0.0, 0.01, 0)
            }),
        ),
        (
            "fmi2Reset in the Error state",
            true,
            Box::new(move |c| unsafe {
                fmi2SetReal(c, &vr::V, 1, &nan);
                fmi2Reset(c)
            }),
        ),
        ("fmi2SetTime on a co-simulation instance", true, Box::new(|c| unsafe { fmi2SetTime(c, 0.0) })),
        ("NULL component (fmi2DoStep)", false, Box::new(|_| unsafe { fmi2DoStep(ptr::null_mut(), 0.0, 0.01, 0) })),
        (
            "foreign component pointer (fmi2DoStep)",
            false,
            Box::new(|_| unsafe {
                // Heap memory that is not a component (a stack array here trips ASan's
                // stack-use-after-return detection through the test's own closure frames).
                let mut junk = Box::new([0x5au64; 8]);
                fmi2DoStep(junk.as_mut_ptr() as fmi2Component, 0.0, 0.01, 0)
            }),
        ),
    ];
    for (input, initialised, f) in cases {
        unsafe {
            assert_eq!(fmi2Reset(c), OK);
            if initialised {
                assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
                assert_eq!(fmi2EnterInitializationMode(c), OK);
                assert_eq!(fmi2ExitInitializationMode(c), OK);
            }
        }
        log.messages.borrow_mut().clear();
        let s = f(c);
        let messages = log.messages.borrow();
        let message = messages.last().map(|(_, m)| m.clone()).unwrap_or_else(|| "(none)".into());
        // Volatile numbers out of the messages (handles, checksums): keep the table stable.
        let message = message.replace('|', "\\|");
        rows.push((input.to_string(), status_name(s).to_string(), message));
    }
    // fmi2Instantiate's refusals.
    for (input, ty, guid) in [
        ("fmi2Instantiate(wrong GUID)", fmi2Type_fmi2CoSimulation, "{00000000-0000-0000-0000-000000000000}"),
        ("fmi2Instantiate(fmuType = 7)", 7, GUID),
    ] {
        let name = CString::new("x").unwrap();
        let g = CString::new(guid).unwrap();
        log.messages.borrow_mut().clear();
        let r = unsafe { fmi2Instantiate(name.as_ptr(), ty, g.as_ptr(), ptr::null(), &cb, 0, 0) };
        assert!(r.is_null());
        let message = log.messages.borrow().last().map(|(_, m)| m.clone()).unwrap_or_else(|| "(none)".into());
        rows.push((input.into(), "NULL".into(), message));
    }
    unsafe { fmi2FreeInstance(c) };
    c = ptr::null_mut();
    let _ = c;
    rows.extend(physical_bad_inputs(&good));
    rows.extend(fmi3_bad_inputs());
    rows
}

/// MagPipePhysical.fmu (the same library under its GUID): each property alone when it is set,
/// the combinations when the groups are needed, and states of the other FMU.
fn physical_bad_inputs(regular_state: &[u8]) -> Vec<(String, String, String)> {
    let mut f = Fmu::logged_physical("physical");
    let physical_state = {
        f.init();
        assert_eq!(f.step(0.01), OK);
        let (s, h) = f.get_state();
        assert_eq!(s, OK);
        let bytes = f.serialize(h);
        assert_eq!(f.free_state(h), OK);
        bytes
    };
    let nan = f64::NAN;
    let set = |r: u32, x: f64| move |f: &mut Fmu| f.set_real(&[r], &[x]);
    // Set values (all fmi2OK), then initialise: the status of fmi2ExitInitializationMode.
    let init_with = |values: &'static [(u32, f64)]| {
        move |f: &mut Fmu| {
            for &(r, x) in values {
                assert_eq!(f.set_real(&[r], &[x]), OK);
            }
            assert_eq!(f.setup(), OK);
            assert_eq!(f.enter_init(), OK);
            f.exit_init()
        }
    };
    type Case<'a> = (&'static str, bool, Box<dyn Fn(&mut Fmu) -> fmi2Status + 'a>);
    let cases: Vec<Case> = vec![
        ("MagPipePhysical: fmi2SetReal(inner_diameter = NaN)", false, Box::new(set(vr::INNER_DIAMETER, nan))),
        ("MagPipePhysical: fmi2SetReal(inner_diameter = 0, no bore)", false, Box::new(set(vr::INNER_DIAMETER, 0.0))),
        ("MagPipePhysical: fmi2SetReal(inner_diameter = -1 mm)", false, Box::new(set(vr::INNER_DIAMETER, -1e-3))),
        ("MagPipePhysical: fmi2SetReal(outer_diameter = 0)", false, Box::new(set(vr::OUTER_DIAMETER, 0.0))),
        ("MagPipePhysical: fmi2SetReal(outer_diameter = +inf)", false, Box::new(set(vr::OUTER_DIAMETER, f64::INFINITY))),
        ("MagPipePhysical: fmi2SetReal(matrix_youngs_modulus = -3.9 MPa)", false, Box::new(set(vr::MATRIX_YOUNGS_MODULUS, -3.9e6))),
        ("MagPipePhysical: fmi2SetReal(matrix_youngs_modulus = 1e300)", false, Box::new(set(vr::MATRIX_YOUNGS_MODULUS, 1e300))),
        ("MagPipePhysical: fmi2SetReal(particle_volume_fraction = 0.8)", false, Box::new(set(vr::PARTICLE_VOLUME_FRACTION, 0.8))),
        ("MagPipePhysical: fmi2SetReal(particle_volume_fraction = 1)", false, Box::new(set(vr::PARTICLE_VOLUME_FRACTION, 1.0))),
        ("MagPipePhysical: fmi2SetReal(particle_volume_fraction = -0.1)", false, Box::new(set(vr::PARTICLE_VOLUME_FRACTION, -0.1))),
        ("MagPipePhysical: fmi2SetReal(matrix_density = -1030)", false, Box::new(set(vr::MATRIX_DENSITY, -1030.0))),
        ("MagPipePhysical: fmi2SetReal(particle_density = 0)", false, Box::new(set(vr::PARTICLE_DENSITY, 0.0))),
        ("MagPipePhysical: fmi2SetReal(fluid_density = 0, an empty pipe)", false, Box::new(set(vr::FLUID_DENSITY, 0.0))),
        ("MagPipePhysical: fmi2SetReal(fluid_density = NaN)", false, Box::new(set(vr::FLUID_DENSITY, nan))),
        ("MagPipePhysical: fmi2SetReal(composite_remanence = 11 T)", false, Box::new(set(vr::COMPOSITE_REMANENCE, 11.0))),
        ("MagPipePhysical: fmi2SetReal(kelvin_voigt_coefficient = -1 ms)", false, Box::new(set(vr::KELVIN_VOIGT_COEFFICIENT, -1e-3))),
        ("MagPipePhysical: fmi2SetReal(gravity = NaN)", false, Box::new(set(vr::GRAVITY, nan))),
        ("MagPipePhysical: fmi2SetReal(L = 0)", false, Box::new(set(vr::L, 0.0))),
        ("MagPipePhysical: fmi2SetReal(L = 1e5 m)", false, Box::new(set(vr::L, 1e5))),
        ("MagPipePhysical: fmi2SetReal(U = NaN)", false, Box::new(set(vr::U, nan))),
        ("MagPipePhysical: fmi2SetReal(U = 500 m/s) after initialisation", true, Box::new(set(vr::U, 500.0))),
        ("MagPipePhysical: fmi2ExitInitializationMode(Ba = 200 T: P beyond 1e4)", false, Box::new(init_with(&[(vr::BA, 200.0)]))),
        ("MagPipePhysical: fmi2SetReal(Ba = 200 T) after initialisation", true, Box::new(set(vr::BA, 200.0))),
        ("MagPipePhysical: fmi2ExitInitializationMode(Ba = 10, millitesla typed as tesla)", false, Box::new(init_with(&[(vr::BA, 10.0)]))),
        (
            "MagPipePhysical: fmi2ExitInitializationMode(U = 30 m/s: v beyond the validated 20)",
            false,
            Box::new(init_with(&[(vr::U, 30.0)])),
        ),
        (
            "MagPipePhysical: fmi2ExitInitializationMode(alpha = 45, degrees typed as radians)",
            false,
            Box::new(init_with(&[(vr::ALPHA, 45.0)])),
        ),
        (
            "MagPipePhysical: fmi2ExitInitializationMode(L = 0.3 m, diameters 6 and 3 typed in mm: L / outer_diameter below 10)",
            false,
            Box::new(init_with(&[(vr::L, 0.3), (vr::OUTER_DIAMETER, 6.0), (vr::INNER_DIAMETER, 3.0)])),
        ),
        (
            "MagPipePhysical: fmi2ExitInitializationMode(L = 0.1 m, outer_diameter 15.7 mm: L / outer_diameter below 10)",
            false,
            Box::new(init_with(&[(vr::L, 0.1)])),
        ),
        ("MagPipePhysical: fmi2SetReal(calculated parameter gamma)", false, Box::new(set(vr::GAMMA, 20.0))),
        ("MagPipePhysical: fmi2SetReal(output critical_flow_speed)", false, Box::new(set(vr::CRITICAL_FLOW_SPEED, 1.0))),
        ("MagPipePhysical: fmi2SetReal(output v, MagPipe's input)", false, Box::new(set(vr::V, 1.0))),
        ("MagPipePhysical: fmi2SetReal(calculated parameter U_per_v)", false, Box::new(set(vr::U_PER_V, 1.0))),
        ("MagPipePhysical: fmi2GetReal(v) before initialisation", false, Box::new(|f| f.get_real(&[vr::V]).0)),
        ("MagPipePhysical: fmi2SetRealInputDerivatives(output v)", true, Box::new(|f| f.set_input_derivative(vr::V, 1.0))),
        (
            "MagPipePhysical: fmi2SetRealInputDerivatives(calculated parameter U_per_v)",
            true,
            Box::new(|f| f.set_input_derivative(vr::U_PER_V, 1.0)),
        ),
        ("MagPipePhysical: fmi2SetRealInputDerivatives(dBa/dt = 1e9 T/s)", true, Box::new(|f| f.set_input_derivative(vr::BA, 1e9))),
        ("MagPipePhysical: fmi2ExitInitializationMode(U = -1 m/s, an aspirating pipe)", false, Box::new(init_with(&[(vr::U, -1.0)]))),
        (
            "MagPipePhysical: fmi2ExitInitializationMode(Ba = 1.8 T: beyond the validated 1.73 T of the default pipe)",
            false,
            Box::new(init_with(&[(vr::BA, 1.8)])),
        ),
        (
            "MagPipePhysical: fmi2DoStep after fmi2SetReal(U = 30 m/s)",
            true,
            Box::new(|f| {
                assert_eq!(f.set_real(&[vr::U], &[30.0]), OK);
                f.step(0.01)
            }),
        ),
        ("MagPipePhysical: fmi2SetReal(outer_diameter after initialisation)", true, Box::new(set(vr::OUTER_DIAMETER, 0.02))),
        ("MagPipePhysical: fmi2GetReal(critical_velocity, MagPipe's output)", true, Box::new(|f| f.get_real(&[vr::CRITICAL_VELOCITY]).0)),
        (
            "MagPipePhysical: fmi2ExitInitializationMode(inner_diameter = 20 mm, outer 15.7 mm)",
            false,
            Box::new(init_with(&[(vr::INNER_DIAMETER, 0.02)])),
        ),
        (
            "MagPipePhysical: fmi2ExitInitializationMode(inner_diameter = outer_diameter)",
            false,
            Box::new(init_with(&[(vr::INNER_DIAMETER, 0.0157)])),
        ),
        ("MagPipePhysical: fmi2ExitInitializationMode(L = 10 m: gamma beyond 1e4)", false, Box::new(init_with(&[(vr::L, 10.0)]))),
        (
            "MagPipePhysical: fmi2ExitInitializationMode(kelvin_voigt_coefficient = 20 s: mu beyond 10)",
            false,
            Box::new(init_with(&[(vr::KELVIN_VOIGT_COEFFICIENT, 20.0)])),
        ),
        (
            "MagPipePhysical: fmi2ExitInitializationMode(L = 1 mm, a = 0, coil_time_constant = 10 s: beyond 1e6 T0)",
            false,
            Box::new(init_with(&[(vr::COIL_TIME_CONSTANT, 10.0), (vr::KELVIN_VOIGT_COEFFICIENT, 0.0), (vr::L, 1e-3)])),
        ),
        ("MagPipePhysical: fmi2ExitInitializationMode(U = 200 m/s: v beyond 100)", false, Box::new(init_with(&[(vr::U, 200.0)]))),
        (
            "MagPipePhysical: fmi2GetReal(gamma) in initialisation mode, inner_diameter = 20 mm",
            false,
            Box::new(|f| {
                assert_eq!(f.set_real(&[vr::INNER_DIAMETER], &[0.02]), OK);
                assert_eq!(f.enter_init(), OK);
                f.get_real(&[vr::GAMMA]).0
            }),
        ),
        (
            "MagPipePhysical: fmi2GetReal(U_per_v) before initialisation, L = 1 mm: mu beyond 10",
            false,
            Box::new(|f| {
                assert_eq!(f.set_real(&[vr::L], &[1e-3]), OK);
                f.get_real(&[vr::U_PER_V]).0
            }),
        ),
        (
            "MagPipePhysical: fmi2GetReal(v) in initialisation mode, L = 10 m: gamma beyond 1e4",
            false,
            Box::new(|f| {
                assert_eq!(f.set_real(&[vr::L], &[10.0]), OK);
                assert_eq!(f.enter_init(), OK);
                f.get_real(&[vr::V]).0
            }),
        ),
        (
            "MagPipePhysical: fmi2SetRealInputDerivatives(U, order 2)",
            true,
            Box::new(|f| unsafe { fmi2SetRealInputDerivatives(f.c, &vr::U, 1, &2, &1.0) }),
        ),
        ("MagPipePhysical: fmi2SetRealInputDerivatives(dU/dt = 1e9 m/s^2)", true, Box::new(|f| f.set_input_derivative(vr::U, 1e9))),
        ("MagPipePhysical: fmi2DeSerializeFMUstate(a MagPipe state)", true, Box::new(move |f| f.deserialize(regular_state).0)),
    ];
    let mut rows = Vec::new();
    for (input, initialised, case) in &cases {
        assert_eq!(f.reset(), OK);
        if *initialised {
            f.init();
        }
        f.take_messages();
        let s = case(&mut f);
        let message = f.take_messages().last().map(|(_, m)| m.replace('|', "\\|")).unwrap_or_else(|| "(none)".into());
        rows.push((input.to_string(), status_name(s).to_string(), message));
    }
    // And the other way round: a MagPipePhysical state in a MagPipe instance.
    let mut g = Fmu::logged("regular");
    g.init();
    let s = g.deserialize(&physical_state).0;
    let message = g.take_messages().last().map(|(_, m)| m.replace('|', "\\|")).unwrap_or_else(|| "(none)".into());
    rows.push(("fmi2DeSerializeFMUstate(a MagPipePhysical state in a MagPipe instance)".into(), status_name(s).into(), message));
    rows
}

/// The FMI 3.0 logger of the table: `env` is the [`Log`].
unsafe extern "C" fn capture3(
    env: *mut std::ffi::c_void,
    status: i32,
    _category: *const std::ffi::c_char,
    message: *const std::ffi::c_char,
) {
    let log = unsafe { &*(env as *const Log) };
    let text = unsafe { std::ffi::CStr::from_ptr(message) }.to_string_lossy().into_owned();
    log.messages.borrow_mut().push((status as fmi2Status, text));
}

fn fmi3_status_name(s: i32) -> &'static str {
    ["fmi3OK", "fmi3Warning", "fmi3Discard", "fmi3Error", "fmi3Fatal"].get(s as usize).copied().unwrap_or("invalid")
}

/// The FMI 3.0 functions' answers to bad input (MagPipe3.fmu, same instance behind them).
fn fmi3_bad_inputs() -> Vec<(String, String, String)> {
    use magpipe::fmi3::*;
    use magpipe::fmu::variables::INSTANTIATION_TOKEN;
    let log = Box::new(Log::default());
    let env = &*log as *const Log as *mut std::ffi::c_void;
    let name = CString::new("t3").unwrap();
    let instantiate3 = |token: &str, event_mode: bool| {
        let t = CString::new(token).unwrap();
        unsafe {
            fmi3InstantiateCoSimulation(
                name.as_ptr(),
                t.as_ptr(),
                ptr::null(),
                false,
                false,
                event_mode,
                false,
                ptr::null(),
                0,
                env,
                Some(capture3),
                ptr::null(),
            )
        }
    };
    let c = instantiate3(INSTANTIATION_TOKEN, false);
    assert!(!c.is_null());
    let mut rows = Vec::new();
    let nan = f64::NAN;
    type Case<'a> = (&'static str, bool, Box<dyn FnMut(*mut std::ffi::c_void) -> i32 + 'a>);
    let cases: Vec<Case> = vec![
        ("fmi3SetFloat64(v = NaN)", false, Box::new(|c| unsafe { fmi3SetFloat64(c, &vr::V, 1, &nan, 1) })),
        (
            "fmi3SetFloat64(segment_end, 16 values, the third NaN)",
            false,
            Box::new(|c| unsafe {
                let mut ends = [1.0f64; 16];
                ends[2] = f64::NAN;
                fmi3SetFloat64(c, &vr::SEGMENT_END_FIRST, 1, ends.as_ptr(), 16)
            }),
        ),
        (
            "fmi3ExitInitializationMode(segment_end = 0.6, 0.3, 1, ...: not increasing)",
            false,
            Box::new(|c| unsafe {
                let mut ends = [1.0f64; 16];
                ends[..2].copy_from_slice(&[0.6, 0.3]);
                assert_eq!(fmi3SetInt32(c, &vr::MAGNETISATION_SEGMENTS, 1, &3, 1), 0);
                assert_eq!(fmi3SetFloat64(c, &vr::SEGMENT_END_FIRST, 1, ends.as_ptr(), 16), 0);
                assert_eq!(fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0), 0);
                fmi3ExitInitializationMode(c)
            }),
        ),
        (
            "fmi3GetFloat64(shape_x, nValues = 5 of 21)",
            true,
            Box::new(|c| unsafe { fmi3GetFloat64(c, &vr::SHAPE_X_FIRST, 1, [0.0f64; 8].as_mut_ptr(), 5) }),
        ),
        ("fmi3GetInt32(model, an Enumeration)", false, Box::new(|c| unsafe { fmi3GetInt32(c, &vr::MODEL, 1, &mut 0, 1) })),
        ("fmi3SetInt64(model = 9)", false, Box::new(|c| unsafe { fmi3SetInt64(c, &vr::MODEL, 1, &9, 1) })),
        ("fmi3SetInt32(N = 2^31 - 1)", false, Box::new(|c| unsafe { fmi3SetInt32(c, &vr::N, 1, &i32::MAX, 1) })),
        ("fmi3GetFloat32(v)", false, Box::new(|c| unsafe { fmi3GetFloat32(c, &vr::V, 1, &mut 0.0, 1) })),
        ("fmi3SetClock", false, Box::new(|c| unsafe { fmi3SetClock(c, &vr::V, 1, &true) })),
        ("fmi3EnterStepMode", true, Box::new(|c| unsafe { fmi3EnterStepMode(c) })),
        (
            "fmi3DoStep before initialisation",
            false,
            Box::new(|c| unsafe { fmi3DoStep(c, 0.0, 0.01, false, &mut false, &mut false, &mut false, &mut 0.0) }),
        ),
        (
            "fmi3DoStep(lastSuccessfulTime = NULL)",
            true,
            Box::new(|c| unsafe { fmi3DoStep(c, 0.0, 0.01, false, &mut false, &mut false, &mut false, ptr::null_mut()) }),
        ),
        (
            "fmi3DeserializeFMUState(8 bytes)",
            true,
            Box::new(|c| unsafe { fmi3DeserializeFMUState(c, [7u8; 8].as_ptr(), 8, &mut ptr::null_mut()) }),
        ),
        (
            "fmi3GetAdjointDerivative(nSeed = 2 for 1 unknown)",
            true,
            Box::new(|c| unsafe {
                fmi3GetAdjointDerivative(c, &vr::ETA1, 1, &vr::Q_FIRST, 1, [1.0, 1.0].as_ptr(), 2, [0.0f64; 8].as_mut_ptr(), 3)
            }),
        ),
        ("fmi3SetTime on a co-simulation instance", true, Box::new(|c| unsafe { fmi3SetTime(c, 0.0) })),
        (
            "fmi3ExitInitializationMode(alpha = 45, degrees typed as radians)",
            false,
            Box::new(|c| unsafe { init3_with(c, &[(vr::ALPHA, 45.0)]) }),
        ),
        (
            "fmi3ExitInitializationMode(Ba = 10, millitesla typed as tesla)",
            false,
            Box::new(|c| unsafe { init3_with(c, &[(vr::BA, 10.0)]) }),
        ),
        (
            "fmi3ExitInitializationMode(initial_state = 1 past v_cr: the README's scene)",
            false,
            Box::new(|c| unsafe {
                assert_eq!(fmi3SetInt64(c, &vr::INITIAL_STATE, 1, &1, 1), 0);
                let scene =
                    [(vr::V, 10.0), (vr::BA, 10.0 / magpipe::fmu::variables::start::P_PER_BA), (vr::ALPHA, std::f64::consts::FRAC_PI_3)];
                init3_with(c, &scene)
            }),
        ),
        (
            "NULL instance (fmi3DoStep)",
            false,
            Box::new(|_| unsafe { fmi3DoStep(ptr::null_mut(), 0.0, 0.01, false, &mut false, &mut false, &mut false, &mut 0.0) }),
        ),
    ];
    for (input, initialised, mut f) in cases {
        unsafe {
            assert_eq!(fmi3Reset(c), 0);
            if initialised {
                assert_eq!(fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0), 0);
                assert_eq!(fmi3ExitInitializationMode(c), 0);
            }
        }
        log.messages.borrow_mut().clear();
        let s = f(c);
        let message = log.messages.borrow().last().map(|(_, m)| m.replace('|', "\\|")).unwrap_or_else(|| "(none)".into());
        rows.push((input.to_string(), fmi3_status_name(s).to_string(), message));
    }
    // MagPipePhysical3.fmu: the same checks of the pipe through the FMI 3.0 functions.
    let p = instantiate3(magpipe::fmu::variables::PHYSICAL_INSTANTIATION_TOKEN, false);
    assert!(!p.is_null());
    let physical: Vec<Case> = vec![
        (
            "MagPipePhysical3: fmi3SetFloat64(particle_volume_fraction = 0.9)",
            false,
            Box::new(|c| unsafe { fmi3SetFloat64(c, &vr::PARTICLE_VOLUME_FRACTION, 1, &0.9, 1) }),
        ),
        (
            "MagPipePhysical3: fmi3ExitInitializationMode(inner_diameter = 20 mm, outer 15.7 mm)",
            false,
            Box::new(|c| unsafe {
                assert_eq!(fmi3SetFloat64(c, &vr::INNER_DIAMETER, 1, &0.02, 1), 0);
                assert_eq!(fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0), 0);
                fmi3ExitInitializationMode(c)
            }),
        ),
        (
            "MagPipePhysical3: fmi3GetFloat64(v, its output) before initialisation",
            false,
            Box::new(|c| unsafe { fmi3GetFloat64(c, &vr::V, 1, &mut 0.0, 1) }),
        ),
        ("MagPipePhysical3: fmi3SetFloat64(output v)", false, Box::new(|c| unsafe { fmi3SetFloat64(c, &vr::V, 1, &1.0, 1) })),
        (
            "MagPipePhysical3: fmi3SetFloat64(calculated parameter U_per_v)",
            false,
            Box::new(|c| unsafe { fmi3SetFloat64(c, &vr::U_PER_V, 1, &1.0, 1) }),
        ),
        (
            "MagPipePhysical3: fmi3GetFloat64(critical_velocity, MagPipe's output)",
            false,
            Box::new(|c| unsafe { fmi3GetFloat64(c, &vr::CRITICAL_VELOCITY, 1, &mut 0.0, 1) }),
        ),
        (
            "MagPipePhysical3: fmi3ExitInitializationMode(L = 0.3 m, diameters 6 and 3 typed in mm: L / outer_diameter below 10)",
            false,
            Box::new(|c| unsafe { init3_with(c, &[(vr::L, 0.3), (vr::OUTER_DIAMETER, 6.0), (vr::INNER_DIAMETER, 3.0)]) }),
        ),
    ];
    for (input, _, mut f) in physical {
        unsafe { assert_eq!(fmi3Reset(p), 0) };
        log.messages.borrow_mut().clear();
        let s = f(p);
        let message = log.messages.borrow().last().map(|(_, m)| m.replace('|', "\\|")).unwrap_or_else(|| "(none)".into());
        rows.push((input.to_string(), fmi3_status_name(s).to_string(), message));
    }
    unsafe { fmi3FreeInstance(p) };
    for (input, token, event_mode) in [
        ("fmi3InstantiateCoSimulation(wrong token)", "{00000000-0000-0000-0000-000000000000}", false),
        ("fmi3InstantiateCoSimulation(eventModeUsed)", INSTANTIATION_TOKEN, true),
    ] {
        log.messages.borrow_mut().clear();
        assert!(instantiate3(token, event_mode).is_null());
        rows.push((input.into(), "NULL".into(), log.messages.borrow().last().map(|(_, m)| m.clone()).unwrap_or_else(|| "(none)".into())));
    }
    unsafe { fmi3FreeInstance(c) };
    rows
}

/// FMI 3.0: set `reals` (each fmi3OK), then initialise: the status of fmi3ExitInitializationMode.
unsafe fn init3_with(c: *mut std::ffi::c_void, reals: &[(u32, f64)]) -> i32 {
    use magpipe::fmi3::*;
    unsafe {
        for (r, x) in reals {
            assert_eq!(fmi3SetFloat64(c, r, 1, x, 1), 0, "fmi3SetFloat64({r}, {x})");
        }
        assert_eq!(fmi3EnterInitializationMode(c, false, 0.0, 0.0, false, 0.0), 0);
        fmi3ExitInitializationMode(c)
    }
}

/// Set `reals` and `ints` (each fmi2OK), then initialise: the status of
/// fmi2ExitInitializationMode (where the values are checked together and warned about).
unsafe fn init_with_values(c: fmi2Component, reals: &[(u32, f64)], ints: &[(u32, i32)]) -> fmi2Status {
    unsafe {
        for (r, x) in reals {
            assert_eq!(fmi2SetReal(c, r, 1, x), OK, "fmi2SetReal({r}, {x})");
        }
        for (r, x) in ints {
            assert_eq!(fmi2SetInteger(c, r, 1, x), OK, "fmi2SetInteger({r}, {x})");
        }
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(c), OK);
        fmi2ExitInitializationMode(c)
    }
}

/// On an initialised instance at t = 0: set the inputs (each fmi2OK), then the status of a
/// step of 0.01 s (the first call that uses them).
unsafe fn step_after(c: fmi2Component, inputs: &[(u32, f64)]) -> fmi2Status {
    unsafe {
        for (r, x) in inputs {
            assert_eq!(fmi2SetReal(c, r, 1, x), OK, "fmi2SetReal({r}, {x})");
        }
        fmi2DoStep(c, 0.0, 0.01, 0)
    }
}

/// Set `magnetisation_segments = ends.len()` and the segment ends, then initialise: the status
/// of fmi2ExitInitializationMode (the ends are checked together there).
unsafe fn init_with_pattern(c: fmi2Component, ends: &[f64]) -> fmi2Status {
    unsafe {
        assert_eq!(fmi2SetInteger(c, &vr::MAGNETISATION_SEGMENTS, 1, &(ends.len() as i32)), OK);
        for (k, e) in ends.iter().enumerate() {
            assert_eq!(fmi2SetReal(c, &(vr::SEGMENT_END_FIRST + k as u32), 1, e), OK);
        }
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), OK);
        assert_eq!(fmi2EnterInitializationMode(c), OK);
        fmi2ExitInitializationMode(c)
    }
}

const TABLE_BEGIN: &str = "<!-- bad-input table: generated by tests/fmu_fuzz_calls.rs (MAGPIPE_BLESS=1 rewrites it) -->";
const TABLE_END: &str = "<!-- end of the bad-input table -->";

#[test]
#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
fn docs_bad_input_table_matches_the_fmu() {
    install_panic_counter();
    let p0 = panics();
    let rows = bad_input_table();
    assert_eq!(panics(), p0);
    let mut table = format!("{TABLE_BEGIN}\n\n| input | status | message logged |\n|---|---|---|\n");
    for (input, status, message) in &rows {
        table += &format!("| {input} | {status} | {message} |\n");
    }
    table += &format!("\n{TABLE_END}");
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/hardening.md");
    let doc = std::fs::read_to_string(&path).unwrap_or_default();
    let (Some(a), Some(b)) = (doc.find(TABLE_BEGIN), doc.find(TABLE_END)) else {
        panic!("docs/hardening.md has no bad-input table markers");
    };
    let current = &doc[a..b + TABLE_END.len()];
    if current != table {
        if std::env::var_os("MAGPIPE_BLESS").is_some() {
            std::fs::write(&path, doc.replace(current, &table)).unwrap();
        } else {
            panic!("docs/hardening.md's bad-input table is out of date (MAGPIPE_BLESS=1 cargo test --test fmu_fuzz_calls rewrites it):\n{table}");
        }
    }
    // Every status is an fmi2Status, no call answered a bad input with fmi2OK except the
    // documented no-ops.
    // (h = 1e300 from the straight pipe at rest with no loads: an exact equilibrium, which the
    // adaptive integrator crosses in a few steps of growing size; correct, and fast.)
    // Values that only looked bad when set before the parameters (the order of the set calls does
    // not matter), the README's scene (a scene asked for, not a fault) and a value set before it
    // is used (the warning comes at the use) are no bad inputs either.
    let ok_allowed = [
        "fmi2DoStep(h = 0)",
        "fmi2DoStep(h = 1e300) at rest",
        "fmi2FreeFMUstate(NULL)",
        "fmi2Reset in the Error state",
        "fmi2SetReal(v = -1, an aspirating pipe)",
        "fmi2ExitInitializationMode(Ba = 14 set before P_per_Ba = 1: P = 14)",
        "fmi2ExitInitializationMode(Ba = 50 set before P_per_Ba = 0.2: P = 10)",
        "fmi2ExitInitializationMode(initial_state = 1 past v_cr: the README's scene)",
        "fmi3ExitInitializationMode(initial_state = 1 past v_cr: the README's scene)",
        "fmi2GetInteger(stable_equilibria) at P = 40, beyond the complete branch search",
    ];
    for (input, status, _) in &rows {
        assert_ne!(status, "invalid", "{input}");
        assert_eq!(status == "fmi2OK" || status == "fmi3OK", ok_allowed.contains(&input.as_str()), "{input}: {status}");
    }
}
