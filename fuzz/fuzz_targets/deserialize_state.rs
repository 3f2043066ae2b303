//! Arbitrary bytes into fmi2DeSerializeFMUstate on an initialised instance (issue 7 (a)); if
//! accepted, fmi2SetFMUstate, a step and fmi2GetReal give finite values or a clean error
//! status. The harness is `deserialize_state` in tests/fuzz_harness/mod.rs, shared with the
//! regression replay (tests/fuzz_regressions.rs).
#![no_main]

#[path = "../../tests/fmu_common/mod.rs"]
mod fmu_common;
#[path = "../../tests/fuzz_harness/mod.rs"]
mod fuzz_harness;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    fuzz_harness::deserialize_state(data);
});
