//! The statuses an importer sees: fmi2Warning only for results the FMU cannot vouch for, each
//! found where the values are used, with the values in use (src/fmu/plausibility.rs).
//!
//! - the order of the set calls before initialisation never matters: every permutation of
//!   setting v, Ba, P_per_Ba and alpha (and MagPipePhysical's U, Ba, composite_remanence, L) gives the
//!   same statuses, the same messages and the same trace, with no warning where the final
//!   values are within the validated ranges; the coil lag is checked against the final T0;
//! - the README's scene (initial_state = 1 past v_cr) initialises and steps with fmi2OK only,
//!   and says in logSolver that the pipe starts in the unstable equilibrium;
//! - the plausibility hints (degrees, millitesla, a pipe too thick for a slender beam) carry
//!   the numbers and the same words on MagPipe and MagPipePhysical, FMI 2.0 and 3.0;
//! - a target_accuracy the largest N cannot meet is a warning naming the N and the errors.

mod fmu_common;

use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr;

use fmu_common::*;
use magpipe::fmi2::ffi::*;
use magpipe::fmi2::*;
use magpipe::fmu::variables::{start, vr, INSTANTIATION_TOKEN, PHYSICAL_INSTANTIATION_TOKEN};

const FRAC_PI_3: f64 = std::f64::consts::FRAC_PI_3;

/// Every ordering of `0..n`.
fn permutations(n: usize) -> Vec<Vec<usize>> {
    if n == 0 {
        return vec![vec![]];
    }
    let mut out = Vec::new();
    for rest in permutations(n - 1) {
        for k in 0..=rest.len() {
            let mut p = rest.clone();
            p.insert(k, n - 1);
            out.push(p);
        }
    }
    out
}

/// What an importer sees of one run: the status of every call, every message, and eta1 after
/// each of a few steps (empty if initialisation failed).
#[derive(Debug, PartialEq)]
struct Seen {
    statuses: Vec<fmi2Status>,
    messages: Vec<(fmi2Status, String)>,
    eta1: Vec<u64>,
}

/// Set `values` one call each in the order `order`, initialise, and step five times.
fn run_in_order(f: &mut Fmu, values: &[(u32, f64)], order: &[usize]) -> Seen {
    assert_eq!(f.reset(), OK);
    f.take_messages();
    let mut statuses: Vec<fmi2Status> = order.iter().map(|&k| f.set_real(&[values[k].0], &[values[k].1])).collect();
    statuses.extend([f.setup(), f.enter_init(), f.exit_init()]);
    let mut eta1 = Vec::new();
    if *statuses.last().unwrap() <= WARNING {
        f.time = 0.0;
        for _ in 0..5 {
            statuses.push(f.step(0.02));
            eta1.push(f.real(vr::ETA1).to_bits());
        }
    }
    Seen { statuses, messages: f.take_messages(), eta1 }
}

/// Every order of the same values gives what the first order gives.
fn same_in_every_order(f: &mut Fmu, values: &[(u32, f64)]) -> Seen {
    let orders = permutations(values.len());
    assert_eq!(orders.len(), 24);
    let first = run_in_order(f, values, &orders[0]);
    for order in &orders[1..] {
        assert_eq!(run_in_order(f, values, order), first, "order {order:?} of {values:?}");
    }
    first
}

#[test]
fn the_order_of_set_calls_never_matters() {
    let mut f = Fmu::logged("order");
    // P = P_per_Ba Ba = 14: inside the validated range, although Ba = 14 T with the default
    // P_per_Ba would be P = 3379 (and Ba = 50 T P = 12068, beyond the refusal bound 1e4).
    for (ba, p_per_ba) in [(14.0, 1.0), (50.0, 0.2)] {
        let values = [(vr::V, 10.0), (vr::BA, ba), (vr::P_PER_BA, p_per_ba), (vr::ALPHA, FRAC_PI_3)];
        let seen = same_in_every_order(&mut f, &values);
        assert!(seen.statuses.iter().all(|&s| s == OK), "{seen:?}");
        assert!(seen.messages.is_empty(), "false warnings: {:?}", seen.messages);
        assert_eq!(seen.eta1.len(), 5);
        // ... and the trace is that of the same P set directly.
        let direct = [(vr::V, 10.0), (vr::BA, ba * p_per_ba / start::P_PER_BA), (vr::ALPHA, FRAC_PI_3)];
        let reference = run_in_order(&mut f, &direct, &[0, 1, 2]);
        let close = seen.eta1.iter().zip(&reference.eta1).all(|(a, b)| (f64::from_bits(*a) - f64::from_bits(*b)).abs() < 1e-12);
        assert!(close && f64::from_bits(seen.eta1[4]).abs() > 1e-3, "{seen:?} against {reference:?}");
    }
    // Outside the validated ranges in every order: the same two warnings, from
    // fmi2ExitInitializationMode, computed with the final P_per_Ba (P = 125, not 120.7).
    let values = [(vr::V, 25.0), (vr::BA, 0.5), (vr::P_PER_BA, 250.0), (vr::ALPHA, FRAC_PI_3)];
    let seen = same_in_every_order(&mut f, &values);
    let exit = 6;
    assert!(seen.statuses.iter().enumerate().all(|(k, &s)| s == if k == exit { WARNING } else { OK }), "{seen:?}");
    let texts: Vec<&str> = seen.messages.iter().map(|(_, m)| m.as_str()).collect();
    assert_eq!(
        texts,
        [
            "v = 25 is outside the validated range [0, 20]; the results are computed but not verified there",
            "Ba = 0.5 T gives the magnetic load P = 125, outside the validated |P| <= 100 (|Ba| <= 0.4 T for P_per_Ba = 250); the results are computed but not verified there",
        ]
    );
    // Beyond the refusal bound with the final values in every order: refused by
    // fmi2ExitInitializationMode, each set call fmi2OK.
    let values = [(vr::V, 1.0), (vr::BA, 50.0), (vr::P_PER_BA, 500.0), (vr::ALPHA, FRAC_PI_3)];
    let seen = same_in_every_order(&mut f, &values);
    assert_eq!(seen.statuses, [OK, OK, OK, OK, OK, OK, ERROR]);
    assert_eq!(
        seen.messages,
        [(
            ERROR,
            "fmi2ExitInitializationMode: Ba = 50 rejected: P = 25000 is outside its allowed range [-1e4, 1e4] (Ba is in tesla: 50 mT would be Ba = 0.05)"
                .to_string()
        )]
    );
}

#[test]
fn the_coil_lag_is_checked_against_the_final_t0() {
    // coil_time_constant = 1 s is at most 1e6 T0 for the default T0, not for T0 = 1e-7 s: refused
    // at initialisation whichever of the two is set first; with T0 = 1e-5 s accepted either way.
    let mut f = Fmu::logged("coil");
    for order in [[0, 1], [1, 0]] {
        let seen = run_in_order(&mut f, &[(vr::COIL_TIME_CONSTANT, 1.0), (vr::T0, 1e-7)], &order);
        assert_eq!(seen.statuses, [OK, OK, OK, OK, ERROR], "{order:?}");
        assert_eq!(
            seen.messages,
            [(
                ERROR,
                "fmi2ExitInitializationMode: coil_time_constant = 1 rejected: must be at most 1e6 T0 = 0.09999999999999999 s".to_string()
            )],
            "{order:?}"
        );
        let seen = run_in_order(&mut f, &[(vr::COIL_TIME_CONSTANT, 1.0), (vr::T0, 1e-5)], &order);
        assert!(seen.statuses.iter().all(|&s| s == OK) && seen.messages.is_empty(), "{order:?}: {seen:?}");
    }
}

#[test]
fn the_physical_pipe_may_be_set_in_any_order() {
    // Ba = 0.8 T with the default composite_remanence 0.024 T is P = 46 (beyond the validated 20);
    // with the final composite_remanence 0.004 T and L = 0.5 m it is P = 8.74.
    let mut f = Fmu::logged_physical("order");
    let values = [(vr::U, 5.0), (vr::BA, 0.8), (vr::COMPOSITE_REMANENCE, 0.004), (vr::L, 0.5)];
    let seen = same_in_every_order(&mut f, &values);
    assert!(seen.statuses.iter().all(|&s| s == OK), "{seen:?}");
    assert!(seen.messages.is_empty(), "false warnings: {:?}", seen.messages);
    let p = f.real(vr::P_PER_BA) * 0.8;
    assert!((8.5..9.0).contains(&p), "P = {p}");
}

#[test]
fn the_readme_scene_initialises_and_steps_with_fmi2ok_only() {
    // v = 10 past v_cr = 7.06: no stable equilibrium is left, and the pipe starts in the
    // unstable one as initial_state = 1 asks; it then flutters.
    let scene = [(vr::V, 10.0), (vr::BA, 10.0 / start::P_PER_BA), (vr::ALPHA, FRAC_PI_3), (vr::INITIAL_PERTURBATION, 1e-3)];
    for logged in [false, true] {
        let mut f = Fmu::logged("readme");
        if logged {
            assert_eq!(f.set_debug_logging(true, &["logSolver"]), OK);
        }
        for (r, x) in scene {
            assert_eq!(f.set_real(&[r], &[x]), OK);
        }
        assert_eq!(f.set_integer(&[vr::INITIAL_STATE], &[1]), OK);
        f.init();
        let (s, margin) = f.get_real(&[vr::STABILITY_MARGIN, vr::CRITICAL_VELOCITY]);
        assert_eq!(s, OK);
        assert!(margin[0] > 0.0 && (margin[1] - 7.06).abs() < 0.01, "{margin:?}");
        let mut eta1: Vec<f64> = Vec::new();
        for _ in 0..500 {
            assert_eq!(f.step(0.05), OK);
            let (s, out) = f.get_real(&output_vrs());
            assert_eq!(s, OK);
            eta1.push(out[1]);
        }
        let amplitude = eta1[400..].iter().fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(amplitude > 0.4, "flutter: |eta1| up to {amplitude}");
        let messages = f.take_messages();
        assert!(messages.iter().all(|(s, _)| *s == OK), "{messages:?}");
        let said = messages.iter().any(|(_, m)| {
            m.starts_with("initial_state = 1: no stable static equilibrium is left at v = 10")
                && m.contains("starts at rest in the unstable one")
        });
        assert_eq!(said, logged, "{messages:?}");
        if !logged {
            assert!(messages.is_empty(), "{messages:?}");
        }
    }
}

/// The warnings of one instance, from `fmi2SetReal` of `values`, initialisation and a step.
fn warnings_of(f: &mut Fmu, values: &[(u32, f64)]) -> (fmi2Status, Vec<String>) {
    assert_eq!(f.reset(), OK);
    f.take_messages();
    for &(r, x) in values {
        assert_eq!(f.set_real(&[r], &[x]), OK);
    }
    assert_eq!((f.setup(), f.enter_init()), (OK, OK));
    let s = f.exit_init();
    f.time = 0.0;
    assert_eq!(f.step(0.01), OK, "once per excursion: the step does not warn again");
    let messages = f.take_messages();
    assert!(messages.iter().all(|(s, _)| *s == WARNING), "{messages:?}");
    (s, messages.into_iter().map(|(_, m)| m).collect())
}

/// An FMI 3.0 co-simulation instance of MagPipe3 or MagPipePhysical3, its messages in `log`.
struct Fmu3 {
    c: *mut c_void,
    log: Box<std::cell::RefCell<Vec<(i32, String)>>>,
}

unsafe extern "C" fn capture3(env: *mut c_void, status: i32, _category: *const c_char, message: *const c_char) {
    let log = unsafe { &*(env as *const std::cell::RefCell<Vec<(i32, String)>>) };
    log.borrow_mut().push((status, unsafe { CStr::from_ptr(message) }.to_string_lossy().into_owned()));
}

impl Fmu3 {
    fn new(token: &str) -> Fmu3 {
        use magpipe::fmi3::fmi3InstantiateCoSimulation;
        let log = Box::new(std::cell::RefCell::new(Vec::new()));
        let (name, token) = (CString::new("t3").unwrap(), CString::new(token).unwrap());
        let env = &*log as *const _ as *mut c_void;
        let c = unsafe {
            fmi3InstantiateCoSimulation(
                name.as_ptr(),
                token.as_ptr(),
                ptr::null(),
                false,
                false,
                false,
                false,
                ptr::null(),
                0,
                env,
                Some(capture3),
                ptr::null(),
            )
        };
        assert!(!c.is_null());
        Fmu3 { c, log }
    }

    /// fmi3SetFloat64 of `values`, then initialisation: its status and the messages.
    fn warnings_of(&mut self, values: &[(u32, f64)]) -> (i32, Vec<String>) {
        use magpipe::fmi3::*;
        unsafe {
            assert_eq!(fmi3Reset(self.c), 0);
            self.log.borrow_mut().clear();
            for (r, x) in values {
                assert_eq!(fmi3SetFloat64(self.c, r, 1, x, 1), 0);
            }
            assert_eq!(fmi3EnterInitializationMode(self.c, false, 0.0, 0.0, false, 0.0), 0);
            let s = fmi3ExitInitializationMode(self.c);
            (s, self.log.borrow().iter().map(|(_, m)| m.clone()).collect())
        }
    }
}

impl Drop for Fmu3 {
    fn drop(&mut self) {
        unsafe { magpipe::fmi3::fmi3FreeInstance(self.c) }
    }
}

#[test]
fn plausibility_hints_carry_the_numbers_and_the_same_words_on_every_fmu() {
    let (mut regular, mut physical) = (Fmu::logged("hints"), Fmu::logged_physical("hints"));
    let (mut regular3, mut physical3) = (Fmu3::new(INSTANTIATION_TOKEN), Fmu3::new(PHYSICAL_INSTANTIATION_TOKEN));
    let degrees = "alpha = 45 rad is more than 2 pi: did you mean degrees? (45 degrees = 0.785 rad)";
    let millitesla = "(Ba is in tesla: 10 mT would be Ba = 0.01)";
    for (values, words) in [(vec![(vr::ALPHA, 45.0)], degrees), (vec![(vr::BA, 10.0)], millitesla)] {
        let as2 = |(s, m): (i32, Vec<String>)| (s as fmi2Status, m);
        let seen = [
            warnings_of(&mut regular, &values),
            warnings_of(&mut physical, &values),
            as2(regular3.warnings_of(&values)),
            as2(physical3.warnings_of(&values)),
        ];
        for (k, (status, messages)) in seen.iter().enumerate() {
            assert_eq!(*status, WARNING, "FMU {k}: {messages:?}");
            assert!(messages.len() == 1 && messages[0].contains(words), "FMU {k}: {messages:?}");
        }
    }
    // The hints only where the value looks like the other unit.
    for values in [vec![(vr::ALPHA, 6.0)], vec![(vr::ALPHA, -6.0)], vec![(vr::BA, 0.05)]] {
        assert_eq!(warnings_of(&mut regular, &values), (OK, vec![]), "{values:?}");
        assert_eq!(warnings_of(&mut physical, &values), (OK, vec![]), "{values:?}");
    }
    // Ba = 0.5 T is P = 121, beyond the validated 100, and tesla is right: no millitesla hint.
    let (s, m) = warnings_of(&mut regular, &[(vr::BA, 0.5)]);
    assert!(s == WARNING && m.len() == 1 && m[0].contains("P = 120.6793057005") && !m[0].contains("mT"), "{m:?}");
    // MagPipePhysical: a pipe of the default section 0.1 m long, and diameters typed in mm.
    let (s, m) = warnings_of(&mut physical, &[(vr::L, 0.1)]);
    assert!(s == WARNING && m == ["L / outer_diameter = 0.1 / 0.0157 = 6.369 is below 10: the slender-beam model is not valid for so short or thick a pipe; the results are computed but not verified"], "{m:?}");
    let mm = [(vr::L, 0.3), (vr::OUTER_DIAMETER, 6.0), (vr::INNER_DIAMETER, 3.0)];
    let (s, m) = warnings_of(&mut physical, &mm);
    assert!(s == WARNING && m.len() == 1, "{m:?}");
    assert!(
        m[0].starts_with("L / outer_diameter = 0.3 / 6 = 0.05 is below 10")
            && m[0].ends_with("(the diameters are in metres: 6 mm would be outer_diameter = 0.006)"),
        "{m:?}"
    );
    assert_eq!(physical3.warnings_of(&mm), (1, m));
    // A pipe 10 outer diameters long is slender enough.
    assert_eq!(warnings_of(&mut physical, &[(vr::L, 0.157)]), (OK, vec![]));
}

#[test]
fn warnings_come_once_per_excursion_at_the_steps_that_use_the_inputs() {
    let mut f = Fmu::logged("steps");
    f.init();
    let mut statuses = Vec::new();
    for (alpha, v) in [(45.0, 1.0), (45.0, 1.0), (44.0, 25.0), (1.0, 25.0), (1.0, 2.0), (90.0, 2.0)] {
        assert_eq!(f.set_real(&[vr::ALPHA, vr::V], &[alpha, v]), OK, "a set call never warns");
        statuses.push(f.step(0.01));
    }
    assert_eq!(statuses, [WARNING, OK, WARNING, OK, OK, WARNING]);
    let m: Vec<String> = f.take_messages().into_iter().map(|(_, m)| m).collect();
    assert_eq!(
        m,
        [
            "alpha = 45 rad is more than 2 pi: did you mean degrees? (45 degrees = 0.785 rad)",
            "v = 25 is outside the validated range [0, 20]; the results are computed but not verified there",
            "alpha = 90 rad is more than 2 pi: did you mean degrees? (90 degrees = 1.571 rad)",
        ]
    );
}

#[test]
fn model_exchange_warns_at_the_completed_integrator_step() {
    let log = Box::new(Log::default());
    let cb = callbacks(&log);
    let (name, guid) = (CString::new("me").unwrap(), CString::new(magpipe::fmu::variables::GUID).unwrap());
    let c = unsafe { fmi2Instantiate(name.as_ptr(), fmi2Type_fmi2ModelExchange, guid.as_ptr(), ptr::null(), &cb, 0, 0) };
    assert!(!c.is_null());
    let (mut enter, mut terminate) = (0, 0);
    let statuses = unsafe {
        assert_eq!(fmi2SetReal(c, &vr::BA, 1, &0.5), OK);
        assert_eq!(fmi2SetReal(c, &vr::P_PER_BA, 1, &10.0), OK);
        assert_eq!((fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2EnterInitializationMode(c)), (OK, OK));
        assert_eq!(fmi2ExitInitializationMode(c), OK, "P = 5 with the final P_per_Ba");
        let mut info: fmi2EventInfo = std::mem::zeroed();
        assert_eq!((fmi2NewDiscreteStates(c, &mut info), fmi2EnterContinuousTimeMode(c)), (OK, OK));
        assert_eq!(fmi2SetReal(c, &vr::V, 1, &-2.0), OK);
        let a = fmi2CompletedIntegratorStep(c, 1, &mut enter, &mut terminate);
        let b = fmi2CompletedIntegratorStep(c, 1, &mut enter, &mut terminate);
        fmi2FreeInstance(c);
        [a, b]
    };
    assert_eq!(statuses, [WARNING, OK]);
    assert_eq!((enter, terminate), (0, 0));
    let m = log.messages.borrow();
    assert!(
        m.len() == 1 && m[0].1.starts_with("v = -2 is outside the validated range [0, 20] (a negative v is an aspirating pipe"),
        "{m:?}"
    );
}

#[test]
fn target_accuracy_beyond_the_largest_n_is_a_warning_with_the_n_and_the_errors() {
    let mut f = Fmu::logged("accuracy");
    let values = [(vr::V, 3.0), (vr::BA, 10.0 / start::P_PER_BA), (vr::ALPHA, FRAC_PI_3)];
    for (r, x) in values.iter().chain(&[(vr::TARGET_ACCURACY, 1e-12)]) {
        assert_eq!(f.set_real(&[*r], &[*x]), OK);
    }
    assert_eq!((f.setup(), f.enter_init(), f.exit_init()), (OK, OK, WARNING));
    let m = f.take_messages();
    assert_eq!(m.len(), 1, "{m:?}");
    let text = &m[0].1;
    assert!(
        text.starts_with(
            "target_accuracy = 1e-12 cannot be met: N = 24, the most modes target_accuracy chooses, reaches estimated relative errors of "
        ),
        "{text}"
    );
    assert!(text.ends_with("; the simulation runs with N = 24"), "{text}");
    // The errors it names are the estimate's, far above the target and finite.
    let number = |after: &str| text.split(after).nth(1).and_then(|r| r.split(' ').next()).unwrap().parse::<f64>().unwrap();
    let vcr = number("relative errors of ");
    assert!(vcr > 1e-12 && vcr < 1e-3, "{text}");
    let mut modes = 0;
    assert_eq!(unsafe { fmi2GetInteger(f.c, &vr::MODES_USED, 1, &mut modes) }, OK);
    assert_eq!(modes, 24);
    // A target the model meets is no warning.
    assert_eq!(f.reset(), OK);
    for (r, x) in values.iter().chain(&[(vr::TARGET_ACCURACY, 1e-3)]) {
        assert_eq!(f.set_real(&[*r], &[*x]), OK);
    }
    f.init();
    assert!(f.take_messages().is_empty());
}
