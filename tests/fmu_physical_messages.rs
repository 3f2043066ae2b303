//! Every message of MagPipePhysical.fmu speaks its own variables and units: a set of scenes
//! (flow speeds and fields outside the validated ranges and beyond what the model accepts,
//! `initial_state = 1` past the critical flow speed, pipes that cannot exist or are too short,
//! analyses that fail, a target accuracy that cannot be met, the reduced rungs past their
//! validity, a step beyond its work limit), run with every log category on, and not one of the
//! messages they log names MagPipe's flow velocity v, its magnetic load P, its critical_velocity
//! or the derivatives of it as the user's quantity. The validated ranges of the pipe are stated
//! at initialisation in m/s and T, equal to the ones computed here from the paper's eq. 20, 35,
//! 36 written out.

mod fmu_common;

use std::f64::consts::{FRAC_PI_3, PI};

use fmu_common::*;
use magpipe::fmi2::ffi::fmi2Status;
use magpipe::fmu::variables::vr;

/// MagPipe's names that MagPipePhysical has not, or that are not its user's quantities (its v
/// is an output calculated from U; no message needs it: they say U).
const MAGPIPE_ONLY: [&str; 7] = ["v", "P", "critical_velocity", "critical_velocity_error", "dvcr_dBa", "dvcr_dalpha", "v_cr"];
/// MagPipe's rates, as its messages write them.
const MAGPIPE_RATES: [&str; 4] = ["dv/dt", "dv/dtau", "dP/dtau", "dP/dt"];

/// The MagPipe-only names a message uses (words of letters, digits and `_`; `U_per_v` is one).
fn magpipe_names(m: &str) -> Vec<String> {
    let mut found: Vec<String> =
        m.split(|c: char| !(c.is_ascii_alphanumeric() || c == '_')).filter(|w| MAGPIPE_ONLY.contains(w)).map(String::from).collect();
    found.extend(MAGPIPE_RATES.iter().filter(|r| m.contains(*r)).map(|r| r.to_string()));
    found
}

/// The default pipe's U per v and P per Ba, from the paper's eq. 35, 36 and 20 (docs/fmu.md).
fn default_scales() -> (f64, f64) {
    let (length, d_o, d_i, e0, psi, rho_f, br): (f64, f64, f64, f64, f64, f64, f64) = (0.47, 15.7e-3, 6.3e-3, 3.868e6, 0.02, 1000.0, 0.024);
    let e = e0 * (2.5 * psi / (1.0 - 1.35 * psi)).exp();
    let (area, inertia) = (PI / 4.0 * (d_o * d_o - d_i * d_i), PI / 64.0 * (d_o.powi(4) - d_i.powi(4)));
    let big_m = rho_f * PI / 4.0 * d_i * d_i;
    let u_per_v = 1.0 / (length * (big_m / (e * inertia)).sqrt());
    let p_per_ba = area * length * length * br / (e * inertia * 1.256_637_062_12e-6);
    (u_per_v, p_per_ba)
}

/// A logged MagPipePhysical instance with every category on.
fn instance() -> Fmu {
    let mut f = Fmu::logged_physical("messages");
    assert_eq!(f.set_debug_logging(true, &[]), OK);
    f
}

/// Set reals, then initialise; the status of fmi2ExitInitializationMode.
fn init(f: &mut Fmu, reals: &[(u32, f64)], integers: &[(u32, i32)]) -> fmi2Status {
    for &(r, x) in reals {
        assert_eq!(f.set_real(&[r], &[x]), OK, "set {r} = {x}");
    }
    for &(r, x) in integers {
        assert_eq!(f.set_integer(&[r], &[x]), OK, "set {r} = {x}");
    }
    assert_eq!(f.setup(), OK);
    assert_eq!(f.enter_init(), OK);
    f.exit_init()
}

/// Every analysis output read once.
fn read_everything(f: &mut Fmu) {
    let reals = [
        vr::CRITICAL_FLOW_SPEED,
        vr::CRITICAL_FLOW_SPEED_ERROR,
        vr::DUCR_DBA,
        vr::DUCR_DALPHA,
        vr::STABILITY_MARGIN,
        vr::TIP_ERROR,
        vr::V,
        vr::U_PER_V,
        vr::TIP_Y,
    ];
    f.get_real(&reals);
    let mut k = [0i32; 2];
    unsafe { magpipe::fmi2::fmi2GetInteger(f.c, [vr::INSTABILITY, vr::STABLE_EQUILIBRIA].as_ptr(), 2, k.as_mut_ptr()) };
}

#[test]
fn no_message_of_the_physical_fmu_names_magpipes_variables() {
    let (u_per_v, p_per_ba) = default_scales();
    let mut all: Vec<(String, fmi2Status, String)> = Vec::new();
    let mut keep = |scene: &str, f: &mut Fmu| all.extend(f.take_messages().into_iter().map(|(s, m)| (scene.to_string(), s, m)));

    // U and Ba outside the validated ranges, at initialisation and in steps; an aspirating pipe.
    let mut f = instance();
    assert_eq!(init(&mut f, &[(vr::U, 30.0), (vr::BA, 2.0)], &[]), WARNING);
    read_everything(&mut f);
    for (u, ba) in [(35.0, 0.01), (5.0, 0.01), (-1.0, 0.01), (5.0, 0.01)] {
        assert_eq!(f.set_real(&[vr::U, vr::BA], &[u, ba]), OK);
        assert_ne!(f.step(0.01), ERROR);
    }
    keep("out of range", &mut f);
    let mut f = instance();
    assert_eq!(init(&mut f, &[(vr::BA, 10.0)], &[]), WARNING);
    keep("millitesla", &mut f);

    // Beyond what the model accepts: at initialisation, after it, and a ramp.
    let mut f = instance();
    assert_eq!(init(&mut f, &[(vr::U, 200.0)], &[]), ERROR);
    keep("U = 200 m/s", &mut f);
    for (r, x) in [(vr::U, 500.0), (vr::BA, 200.0)] {
        assert_eq!(f.reset(), OK);
        f.init();
        assert_eq!(f.set_real(&[r], &[x]), ERROR);
        keep("refused after initialisation", &mut f);
    }
    assert_eq!(f.reset(), OK);
    f.init();
    assert_eq!(f.set_input_derivative(vr::U, 1e9), ERROR);
    assert_eq!(f.reset(), OK);
    f.init();
    assert_eq!(f.set_input_derivative(vr::BA, 1e9), ERROR);
    keep("ramps", &mut f);

    // initial_state = 1 past the critical flow speed (the README's scene in SI units).
    let mut f = instance();
    let readme = [(vr::U, 10.0 * u_per_v), (vr::BA, 10.0 / p_per_ba), (vr::ALPHA, FRAC_PI_3), (vr::INITIAL_PERTURBATION, 1e-3)];
    assert_eq!(init(&mut f, &readme, &[(vr::INITIAL_STATE, 1)]), OK);
    read_everything(&mut f);
    assert_eq!(f.step(0.05), OK);
    keep("initial_state = 1 past critical_flow_speed", &mut f);

    // Pipes that cannot exist, a pipe too short for a slender beam.
    for pipe in [
        &[(vr::INNER_DIAMETER, 0.02)][..],
        &[(vr::L, 10.0)],
        &[(vr::KELVIN_VOIGT_COEFFICIENT, 20.0)],
        &[(vr::L, 1e-3), (vr::KELVIN_VOIGT_COEFFICIENT, 0.0), (vr::COIL_TIME_CONSTANT, 10.0)],
        &[(vr::L, 0.3), (vr::OUTER_DIAMETER, 6.0), (vr::INNER_DIAMETER, 3.0)],
    ] {
        let mut f = instance();
        init(&mut f, pipe, &[]);
        keep("bad pipe", &mut f);
    }
    let mut f = instance();
    assert_eq!(f.set_real(&[vr::PARTICLE_VOLUME_FRACTION], &[0.8]), ERROR);
    assert_eq!(f.set_real(&[vr::CRITICAL_VELOCITY], &[1.0]), ERROR);
    keep("bad property", &mut f);

    // Failed analyses: S = 2, P = 40, alpha = 175 degrees at v = 8.76, past the critical speed,
    // where the branch search finds no equilibrium (tests/fmu_analysis_failures.rs), in SI.
    for initial_state in [0, 1] {
        let mut f = instance();
        let scene = [(vr::U, 8.758385229192298 * u_per_v), (vr::BA, 40.0 / p_per_ba), (vr::ALPHA, 175f64.to_radians())];
        assert_ne!(init(&mut f, &scene, &[(vr::S, 2), (vr::INITIAL_STATE, initial_state)]), ERROR);
        read_everything(&mut f);
        for _ in 0..3 {
            assert_ne!(f.step(0.05), ERROR);
            read_everything(&mut f);
        }
        keep("failed analysis", &mut f);
    }

    // A target accuracy beyond the largest N; the field off (stable up to the end of the scan).
    let mut f = instance();
    assert_eq!(init(&mut f, &[(vr::TARGET_ACCURACY, 1e-12), (vr::U, 3.0)], &[]), WARNING);
    read_everything(&mut f);
    keep("target_accuracy", &mut f);

    // The reduced rungs past their validity, and model = auto switching.
    for (model, u) in [(3, 10.0 * u_per_v), (2, 10.0 * u_per_v), (4, 3.0)] {
        let mut f = instance();
        let field = [(vr::U, 3.0), (vr::BA, 10.0 / p_per_ba), (vr::ALPHA, FRAC_PI_3)];
        assert_ne!(init(&mut f, &field, &[(vr::MODEL, model), (vr::INITIAL_STATE, 1)]), ERROR);
        assert_eq!(f.set_real(&[vr::U], &[u]), OK);
        for _ in 0..5 {
            assert_ne!(f.step(0.05), ERROR);
        }
        keep("reduced rungs", &mut f);
    }

    // A step beyond its work limit (fmi2Discard).
    let mut f = instance();
    assert_eq!(init(&mut f, &[(vr::U, 12.0), (vr::INITIAL_PERTURBATION, 0.5)], &[(vr::MAX_RHS_PER_STEP, 10)]), OK);
    assert_eq!(f.step(1.0), DISCARD);
    keep("work limit", &mut f);

    let bad: Vec<_> = all.iter().filter(|(_, _, m)| !magpipe_names(m).is_empty()).collect();
    assert!(
        bad.is_empty(),
        "messages naming MagPipe's variables:\n{}",
        bad.iter().map(|(s, _, m)| format!("{s}: {m}")).collect::<Vec<_>>().join("\n")
    );
    if std::env::var_os("MAGPIPE_SHOW").is_some() {
        all.iter().for_each(|(s, st, m)| eprintln!("{s} [{st}] {m}"));
    }
    let count = |status: fmi2Status| all.iter().filter(|(_, s, _)| *s == status).count();
    eprintln!("{} messages: {} OK, {} warnings, {} errors", all.len(), count(OK), count(WARNING), count(ERROR));
    assert!(all.len() > 100 && count(WARNING) >= 10 && count(ERROR) >= 8, "{} messages", all.len());
    let has = |words: &str| all.iter().any(|(_, _, m)| m.contains(words));
    // Numbers as the messages show them (six digits).
    let shown = |x: f64| format!("{}", magpipe::model::params::Num(format!("{x:.5e}").parse::<f64>().unwrap()));
    let (u_max, ba_max) = (shown(20.0 * u_per_v), shown(100.0 / p_per_ba));
    assert_eq!((u_max.as_str(), ba_max.as_str()), ("26.2137", "1.72634"));
    // What the scenes are about is said, in the pipe's units.
    for words in [
        &format!("U = 30 m/s is outside the validated range [0, {u_max}] m/s of this pipe")[..],
        &format!("Ba = 2 T is outside the validated |Ba| <= {ba_max} T of this pipe"),
        "stable_equilibria reads -1 (unknown) at U = 30 m/s, Ba = 2 T",
        "the branch search is verified to find every stable equilibrium only for |Ba| <= 0.345268 T of this pipe (20 / P_per_Ba; Ba = 2 T)",
        "(Ba is in tesla: 10 mT would be Ba = 0.01)",
        "a negative U is an aspirating pipe",
        "U = 200 rejected: beyond |U| <= 131.069 m/s (100 U_per_v)",
        "Ba = 200 rejected: beyond |Ba| <= 172.634 T (1e4 / P_per_Ba)",
        "dU/dt = 1000000000 rejected: beyond |dU/dt|",
        "dBa/dt = 1000000000 rejected: beyond |dBa/dt|",
        "critical_flow_speed is below U",
        "the bore lies inside the wall",
        "L / outer_diameter = 0.3 / 6 = 0.05 is below 10",
        "stability_margin reads 0 (unknown)",
        "target_accuracy = 1e-12 cannot be met",
        "critical_flow_speed",
        "work limit reached",
    ] {
        assert!(has(words), "no message says {words:?}");
    }
    // The validated ranges of the pipe at initialisation, in m/s and T: 20 U_per_v, 20 / P_per_Ba.
    let ranges: Vec<&String> = all.iter().map(|(_, _, m)| m).filter(|m| m.starts_with("this pipe: U_per_v = ")).collect();
    assert!(!ranges.is_empty());
    let default_range = format!("the model is validated for U in [0, {u_max}] m/s and |Ba| <= {ba_max} T");
    assert!(ranges.iter().any(|m| m.contains(&default_range)), "{default_range} in {ranges:?}");
}

/// The checker itself: it finds MagPipe's names as words, not inside MagPipePhysical's.
#[test]
fn the_checker_finds_magpipes_names_as_words() {
    assert_eq!(magpipe_names("v = 3 is outside [0, 20]"), ["v"]);
    assert_eq!(magpipe_names("at v = 1, P = 2, alpha = 3"), ["v", "P"]);
    assert_eq!(magpipe_names("critical_velocity_error (x)"), ["critical_velocity_error"]);
    assert_eq!(magpipe_names("dP/dtau = 3"), ["dP/dtau", "dP/dt"]);
    assert!(magpipe_names("U = 3 m/s (100 U_per_v), P_per_Ba = 241 per tesla, dUcr_dBa, critical_flow_speed = 9 m/s").is_empty());
}
