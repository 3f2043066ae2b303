//! Where an analysis output cannot be computed, the simulation goes on: initialisation and
//! steps succeed, the output reads its documented unknown value (-1 for critical_velocity, the
//! error estimates, instability and stable_equilibria; 0 for stability_margin), with one warning
//! naming it. The scene: S = 2, P = 40, alpha = 175 degrees, v = 8.76 above v_cr = 6.88, where
//! the unstable branch past v_cr ends at a fold and the branch search finds no equilibrium.

mod fmu_common;

use fmu_common::*;
use magpipe::fmu::variables::vr;

fn scene(initial_state: i32) -> Fmu {
    let mut f = Fmu::logged("unknown");
    assert_eq!(f.set_integer(&[vr::S, vr::INITIAL_STATE], &[2, initial_state]), OK);
    let ba = 40.0 / 241.358611401;
    assert_eq!(f.set_real(&[vr::V, vr::BA, vr::ALPHA], &[8.758385229192298, ba, 175f64.to_radians()]), OK);
    assert_eq!(f.setup(), OK);
    assert_eq!(f.enter_init(), OK);
    f
}

#[test]
fn initialisation_above_v_cr_without_an_equilibrium_starts_where_the_branch_ends() {
    let mut f = scene(1);
    let status = f.exit_init();
    assert_ne!(status, ERROR, "{:?}", f.take_messages());

    // The pipe is at rest off equilibrium: it moves, and stepping works.
    let tip0 = f.real(vr::ETA1);
    for _ in 0..20 {
        assert_ne!(f.step(0.05), ERROR);
    }
    assert!(f.real(vr::ETA1).is_finite() && f.real(vr::ETA1) != tip0);
}

#[test]
fn outputs_that_cannot_be_computed_read_their_unknown_value_with_a_warning() {
    let mut f = scene(0);
    assert_ne!(f.exit_init(), ERROR);
    f.take_messages();
    let (status, values) = f.get_real(&[vr::STABILITY_MARGIN, vr::TIP_ERROR, vr::CRITICAL_VELOCITY, vr::CRITICAL_VELOCITY_ERROR]);
    let messages = f.take_messages();
    eprintln!("{values:?} {messages:?}");
    assert_eq!(status, WARNING, "{messages:?}");
    // v_cr is known (the path up to it is fine), the equilibrium at v is not.
    assert!((values[2] - 6.882).abs() < 1e-2, "critical_velocity {}", values[2]);
    assert_eq!(values[0], 0.0, "stability_margin reads 0");
    assert_eq!(values[1], -1.0, "tip_error reads -1, never 0");
    assert!(values[3] >= 0.0, "critical_velocity_error is known: {}", values[3]);
    assert!(
        messages.iter().any(|(s, m)| *s == WARNING && m.contains("stability_margin reads 0") && m.contains("v = 8.758")),
        "{messages:?}"
    );
    assert!(messages.iter().any(|(s, m)| *s == WARNING && m.contains("tip_error") && m.contains("-1 (unknown)")), "{messages:?}");
    // Asked again at the same inputs: the same values, no second warning.
    let (_, again) = f.get_real(&[vr::STABILITY_MARGIN, vr::TIP_ERROR]);
    assert_eq!(again, values[..2].to_vec());
    assert!(f.take_messages().iter().all(|(s, _)| *s != WARNING));
    // The simulation goes on.
    for _ in 0..10 {
        assert_ne!(f.step(0.05), ERROR);
    }
}

/// Beyond the |P| where the branch search is complete (SEARCH_VERIFIED_P = 20),
/// `stable_equilibria` reads -1 with fmi2OK (a documented limit, not a failure) and one logSolver
/// line per excursion naming it; back within it, a count again.
#[test]
fn stable_equilibria_beyond_the_verified_search_reads_unknown_with_one_line() {
    let mut f = Fmu::logged("uncounted");
    assert_eq!(f.set_real(&[vr::V, vr::BA, vr::ALPHA], &[2.0, 40.0 / magpipe::fmu::variables::start::P_PER_BA, 2.0]), OK);
    assert_eq!(f.set_debug_logging(true, &["logSolver"]), OK);
    f.init();
    f.take_messages();
    let read = |f: &mut Fmu| {
        let mut k = 0;
        let status = unsafe { magpipe::fmi2::fmi2GetInteger(f.raw(), &vr::STABLE_EQUILIBRIA, 1, &mut k) };
        (status, k)
    };
    assert_eq!(read(&mut f), (OK, -1));
    let lines: Vec<String> = f.take_messages().into_iter().map(|(_, m)| m).filter(|m| m.contains("stable_equilibria")).collect();
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert!(lines[0].starts_with("stable_equilibria reads -1 (unknown) at v = 2, Ba = 0.165728"), "{lines:?}");
    assert!(lines[0].contains("only for |P| <= 20"), "{lines:?}");
    // The same excursion: no second line.
    assert_eq!(f.step(0.01), OK);
    assert_eq!(read(&mut f), (OK, -1));
    assert!(f.take_messages().iter().all(|(_, m)| !m.contains("stable_equilibria")));
    // Back within the range: a count.
    assert_eq!(f.set_real(&[vr::BA], &[10.0 / magpipe::fmu::variables::start::P_PER_BA]), OK);
    assert_eq!(f.step(0.01), OK);
    let (status, k) = read(&mut f);
    assert!(status == OK && k >= 1, "{status} {k}");
}
