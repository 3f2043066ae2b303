//! Replays the cargo-fuzz corpora through the same harness as the fuzz targets, on
//! the stable toolchain: every committed seed (`fuzz/seeds/<target>/`) and every kept case
//! (`fuzz/regressions/<target>/`: inputs the fuzzer found, crashes fixed since) of
//! `deserialize_state` and `call_sequence` must keep every invariant of tests/fuzz_harness.
//!
//! `MAGPIPE_BLESS=1 cargo test --test fuzz_regressions` rewrites the seed corpora (serialized
//! states of a few instances, each raw and wrapped; recordings of seeded call sequences).

mod fmu_common;
mod fuzz_harness;

use std::fs;
use std::path::{Path, PathBuf};

use fmu_common::*;
use fuzz_harness::*;
use magpipe::fmu::variables::vr;

fn dir(kind: &str, target: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz").join(kind).join(target)
}

/// The files of a corpus directory, sorted by name.
fn corpus(kind: &str, target: &str) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = fs::read_dir(dir(kind, target))
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.path()).filter(|p| p.is_file()).collect::<Vec<_>>())
        .unwrap_or_default()
        .into_iter()
        .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), fs::read(&p).unwrap()))
        .collect();
    files.sort();
    files
}

/// Serialized states of a few instances, for the `deserialize_state` seeds.
fn seed_states() -> Vec<(&'static str, Vec<u8>)> {
    let mut out = Vec::new();
    let (_f, stepped) = stepped_with_state();
    out.push(("stepped", stepped));
    let mut f = Fmu::new("seed");
    let (s, h) = f.get_state();
    assert_eq!(s, OK);
    out.push(("instantiated", f.serialize(h)));
    f.init();
    let (s, h) = f.get_state();
    assert_eq!(s, OK);
    out.push(("initialised", f.serialize(h)));
    let mut f = Fmu::new("seed");
    assert_eq!(f.set_integer(&[vr::N, vr::SOLVER], &[1, 1]), OK);
    f.init();
    assert_eq!(f.step(0.02), OK);
    let (s, h) = f.get_state();
    assert_eq!(s, OK);
    out.push(("n1_rk4", f.serialize(h)));
    out
}

/// The seeds of `call_sequence`: recordings of seeded sequences of 40 calls.
const SEQUENCE_SEEDS: [u64; 6] = [1, 2, 3, 4, 5, 6];

fn bless() -> bool {
    std::env::var_os("MAGPIPE_BLESS").is_some()
}

fn write_seeds(target: &str, seeds: &[(String, Vec<u8>)]) {
    let d = dir("seeds", target);
    fs::create_dir_all(&d).unwrap();
    for (name, bytes) in seeds {
        fs::write(d.join(name), bytes).unwrap();
    }
}

#[test]
fn deserialize_state_seeds_are_accepted_states() {
    if bless() {
        let mut seeds = Vec::new();
        for (name, bytes) in seed_states() {
            let [raw, wrapped] = state_inputs(&bytes);
            seeds.push((format!("{name}_raw"), raw));
            seeds.push((format!("{name}_wrapped"), wrapped));
        }
        write_seeds("deserialize_state", &seeds);
    }
    let seeds = corpus("seeds", "deserialize_state");
    assert!(seeds.len() >= 8, "fuzz/seeds/deserialize_state has {} files (MAGPIPE_BLESS=1 writes them)", seeds.len());
    // A seed that no longer decodes (a new state format) starts the fuzzer from nothing.
    for (name, bytes) in &seeds {
        assert_eq!(
            deserialize_state(bytes),
            OK,
            "seed {name} is refused: MAGPIPE_BLESS=1 cargo test --test fuzz_regressions rewrites the seeds"
        );
    }
}

#[test]
fn call_sequence_seeds_replay_their_recordings() {
    if bless() {
        let seeds: Vec<(String, Vec<u8>)> =
            SEQUENCE_SEEDS.iter().map(|&k| (format!("recorded_seed{k}"), recorded_sequence(k, 40).1)).collect();
        write_seeds("call_sequence", &seeds);
    }
    let seeds = corpus("seeds", "call_sequence");
    assert!(seeds.len() >= SEQUENCE_SEEDS.len(), "fuzz/seeds/call_sequence has {} files (MAGPIPE_BLESS=1 writes them)", seeds.len());
    for (name, bytes) in &seeds {
        let stats = call_sequence(bytes);
        assert!(stats.calls >= 40, "seed {name}: {stats:?}");
    }
    // The byte decoder replays a recording call for call: the same calls and statuses.
    for k in SEQUENCE_SEEDS {
        let (recorded, bytes) = recorded_sequence(k, 40);
        let replayed = call_sequence(&bytes);
        assert_eq!(format!("{recorded:?}"), format!("{replayed:?}"), "seed {k}");
        assert!(recorded.by_status[OK as usize] > 0 && recorded.by_status[ERROR as usize] > 0, "seed {k}: {recorded:?}");
    }
}

#[test]
fn deserialize_state_regressions_keep_every_invariant() {
    let cases = corpus("regressions", "deserialize_state");
    assert!(!cases.is_empty(), "no regression cases in fuzz/regressions/deserialize_state");
    let mut accepted = 0;
    for (name, bytes) in &cases {
        eprintln!("deserialize_state {name} ({} bytes)", bytes.len());
        accepted += (deserialize_state(bytes) == OK) as usize;
    }
    eprintln!("{} cases, {accepted} accepted", cases.len());
}

#[test]
fn call_sequence_regressions_keep_every_invariant() {
    let cases = corpus("regressions", "call_sequence");
    assert!(!cases.is_empty(), "no regression cases in fuzz/regressions/call_sequence");
    for (name, bytes) in &cases {
        eprintln!("call_sequence {name} ({} bytes)", bytes.len());
        let stats = call_sequence(bytes);
        assert_eq!(stats.sequences, 1, "{name}");
    }
}

/// Arbitrary bytes (not from the fuzzer) through both harnesses: the empty input, zeros, ones.
#[test]
fn trivial_inputs_keep_every_invariant() {
    for data in [&[][..], &[0u8; 64][..], &[0xffu8; 300][..], &[1u8][..]] {
        assert_eq!(deserialize_state(data), ERROR, "{data:?}");
        let stats = call_sequence(data);
        assert_eq!(stats.sequences, 1);
        assert!(stats.calls < 8 * MAX_CALLS, "{stats:?}");
    }
}

/// A checksummed state with T0 = 2.9e-92 s (fuzz/regressions/deserialize_state/timeout-c786b8b0...),
/// below the declared min = 1e-9 of T0, from which a 0.01 s step would be some 3e89 time units:
/// refused by fmi2DeSerializeFMUstate, as T0 below its min is by fmi2SetReal.
#[test]
fn t0_below_its_declared_min_is_refused() {
    let bytes = fs::read(dir("regressions", "deserialize_state").join("timeout-c786b8b0ed3a0e9119d2e909a13b66cc742d812f")).unwrap();
    let snapshot = magpipe::fmu::state::decode(&state_bytes(&bytes)).expect("well-formed and checksummed");
    assert!(snapshot.params.t0 > 0.0 && snapshot.params.t0 < 1e-90, "{}", snapshot.params.t0);
    assert_eq!(deserialize_state(&bytes), ERROR);
    let mut f = Fmu::new("t0");
    for (t0, expect) in [(2.9e-92, ERROR), (5e-324, ERROR), (0.99e-9, ERROR), (1e-9, OK), (0.95, OK)] {
        assert_eq!(f.reset(), OK);
        assert_eq!(f.set_real(&[vr::T0], &[t0]), expect, "T0 = {t0}");
    }
}
