//! The fuzzer's bytes decoded into a sequence of FMI calls with arbitrary arguments against one
//! instance (issue 7 (b)), with the invariants of tests/fmu_fuzz_calls.rs. The decoder and the
//! checks are `call_sequence` in tests/fuzz_harness/mod.rs, shared with the seeded test and the
//! regression replay (tests/fuzz_regressions.rs).
#![no_main]

#[path = "../../tests/fmu_common/mod.rs"]
mod fmu_common;
#[path = "../../tests/fuzz_harness/mod.rs"]
mod fuzz_harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    fuzz_harness::call_sequence(data);
});
