//! The general magnetisation through the FMU's C functions (docs/fmu.md, parameters
//! `magnetisation_segments`, `segment_end[k]`, `magnetisation[k]`, `magnetisation_angle[k]`):
//! the paper's S as a special case, FMU states with a pattern, and every bad combination
//! refused with fmi2Error and a message that names the variable.

mod fmu_common;

use std::f64::consts::PI;

use fmu_common::*;
use magpipe::fmu::variables::{start, vr};

/// Set a pattern: `magnetisation_segments = segments.len()`, then each (end, strength, angle).
fn set_pattern(f: &mut Fmu, segments: &[(f64, f64, f64)]) {
    assert_eq!(f.set_integer(&[vr::MAGNETISATION_SEGMENTS], &[segments.len() as i32]), OK);
    for (k, &(end, m, phi)) in segments.iter().enumerate() {
        let k = k as u32;
        assert_eq!(
            f.set_real(&[vr::SEGMENT_END_FIRST + k, vr::MAGNETISATION_FIRST + k, vr::MAGNETISATION_ANGLE_FIRST + k], &[end, m, phi]),
            OK
        );
    }
}

/// The paper's limit-cycle loads with a small start offset (flutter grows).
fn limit_cycle_inputs(f: &mut Fmu) {
    assert_eq!(f.set_real(&[vr::V, vr::BA, vr::ALPHA, vr::INITIAL_PERTURBATION], &[10.0, 10.0 / start::P_PER_BA, PI / 3.0, 1e-2]), OK);
}

/// The pattern (+1, -1, +1) on equal segments runs bit for bit as S = 3, every output after
/// every step (the core builds the same quadrature and the same node values); entries past
/// `magnetisation_segments` are ignored.
#[test]
fn pattern_of_three_alternating_segments_is_s_3() {
    let mut s3 = Fmu::new("S3");
    limit_cycle_inputs(&mut s3);
    assert_eq!(s3.set_integer(&[vr::S], &[3]), OK);
    s3.init();
    let mut pattern = Fmu::new("pattern");
    limit_cycle_inputs(&mut pattern);
    set_pattern(&mut pattern, &[(1.0 / 3.0, 1.0, 0.0), (2.0 / 3.0, -1.0, 0.0), (1.0, 1.0, 0.0)]);
    // Ignored: past the count, and S.
    assert_eq!(pattern.set_real(&[vr::SEGMENT_END_FIRST + 3, vr::MAGNETISATION_FIRST + 3], &[0.2, -7.0]), OK);
    assert_eq!(pattern.set_integer(&[vr::S], &[5]), OK);
    pattern.init();
    let (a, b) = (s3.run_bits(100, 0.05), pattern.run_bits(100, 0.05));
    assert_eq!(a, b);
    // Not vacuous: S = 1 differs.
    let mut s1 = Fmu::new("S1");
    limit_cycle_inputs(&mut s1);
    s1.init();
    assert_ne!(s1.run_bits(100, 0.05), a);
}

/// A run with an unequal pattern with directions continues bit for bit from a serialized FMU
/// state in a fresh instance (the pattern is part of the state's parameters).
#[test]
fn pattern_survives_a_serialized_state() {
    let segments = [(0.25, 1.2, 0.3), (0.8, -0.5, -1.0), (1.0, 2.0, 0.0)];
    let mut f = Fmu::new("pattern");
    limit_cycle_inputs(&mut f);
    set_pattern(&mut f, &segments);
    f.init();
    f.run_bits(20, 0.05);
    let (s, h) = f.get_state();
    assert_eq!(s, OK);
    let bytes = f.serialize(h);
    let ahead = f.run_bits(20, 0.05);
    let mut g = Fmu::new("restored");
    g.init();
    let (s, h) = g.deserialize(&bytes);
    assert_eq!(s, OK);
    assert_eq!(g.set_state(h), OK);
    g.time = f.time - 20.0 * 0.05;
    assert_eq!(g.run_bits(20, 0.05), ahead);
}

/// What one bad case sets before initialisation, and the words its error message must contain.
struct Case {
    what: &'static str,
    count: i32,
    reals: Vec<(u32, f64)>,
    /// The set itself is refused (else fmi2ExitInitializationMode is).
    at_set: bool,
    words: &'static str,
}

/// Every rule: a value that is bad by itself is refused by fmi2SetReal / fmi2SetInteger; a
/// combination (the ends, which are set one at a time) by fmi2ExitInitializationMode. Each is
/// fmi2Error with a message naming the variable and the rule, and the instance is usable after
/// fmi2Reset.
#[test]
fn bad_patterns_are_refused_with_a_message() {
    let end = |k: u32| vr::SEGMENT_END_FIRST + k - 1;
    let strength = |k: u32| vr::MAGNETISATION_FIRST + k - 1;
    let angle = |k: u32| vr::MAGNETISATION_ANGLE_FIRST + k - 1;
    let case = |what, count, reals: Vec<(u32, f64)>, at_set, words| Case { what, count, reals, at_set, words };
    let cases = [
        case("17 segments", 17, vec![], true, "magnetisation_segments = 17 rejected: must be in [0, 16]"),
        case("-1 segments", -1, vec![], true, "magnetisation_segments = -1 rejected: must be in [0, 16]"),
        case("end 0", 1, vec![(end(1), 0.0)], true, "segment_end[1] = 0 rejected: must be > 0"),
        case("end past 1", 2, vec![(end(2), 1.5)], true, "segment_end[2] = 1.5 rejected: must be in [0, 1]"),
        case("end NaN", 2, vec![(end(1), f64::NAN)], true, "segment_end[1] = NaN rejected: not a finite number"),
        case("strength inf", 1, vec![(strength(1), f64::INFINITY)], true, "magnetisation[1] = inf rejected: not a finite number"),
        case("strength 11", 2, vec![(strength(2), 11.0)], true, "magnetisation[2] = 11 rejected: must be in [-10, 10]"),
        case("angle NaN", 2, vec![(angle(2), f64::NAN)], true, "magnetisation_angle[2] = NaN rejected: not a finite number"),
        case("angle 2000", 2, vec![(angle(16), 2000.0)], true, "magnetisation_angle[16] = 2000 rejected: must be in [-1000, 1000]"),
        case(
            "the default ends 1, 1",
            2,
            vec![],
            false,
            "segment_end[2] = 1 rejected: must be above the previous end 1: the ends must increase (magnetisation_segments = 2)",
        ),
        case(
            "ends decreasing",
            3,
            vec![(end(1), 0.5), (end(2), 0.4), (end(3), 1.0)],
            false,
            "segment_end[2] = 0.4 rejected: must be above the previous end 0.5: the ends must increase (magnetisation_segments = 3)",
        ),
        case(
            "last end not 1",
            2,
            vec![(end(1), 0.5), (end(2), 0.9)],
            false,
            "segment_end[2] = 0.9 rejected: must be 1: the last segment ends at the free end (magnetisation_segments = 2)",
        ),
        case(
            "a segment shorter than 1e-6",
            3,
            vec![(end(1), 0.5), (end(2), 0.5 + 1e-7), (end(3), 1.0)],
            false,
            "segment_end[2] = 0.5000001 rejected: is less than 1e-6 past the previous end 0.5: too short a segment (magnetisation_segments = 3)",
        ),
    ];
    let mut f = Fmu::logged("bad");
    for c in &cases {
        assert_eq!(f.reset(), OK);
        f.take_messages();
        let mut refused = f.set_integer(&[vr::MAGNETISATION_SEGMENTS], &[c.count]) == ERROR;
        for &(r, x) in &c.reals {
            refused |= f.set_real(&[r], &[x]) == ERROR;
        }
        assert_eq!(refused, c.at_set, "{}: refused by a set", c.what);
        if !c.at_set {
            assert_eq!(f.setup(), OK);
            assert_eq!(f.enter_init(), OK);
            assert_eq!(f.exit_init(), ERROR, "{}", c.what);
        }
        let text: Vec<String> = f.take_messages().into_iter().map(|(_, m)| m).collect();
        assert!(text.iter().any(|m| m.contains(c.words)), "{}: {text:?} lacks {:?}", c.what, c.words);
        // Usable after a reset.
        assert_eq!(f.reset(), OK);
        limit_cycle_inputs(&mut f);
        f.init();
        assert_eq!(f.step(0.05), OK, "{}", c.what);
    }
    // The bounds themselves are accepted.
    assert_eq!(f.reset(), OK);
    set_pattern(&mut f, &[(1e-6, 10.0, -1000.0), (1.0, -10.0, 1000.0)]);
    f.init();
    assert_eq!(f.step(0.01), OK);
}
