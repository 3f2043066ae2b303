//! The call generator and invariant checks of the C-boundary fuzzing, shared by the
//! seeded test `tests/fmu_fuzz_calls.rs`, the cargo-fuzz targets in `fuzz/fuzz_targets/` and
//! the replay of their regression corpus, `tests/fuzz_regressions.rs` (each includes this file
//! as a module, next to `fmu_common`).
//!
//! The generator draws every choice (which call, which instance pointer, value references,
//! sizes, values) from an [`Rng`]: either a seeded xorshift64* stream (the deterministic test)
//! or the fuzzer's input bytes, read as a stream of choices ([`Rng::from_bytes`]), so that
//! libFuzzer's byte mutations become mutations of the call sequence. [`Rng::recording`] runs the
//! seeded stream and writes down the bytes that replay it: the seed corpus of `call_sequence`.
//!
//! A quarter of the sequences drive MagPipePhysical instances (the same library under its GUID
//! and instantiation token) with their own variables: the flow speed U, the pipe's properties
//! (plausible values near the default pipe, and any others), the calculated parameters and
//! the outputs in m/s; their reset check compares with a fresh MagPipePhysical instance.
//!
//! Invariants checked on every call: the status is a valid fmi2Status, no panic happened inside
//! the FMU (a panic hook counts them, even the ones `catch_unwind` turns into fmi2Error; under
//! cargo-fuzz, libfuzzer-sys's own hook aborts on them first), every fmi2GetReal (and Model
//! Exchange array read) that returns fmi2OK/fmi2Warning gives finite values and writes nothing
//! past its size, and an instance that returned fmi2Error accepts fmi2Reset and then reproduces
//! a fresh instance's outputs bit-identically.
#![allow(dead_code)]

use std::cell::Cell;
use std::ffi::CString;
use std::ptr;
use std::sync::OnceLock;

use crate::fmu_common::*;
use magpipe::fmi2::ffi::*;
use magpipe::fmi2::*;
use magpipe::fmu::state::{self, HEADER_LEN};
use magpipe::fmu::variables::{vr, GUID, PHYSICAL_GUID};
use magpipe::fmu::Phase;

// ----- the source of choices --------------------------------------------------------------------

/// Where the generator's choices come from.
pub enum Rng {
    /// xorshift64* (Vigna): tiny, deterministic, good enough to pick calls and arguments.
    Xorshift(u64),
    /// The same stream, with the bytes that make [`Rng::Bytes`] replay it written down.
    Recording(u64, Vec<u8>),
    /// A fuzzer's input: `below(n)` reads one byte (two if n > 256), `next` reads eight; past
    /// the end every byte reads as zero and [`Rng::exhausted`] is true.
    Bytes(Vec<u8>, usize),
}

pub fn xorshift(x: &mut u64) -> u64 {
    *x ^= *x >> 12;
    *x ^= *x << 25;
    *x ^= *x >> 27;
    x.wrapping_mul(0x2545_f491_4f6c_dd1d)
}

/// How many input bytes `below(n)` reads.
pub fn width(n: usize) -> usize {
    if n <= 1 << 8 {
        1
    } else if n <= 1 << 16 {
        2
    } else {
        8
    }
}

impl Rng {
    pub fn new(seed: u64) -> Rng {
        // splitmix64 of the seed: distinct, non-zero states for consecutive seeds.
        let mut z = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        Rng::Xorshift((z ^ (z >> 31)) | 1)
    }
    pub fn recording(seed: u64) -> Rng {
        match Rng::new(seed) {
            Rng::Xorshift(x) => Rng::Recording(x, Vec::new()),
            _ => unreachable!(),
        }
    }
    pub fn from_bytes(data: &[u8]) -> Rng {
        Rng::Bytes(data.to_vec(), 0)
    }
    /// All input bytes read (never true for the seeded streams).
    pub fn exhausted(&self) -> bool {
        matches!(self, Rng::Bytes(d, pos) if *pos >= d.len())
    }
    /// The bytes written down by a recording.
    pub fn recorded(&self) -> &[u8] {
        match self {
            Rng::Recording(_, log) => log,
            _ => &[],
        }
    }
    /// `k` input bytes, little-endian.
    fn take(data: &[u8], pos: &mut usize, k: usize) -> u64 {
        let v = (0..k).rev().fold(0u64, |acc, i| (acc << 8) | data.get(*pos + i).copied().unwrap_or(0) as u64);
        *pos += k;
        v
    }
    pub fn next(&mut self) -> u64 {
        match self {
            Rng::Xorshift(x) => xorshift(x),
            Rng::Recording(x, log) => {
                let v = xorshift(x);
                log.extend_from_slice(&v.to_le_bytes());
                v
            }
            Rng::Bytes(d, pos) => Rng::take(d, pos, 8),
        }
    }
    pub fn below(&mut self, n: usize) -> usize {
        match self {
            Rng::Xorshift(x) => (xorshift(x) % n as u64) as usize,
            Rng::Recording(x, log) => {
                let v = (xorshift(x) % n as u64) as usize;
                log.extend_from_slice(&v.to_le_bytes()[..width(n)]);
                v
            }
            Rng::Bytes(d, pos) => (Rng::take(d, pos, width(n)) % n as u64) as usize,
        }
    }
    pub fn chance(&mut self, one_in: usize) -> bool {
        self.below(one_in) == 0
    }
    pub fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.below(xs.len())]
    }
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

// ----- panic detection -------------------------------------------------------------------------

thread_local! {
    static PANICS: Cell<usize> = const { Cell::new(0) };
}

/// Count panics on this thread (the FMU's `catch_unwind` hides them behind fmi2Error).
pub fn install_panic_counter() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            PANICS.with(|p| p.set(p.get() + 1));
            default(info);
        }));
    });
}

pub fn panics() -> usize {
    PANICS.with(|p| p.get())
}

// ----- the fuzzed instance ---------------------------------------------------------------------

pub fn is_status(s: fmi2Status) -> bool {
    (fmi2Status_fmi2OK..=fmi2Status_fmi2Pending).contains(&s)
}

/// Instantiate a co-simulation (or Model Exchange) instance with the given logger.
pub fn instantiate(ty: fmi2Type, cb: Option<&fmi2CallbackFunctions>) -> fmi2Component {
    instantiate_variant(ty, cb, false)
}

/// The GUID of MagPipe (`physical` false) or MagPipePhysical.
pub fn guid_of(physical: bool) -> &'static str {
    if physical {
        PHYSICAL_GUID
    } else {
        GUID
    }
}

/// Instantiate MagPipe or (`physical`) MagPipePhysical with the given logger.
pub fn instantiate_variant(ty: fmi2Type, cb: Option<&fmi2CallbackFunctions>, physical: bool) -> fmi2Component {
    let name = CString::new("fuzz").unwrap();
    let guid = CString::new(guid_of(physical)).unwrap();
    let cb = cb.map_or(ptr::null(), |c| c as *const _);
    unsafe { fmi2Instantiate(name.as_ptr(), ty, guid.as_ptr(), ptr::null(), cb, 0, 0) }
}

/// The outputs the reference run compares: all of them (`full`), or all but the critical
/// velocity and the stability margin, whose eigenvalue sweep on a fresh instance took some
/// 90 % of the fuzz targets' time under ASan (the seeded test compares them). MagPipePhysical's
/// critical output is critical_flow_speed, and it has v as an output.
pub fn reference_vrs(full: bool, physical: bool) -> Vec<u32> {
    let mut v = output_vrs();
    if physical {
        v.iter_mut().filter(|r| **r == vr::CRITICAL_VELOCITY).for_each(|r| *r = vr::CRITICAL_FLOW_SPEED);
        v.push(vr::V);
    }
    if !full {
        v.retain(|&r| r != vr::CRITICAL_VELOCITY && r != vr::CRITICAL_FLOW_SPEED && r != vr::STABILITY_MARGIN);
    }
    v
}

/// The reference run: setup, init, three steps of 0.01 s (one if not `full`: the steps were
/// most of what was left of the fuzz targets' time), the outputs of `reference_vrs(full)` (as
/// bits).
pub fn reference_run(c: fmi2Component, full: bool) -> Result<Vec<u64>, String> {
    reference_run_of(c, full, false)
}

/// [`reference_run`] of a MagPipe or (`physical`) MagPipePhysical instance.
pub fn reference_run_of(c: fmi2Component, full: bool, physical: bool) -> Result<Vec<u64>, String> {
    unsafe {
        let check = |what: &str, s: fmi2Status| if s == OK { Ok(()) } else { Err(format!("{what} returned {s}")) };
        check("fmi2SetupExperiment", fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0))?;
        check("fmi2EnterInitializationMode", fmi2EnterInitializationMode(c))?;
        check("fmi2ExitInitializationMode", fmi2ExitInitializationMode(c))?;
        let mut t = 0.0;
        for _ in 0..if full { 3 } else { 1 } {
            check("fmi2DoStep", fmi2DoStep(c, t, 0.01, 0))?;
            t += 0.01;
        }
        let vrs = reference_vrs(full, physical);
        let mut out = vec![f64::NAN; vrs.len()];
        check("fmi2GetReal", fmi2GetReal(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()))?;
        Ok(out.iter().map(|x| x.to_bits()).collect())
    }
}

pub fn fresh_reference(full: bool, physical: bool) -> Vec<u64> {
    let c = instantiate_variant(fmi2Type_fmi2CoSimulation, None, physical);
    let r = reference_run_of(c, full, physical).expect("reference run of a fresh instance");
    unsafe { fmi2FreeInstance(c) };
    r
}

/// MagPipePhysical's own Real value references (its input U, the pipe, the calculated U_per_v,
/// the outputs in m/s).
pub const PHYSICAL_REAL_VRS: [u32; 17] = [
    vr::U,
    vr::L,
    vr::OUTER_DIAMETER,
    vr::INNER_DIAMETER,
    vr::MATRIX_YOUNGS_MODULUS,
    vr::PARTICLE_VOLUME_FRACTION,
    vr::MATRIX_DENSITY,
    vr::PARTICLE_DENSITY,
    vr::COMPOSITE_REMANENCE,
    vr::KELVIN_VOIGT_COEFFICIENT,
    vr::FLUID_DENSITY,
    vr::GRAVITY,
    vr::U_PER_V,
    vr::CRITICAL_FLOW_SPEED,
    vr::CRITICAL_FLOW_SPEED_ERROR,
    vr::DUCR_DBA,
    vr::DUCR_DALPHA,
];

/// Real value references of MagPipe or (`physical`) MagPipePhysical: every valid one and some
/// invalid ones (MagPipePhysical's list holds MagPipe's, some of which it has not).
pub fn real_vrs_of(physical: bool) -> Vec<u32> {
    let mut v = real_vrs();
    if physical {
        v.extend(PHYSICAL_REAL_VRS);
    }
    v
}

/// Real value references: every valid one and some invalid ones.
pub fn real_vrs() -> Vec<u32> {
    let mut v = vec![
        vr::V,
        vr::BA,
        vr::ALPHA,
        vr::BETA,
        vr::GAMMA,
        vr::MU,
        vr::P_PER_BA,
        vr::T0,
        vr::L,
        vr::TOLERANCE,
        vr::RK4_STEP,
        vr::INITIAL_PERTURBATION,
        vr::COIL_TIME_CONSTANT,
        vr::SEGMENT_END_FIRST,
        vr::SEGMENT_END_FIRST + 1,
        vr::MAGNETISATION_FIRST,
        vr::MAGNETISATION_FIRST + 15,
        vr::MAGNETISATION_ANGLE_FIRST,
    ];
    v.extend(output_vrs());
    v.extend([vr::Q_FIRST, vr::Q_FIRST + 2, vr::P_FIRST, vr::DER_Q_FIRST, vr::DER_P_FIRST + 1]);
    v.extend([3, 9, 99, 107, 199, 221, 321, 1000, 1033, 4033, 9999, u32::MAX, vr::S, vr::FLOW_IMPULSE]);
    v
}

pub const INT_VRS: [u32; 14] = [
    vr::S,
    vr::MAGNETISATION_SEGMENTS,
    vr::N,
    vr::MODEL,
    vr::SOLVER,
    vr::NODES_PER_PANEL,
    vr::INITIAL_STATE,
    vr::BUCKLING_SIDE,
    vr::INSTABILITY,
    vr::STABLE_EQUILIBRIA,
    vr::V,
    26,
    999,
    u32::MAX,
];

pub fn weird_real(rng: &mut Rng) -> f64 {
    match rng.below(4) {
        0 => rng.pick(&[
            0.0,
            -0.0,
            1.0,
            -1.0,
            0.5,
            3.0,
            10.0,
            1e-300,
            5e-324,
            1e300,
            -1e300,
            f64::MAX,
            f64::MIN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
            -f64::NAN,
        ]),
        1 => f64::from_bits(rng.next()),
        _ => rng.uniform(-20.0, 20.0),
    }
}

/// A plausible value for a Real variable (so that sequences get past the checks often); the
/// pipe's properties within a factor of 1.5 of the default pipe's (docs/fmu.md).
pub fn plausible_real(rng: &mut Rng, r: u32) -> f64 {
    use magpipe::fmu::variables::{PipeParameter, PipeParameters};
    if let Some(var) = PipeParameter::from_vr(r) {
        return match var {
            PipeParameter::CompositeRemanence => rng.uniform(-0.2, 0.2),
            PipeParameter::Gravity => rng.uniform(-10.0, 10.0),
            PipeParameter::ParticleVolumeFraction => rng.uniform(0.0, 0.3),
            _ => PipeParameters::default().real(var) * rng.uniform(1.0 / 1.5, 1.5),
        };
    }
    match r {
        vr::U => rng.uniform(0.0, 16.0),
        vr::V => rng.uniform(0.0, 12.0),
        vr::BA => rng.uniform(-0.06, 0.06),
        vr::ALPHA => rng.uniform(-4.0, 4.0),
        vr::TOLERANCE => rng.pick(&[1e-4, 1e-6, 1e-8]),
        vr::RK4_STEP => rng.pick(&[0.005, 0.01, 0.02]),
        vr::INITIAL_PERTURBATION => rng.uniform(-0.1, 0.1),
        vr::COIL_TIME_CONSTANT => rng.pick(&[0.0, 0.01, 0.1]),
        vr::T0 => rng.uniform(0.5, 2.0),
        vr::L => rng.uniform(0.1, 1.0),
        // Segment ends that are sometimes increasing to 1, sometimes not.
        r if (vr::SEGMENT_END_FIRST..vr::SEGMENT_END_FIRST + 16).contains(&r) => rng.pick(&[0.3, 0.5, 0.7, 1.0]),
        r if (vr::MAGNETISATION_FIRST..vr::MAGNETISATION_FIRST + 16).contains(&r) => rng.uniform(-2.0, 2.0),
        r if (vr::MAGNETISATION_ANGLE_FIRST..vr::MAGNETISATION_ANGLE_FIRST + 16).contains(&r) => rng.uniform(-4.0, 4.0),
        _ => weird_real(rng),
    }
}

/// Integer values: mostly in range and cheap (N <= 4), sometimes anything.
pub fn int_value(rng: &mut Rng, r: u32) -> i32 {
    if rng.chance(3) {
        let any = rng.next() as i32;
        return rng.pick(&[0, -1, 1, 2, 5, 33, 65, 100, i32::MIN, i32::MAX, any]);
    }
    match r {
        vr::S => rng.pick(&[1, 2, 3]),
        vr::MAGNETISATION_SEGMENTS => rng.pick(&[0, 0, 1, 2]),
        vr::N => rng.pick(&[1, 2, 3, 4]),
        vr::MODEL => rng.below(4) as i32,
        vr::SOLVER => rng.below(5) as i32,
        vr::NODES_PER_PANEL => rng.pick(&[0, 4, 8]),
        vr::INITIAL_STATE => rng.below(2) as i32,
        vr::BUCKLING_SIDE => rng.pick(&[1, -1]),
        _ => rng.next() as i32,
    }
}

/// Step sizes: sensible ones (bounded run time per call) and bad ones.
pub fn step_size(rng: &mut Rng) -> f64 {
    rng.pick(&[0.0, 1e-9, 1e-3, 0.01, 0.02, 0.05, -0.0, -0.01, -1e300, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, f64::MAX])
}

/// Mutations of a serialized state.
pub fn corrupt(rng: &mut Rng, good: &[u8]) -> Vec<u8> {
    let mut b = good.to_vec();
    match rng.below(7) {
        0 => {
            // A few random byte flips.
            for _ in 0..1 + rng.below(4) {
                let i = rng.below(b.len());
                b[i] ^= 1 + rng.below(255) as u8;
            }
        }
        1 => b.truncate(rng.below(good.len())),
        2 => b.extend((0..1 + rng.below(16)).map(|_| rng.next() as u8)),
        3 => b = (0..rng.below(200)).map(|_| rng.next() as u8).collect(),
        4 | 5 => {
            // Flip payload bytes and fix the length and checksum: the decoder and the value
            // checks see it.
            let mut payload = b[HEADER_LEN..].to_vec();
            for _ in 0..1 + rng.below(3) {
                if payload.is_empty() {
                    break;
                }
                let i = rng.below(payload.len());
                payload[i] = rng.next() as u8;
            }
            if rng.chance(4) {
                payload.truncate(rng.below(payload.len() + 1));
            }
            b = envelope(&payload);
        }
        _ => {
            // Header only, with a huge declared length.
            b.truncate(HEADER_LEN);
            b[12..20].copy_from_slice(&u64::MAX.to_le_bytes());
        }
    }
    b
}

/// A header (magic, version, length, checksum) around `payload`.
pub fn envelope(payload: &[u8]) -> Vec<u8> {
    let mut b = state::MAGIC.to_vec();
    b.extend_from_slice(&state::VERSION.to_le_bytes());
    b.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    b.extend_from_slice(&state::checksum(payload).to_le_bytes());
    b.extend_from_slice(payload);
    b
}

/// A well-formed state whose values were tampered with (a crafted buffer, valid checksum).
pub fn crafted(rng: &mut Rng, good: &[u8]) -> Vec<u8> {
    let mut s = state::decode(good).expect("a state the FMU serialized decodes");
    let x = weird_real(rng);
    match rng.below(10) {
        0 => s.time = x,
        1 => s.params.modes = int_value(rng, vr::N),
        2 => s.inputs.v = x,
        3 => s.rates.dv_dt = x,
        4 => s.params.t0 = x,
        5 => {
            s.phase = rng.pick(&[
                Phase::Instantiated,
                Phase::InitializationMode,
                Phase::StepComplete,
                Phase::StepFailed,
                Phase::Terminated,
                Phase::EventMode,
                Phase::ContinuousTimeMode,
                Phase::Error,
            ])
        }
        _ => {
            if let Some(sim) = s.sim.as_mut() {
                match rng.below(8) {
                    0 => sim.tau = x,
                    1 => {
                        let n = sim.y.len();
                        if n > 0 {
                            sim.y[rng.below(n)] = x;
                        }
                    }
                    2 => sim.y.truncate(rng.below(sim.y.len() + 1)),
                    3 => sim.integrator.h_next = x,
                    4 => sim.analysis.static_q = (0..rng.below(6)).map(|_| weird_real(rng)).collect(),
                    5 => {
                        sim.analysis.critical_velocity = x;
                        sim.analysis.stability_margin = weird_real(rng);
                    }
                    6 => sim.field = (x, weird_real(rng)),
                    _ => sim.loads.v_rate = x,
                }
            } else if rng.chance(2) {
                s.params.segments = int_value(rng, vr::S);
            } else {
                // A pattern, checked when the state's instance is initialised.
                s.params.magnetisation_segments = int_value(rng, vr::MAGNETISATION_SEGMENTS);
                s.params.segment_end[rng.below(16)] = x;
                s.params.magnetisation[rng.below(16)] = weird_real(rng);
            }
        }
    }
    state::encode(&s).expect("encode")
}

/// Statistics of a fuzz run.
#[derive(Debug, Default)]
pub struct Stats {
    pub sequences: usize,
    pub calls: usize,
    pub by_status: [usize; 6],
    pub resets_checked: usize,
    pub deserialize_refused: usize,
    pub deserialize_accepted: usize,
    /// Sequences on MagPipePhysical instances.
    pub physical: usize,
}

pub struct Fuzzer {
    rng: Rng,
    c: fmi2Component,
    ty: fmi2Type,
    time: f64,
    states: Vec<fmi2FMUstate>,
    good_bytes: Option<Vec<u8>>,
    reference: Vec<u64>,
    /// The reset check compares all outputs (else `reference_vrs(false, ..)`).
    full: bool,
    /// The instances are MagPipePhysical's.
    physical: bool,
    stats: Stats,
    trace: Vec<String>,
    /// A block of memory that is not a component (a "wrong instance pointer").
    foreign: Box<[u64; 64]>,
    /// `one_call` picks among the first `ops` calls.
    ops: usize,
    /// An FMI 3.0 co-simulation instance beside the FMI 2.0 one (the byte-driven calls).
    c3: *mut std::ffi::c_void,
    states3: Vec<*mut std::ffi::c_void>,
}

impl Fuzzer {
    fn fail(&self, why: String) -> ! {
        let tail: Vec<&String> = self.trace.iter().rev().take(40).collect::<Vec<_>>().into_iter().rev().collect();
        panic!("{why}\nlast calls:\n  {}", tail.iter().map(|s| s.as_str()).collect::<Vec<_>>().join("\n  "));
    }

    /// Record a call's status and check the invariants common to all calls.
    fn status(&mut self, what: String, s: fmi2Status, panics_before: usize) -> fmi2Status {
        self.stats.calls += 1;
        self.trace.push(format!("{what} -> {s}"));
        if !is_status(s) {
            self.fail(format!("{what} returned {s}, not an fmi2Status"));
        }
        self.stats.by_status[s as usize] += 1;
        if panics() != panics_before {
            self.fail(format!("{what} panicked inside the FMU (returned {s})"));
        }
        if s == ERROR && self.ty == fmi2Type_fmi2CoSimulation && self.rng.chance(5) {
            self.check_reset_recovers();
        }
        s
    }

    /// After fmi2Error: fmi2Reset, then the reference run gives a fresh instance's outputs.
    fn check_reset_recovers(&mut self) {
        let p = panics();
        let s = unsafe { fmi2Reset(self.c) };
        if s != OK {
            self.fail(format!("fmi2Reset after fmi2Error returned {s}"));
        }
        match reference_run_of(self.c, self.full, self.physical) {
            Ok(bits) if bits == self.reference => {}
            Ok(_) => self.fail("after fmi2Reset the reference run differs from a fresh instance's".into()),
            Err(e) => self.fail(format!("after fmi2Reset the reference run failed: {e}")),
        }
        if panics() != p {
            self.fail("panic during the reset check".into());
        }
        // Leave it as after fmi2Reset for the sequence to go on.
        assert_eq!(unsafe { fmi2Reset(self.c) }, OK);
        self.time = 0.0;
        self.stats.resets_checked += 1;
        self.trace.push("(reset check passed)".into());
    }

    fn component(&mut self) -> fmi2Component {
        match self.rng.below(60) {
            0 => ptr::null_mut(),
            1 => self.foreign.as_mut_ptr() as fmi2Component,
            _ => self.c,
        }
    }

    fn one_call(&mut self) {
        let p = panics();
        let c = self.component();
        let op = self.rng.below(self.ops);
        unsafe {
            match op {
                0 => {
                    // Re-instantiate (sometimes with bad arguments: NULL is returned, the old
                    // instance stays).
                    let name = CString::new("fuzz").unwrap();
                    let guid = CString::new(guid_of(self.physical)).unwrap();
                    let bad_guid = CString::new("{not-the-guid}").unwrap();
                    let ty =
                        self.rng.pick(&[fmi2Type_fmi2CoSimulation, fmi2Type_fmi2CoSimulation, fmi2Type_fmi2ModelExchange, 2, u32::MAX]);
                    let g = self.rng.pick(&[guid.as_ptr(), guid.as_ptr(), bad_guid.as_ptr(), ptr::null()]);
                    let n = if self.rng.chance(8) { ptr::null() } else { name.as_ptr() };
                    let new = fmi2Instantiate(n, ty, g, ptr::null(), ptr::null(), self.rng.below(2) as i32, self.rng.below(2) as i32);
                    let ok = !new.is_null();
                    let expect = ty == fmi2Type_fmi2CoSimulation || ty == fmi2Type_fmi2ModelExchange;
                    let expect = expect && g == guid.as_ptr() && !n.is_null();
                    if ok != expect {
                        self.fail(format!("fmi2Instantiate(type {ty}) returned {new:?}"));
                    }
                    self.trace.push(format!("fmi2Instantiate(type {ty}) -> {new:?}"));
                    self.stats.calls += 1;
                    if ok {
                        fmi2FreeInstance(self.c);
                        self.c = new;
                        self.ty = ty;
                        self.time = 0.0;
                        self.states.clear();
                    }
                    if panics() != p {
                        self.fail("fmi2Instantiate panicked".into());
                    }
                }
                1 => {
                    let tol_def = self.rng.below(2) as i32;
                    let tol = if self.rng.chance(2) { self.rng.pick(&[1e-6, 1e-4]) } else { weird_real(&mut self.rng) };
                    let start = if self.rng.chance(2) { 0.0 } else { weird_real(&mut self.rng) };
                    let stop_def = self.rng.below(2) as i32;
                    let stop = if self.rng.chance(2) { 100.0 } else { weird_real(&mut self.rng) };
                    let s = fmi2SetupExperiment(c, tol_def, tol, start, stop_def, stop);
                    if s == OK {
                        self.time = start;
                    }
                    self.status(format!("fmi2SetupExperiment({tol_def}, {tol}, {start}, {stop_def}, {stop})"), s, p);
                }
                2 => {
                    let s = fmi2EnterInitializationMode(c);
                    self.status("fmi2EnterInitializationMode".into(), s, p);
                }
                3 => {
                    let s = fmi2ExitInitializationMode(c);
                    self.status("fmi2ExitInitializationMode".into(), s, p);
                }
                4..=6 => {
                    let h = step_size(&mut self.rng);
                    let t = if self.rng.chance(6) { weird_real(&mut self.rng) } else { self.time };
                    let s = fmi2DoStep(c, t, h, self.rng.below(2) as i32);
                    if s == OK {
                        self.time = t + h;
                    }
                    self.status(format!("fmi2DoStep({t}, {h})"), s, p);
                }
                7 | 8 => {
                    let all = real_vrs_of(self.physical);
                    let n = self.rng.below(5);
                    let vrs: Vec<u32> = (0..n).map(|_| self.rng.pick(&all)).collect();
                    let vals: Vec<f64> = vrs
                        .iter()
                        .map(|&r| if self.rng.chance(3) { weird_real(&mut self.rng) } else { plausible_real(&mut self.rng, r) })
                        .collect();
                    let (vp, xp) = self.arrays(&vrs, &vals);
                    let s = fmi2SetReal(c, vp, n, xp);
                    self.status(format!("fmi2SetReal({vrs:?}, {vals:?}) [vr {vp:?}, value {xp:?}]"), s, p);
                }
                9..=11 => {
                    let all = real_vrs_of(self.physical);
                    let n = self.rng.below(6);
                    let vrs: Vec<u32> = (0..n).map(|_| self.rng.pick(&all)).collect();
                    // Canaries after the n values: nothing may be written there.
                    let mut out = vec![f64::from_bits(0x7ff4_dead_beef_0000); n + 4];
                    let vp = if n > 0 && self.rng.chance(20) { ptr::null() } else { vrs.as_ptr() };
                    let op = if n > 0 && self.rng.chance(20) { ptr::null_mut() } else { out.as_mut_ptr() };
                    let s = fmi2GetReal(c, vp, n, op);
                    let what = format!("fmi2GetReal({vrs:?}) = {:?}", &out[..n]);
                    if (s == OK || s == WARNING) && out[..n].iter().any(|x| !x.is_finite()) {
                        self.fail(format!("{what} returned {s} with a non-finite value"));
                    }
                    if out[n..].iter().any(|x| x.to_bits() != 0x7ff4_dead_beef_0000) {
                        self.fail(format!("{what} wrote past nvr"));
                    }
                    self.status(what, s, p);
                }
                12 => {
                    let n = self.rng.below(4);
                    let vrs: Vec<u32> = (0..n).map(|_| self.rng.pick(&INT_VRS)).collect();
                    let vals: Vec<i32> = vrs.iter().map(|&r| int_value(&mut self.rng, r)).collect();
                    let (vp, xp) = self.arrays(&vrs, &vals);
                    let s = fmi2SetInteger(c, vp, n, xp);
                    self.status(format!("fmi2SetInteger({vrs:?}, {vals:?})"), s, p);
                }
                13 => {
                    let n = self.rng.below(4);
                    let vrs: Vec<u32> = (0..n).map(|_| self.rng.pick(&INT_VRS)).collect();
                    let mut out = vec![0i32; n];
                    let s = fmi2GetInteger(c, vrs.as_ptr(), n, out.as_mut_ptr());
                    self.status(format!("fmi2GetInteger({vrs:?})"), s, p);
                    let mut b = vec![0 as fmi2Boolean; n];
                    let bvrs: Vec<u32> = vrs.iter().map(|_| self.rng.pick(&[vr::FLOW_IMPULSE, vr::V, 31])).collect();
                    let s = fmi2GetBoolean(c, bvrs.as_ptr(), n, b.as_mut_ptr());
                    self.status(format!("fmi2GetBoolean({bvrs:?})"), s, p);
                    let bv: Vec<fmi2Boolean> = bvrs.iter().map(|_| self.rng.pick(&[0, 1, 2, -1])).collect();
                    let s = fmi2SetBoolean(c, bvrs.as_ptr(), n, bv.as_ptr());
                    self.status(format!("fmi2SetBoolean({bvrs:?}, {bv:?})"), s, p);
                }
                14 => {
                    // Get a new state or update an existing one.
                    let mut slot: fmi2FMUstate =
                        if !self.states.is_empty() && self.rng.chance(3) { self.rng.pick(&self.states) } else { ptr::null_mut() };
                    let was = slot;
                    let arg = if self.rng.chance(30) { ptr::null_mut() } else { &mut slot as *mut _ };
                    let s = fmi2GetFMUstate(c, arg);
                    if s == OK && c == self.c && was.is_null() {
                        self.states.push(slot);
                    }
                    self.status(format!("fmi2GetFMUstate({was:?}) -> {slot:?}"), s, p);
                }
                15 => {
                    let h = self.state_handle();
                    let s = fmi2SetFMUstate(c, h);
                    if s == OK {
                        // The time is the state's: read it back through the status if possible.
                        let mut t = f64::NAN;
                        if fmi2GetRealStatus(self.c, fmi2StatusKind_fmi2LastSuccessfulTime, &mut t) == OK {
                            self.time = t;
                        }
                    }
                    self.status(format!("fmi2SetFMUstate({h:?})"), s, p);
                }
                16 => {
                    let mut h = self.state_handle();
                    let before = h;
                    let arg = if self.rng.chance(20) { ptr::null_mut() } else { &mut h as *mut _ };
                    let s = fmi2FreeFMUstate(c, arg);
                    if s == OK && c == self.c && !arg.is_null() {
                        self.states.retain(|&x| x != before);
                    }
                    self.status(format!("fmi2FreeFMUstate({before:?})"), s, p);
                }
                17 => {
                    let h = self.state_handle();
                    let mut size = 0usize;
                    let sp = if self.rng.chance(20) { ptr::null_mut() } else { &mut size as *mut usize };
                    let s = fmi2SerializedFMUstateSize(c, h, sp);
                    self.status(format!("fmi2SerializedFMUstateSize({h:?}) = {size}"), s, p);
                    if s == OK {
                        let short = self.rng.chance(5);
                        let n = if short { size.saturating_sub(1 + self.rng.below(size.max(1))) } else { size };
                        let mut buf = vec![0u8; n + 8];
                        let bp = if self.rng.chance(20) { ptr::null_mut() } else { buf.as_mut_ptr() as *mut fmi2Byte };
                        let p2 = panics();
                        let s = fmi2SerializeFMUstate(c, h, bp, n);
                        if s == OK {
                            if n < size {
                                self.fail(format!("fmi2SerializeFMUstate into {n} < {size} bytes returned OK"));
                            }
                            if buf[size..].iter().any(|&b| b != 0) {
                                self.fail("fmi2SerializeFMUstate wrote past the state size".into());
                            }
                            self.good_bytes = Some(buf[..size].to_vec());
                        }
                        self.status(format!("fmi2SerializeFMUstate({h:?}, {n} bytes)"), s, p2);
                    }
                }
                18 | 19 => {
                    let bytes = match &self.good_bytes {
                        Some(g) => {
                            let g = g.clone();
                            match self.rng.below(4) {
                                0 => g,
                                1 => crafted(&mut self.rng, &g),
                                _ => corrupt(&mut self.rng, &g),
                            }
                        }
                        None => (0..self.rng.below(64)).map(|_| self.rng.next() as u8).collect(),
                    };
                    let mut slot: fmi2FMUstate = ptr::null_mut();
                    let bp = if !bytes.is_empty() && self.rng.chance(30) { ptr::null() } else { bytes.as_ptr() as *const fmi2Byte };
                    let sp = if self.rng.chance(30) { ptr::null_mut() } else { &mut slot as *mut _ };
                    let s = fmi2DeSerializeFMUstate(c, bp, bytes.len(), sp);
                    if s == OK {
                        self.stats.deserialize_accepted += 1;
                        if c == self.c {
                            self.states.push(slot);
                        }
                    } else {
                        self.stats.deserialize_refused += 1;
                    }
                    self.status(format!("fmi2DeSerializeFMUstate({} bytes)", bytes.len()), s, p);
                }
                20 => {
                    let s = fmi2Reset(c);
                    if s == OK && c == self.c {
                        self.time = 0.0;
                    }
                    self.status("fmi2Reset".into(), s, p);
                }
                21 => {
                    let s = fmi2Terminate(c);
                    self.status("fmi2Terminate".into(), s, p);
                }
                22 => {
                    // Free and instantiate again (the stored states go with the instance).
                    fmi2FreeInstance(c);
                    if c == self.c {
                        self.c = instantiate_variant(fmi2Type_fmi2CoSimulation, None, self.physical);
                        self.ty = fmi2Type_fmi2CoSimulation;
                        self.time = 0.0;
                        self.states.clear();
                    }
                    self.stats.calls += 1;
                    self.trace.push("fmi2FreeInstance + fmi2Instantiate".into());
                    if panics() != p {
                        self.fail("fmi2FreeInstance panicked".into());
                    }
                }
                23 => {
                    // Status queries and input derivatives.
                    let mut t = 0.0;
                    let s = fmi2GetRealStatus(c, self.rng.pick(&[fmi2StatusKind_fmi2LastSuccessfulTime, 0, 7]), &mut t);
                    if (s == OK) && !t.is_finite() {
                        self.fail(format!("fmi2GetRealStatus returned OK with {t}"));
                    }
                    self.status("fmi2GetRealStatus".into(), s, p);
                    let mut b = 0;
                    let s = fmi2GetBooleanStatus(c, fmi2StatusKind_fmi2Terminated, &mut b);
                    self.status("fmi2GetBooleanStatus".into(), s, p);
                    let r = if self.physical {
                        self.rng.pick(&[vr::U, vr::V, vr::BA, vr::ALPHA, vr::BETA, 77])
                    } else {
                        self.rng.pick(&[vr::V, vr::BA, vr::ALPHA, vr::BETA, 77])
                    };
                    let order = self.rng.pick(&[1, 1, 0, 2, -1]);
                    let d = if self.rng.chance(2) { self.rng.uniform(-1.0, 1.0) } else { weird_real(&mut self.rng) };
                    let s = fmi2SetRealInputDerivatives(c, &r, 1, &order, &d);
                    self.status(format!("fmi2SetRealInputDerivatives({r}, {order}, {d})"), s, p);
                }
                _ => self.more_calls(op - SEEDED_OPS, c, p),
            }
        }
    }

    /// The calls only the byte-driven generator makes: Model Exchange, directional
    /// derivatives, strings, the remaining status functions.
    unsafe fn more_calls(&mut self, op: usize, c: fmi2Component, p: usize) {
        let nx = self.rng.pick(&[6, 6, 6, 0, 1, 2, 5, 7, 8, 12, 64]);
        unsafe {
            match op {
                0 => {
                    let t = if self.rng.chance(2) { self.time + self.rng.uniform(0.0, 0.05) } else { weird_real(&mut self.rng) };
                    let s = fmi2SetTime(c, t);
                    if s == OK {
                        self.time = t;
                    }
                    self.status(format!("fmi2SetTime({t})"), s, p);
                }
                1 => {
                    let x: Vec<f64> =
                        (0..nx).map(|_| if self.rng.chance(3) { weird_real(&mut self.rng) } else { self.rng.uniform(-0.5, 0.5) }).collect();
                    let xp = if nx > 0 && self.rng.chance(20) { ptr::null() } else { x.as_ptr() };
                    let s = fmi2SetContinuousStates(c, xp, nx);
                    self.status(format!("fmi2SetContinuousStates({x:?})"), s, p);
                }
                2 => self.read_array("fmi2GetContinuousStates", nx, p, |x, n| fmi2GetContinuousStates(c, x, n)),
                3 => self.read_array("fmi2GetDerivatives", nx, p, |x, n| fmi2GetDerivatives(c, x, n)),
                4 => self.read_array("fmi2GetNominalsOfContinuousStates", nx, p, |x, n| fmi2GetNominalsOfContinuousStates(c, x, n)),
                5 => {
                    let ni = self.rng.pick(&[0, 0, 1, 3]);
                    self.read_array("fmi2GetEventIndicators", ni, p, |x, n| fmi2GetEventIndicators(c, x, n));
                }
                6 => {
                    let s = fmi2EnterEventMode(c);
                    self.status("fmi2EnterEventMode".into(), s, p);
                    // SAFETY: fmi2EventInfo is integers and a double; all zero is a valid value.
                    let mut info: fmi2EventInfo = std::mem::zeroed();
                    let ip = if self.rng.chance(20) { ptr::null_mut() } else { &mut info as *mut _ };
                    let p2 = panics();
                    let s = fmi2NewDiscreteStates(c, ip);
                    self.status("fmi2NewDiscreteStates".into(), s, p2);
                }
                7 => {
                    let s = fmi2EnterContinuousTimeMode(c);
                    self.status("fmi2EnterContinuousTimeMode".into(), s, p);
                }
                8 => {
                    let (mut enter, mut term) = (7, 7);
                    let ep = if self.rng.chance(20) { ptr::null_mut() } else { &mut enter as *mut fmi2Boolean };
                    let tp = if self.rng.chance(20) { ptr::null_mut() } else { &mut term as *mut fmi2Boolean };
                    let s = fmi2CompletedIntegratorStep(c, self.rng.below(2) as i32, ep, tp);
                    self.status("fmi2CompletedIntegratorStep".into(), s, p);
                }
                9 => {
                    let all = real_vrs_of(self.physical);
                    let (nu, nk) = (self.rng.below(4), self.rng.below(4));
                    let unknowns: Vec<u32> = (0..nu).map(|_| self.rng.pick(&all)).collect();
                    let knowns: Vec<u32> = (0..nk).map(|_| self.rng.pick(&all)).collect();
                    let dv: Vec<f64> =
                        (0..nk).map(|_| if self.rng.chance(3) { weird_real(&mut self.rng) } else { self.rng.uniform(-1.0, 1.0) }).collect();
                    let moderate = dv.iter().all(|x| x.abs() <= 1e3);
                    let (kp, dp) = self.arrays(&knowns, &dv);
                    let what = format!("fmi2GetDirectionalDerivative({unknowns:?}, {knowns:?}, {dv:?})");
                    let up = unknowns.as_ptr();
                    let check = if moderate { what.clone() } else { String::new() };
                    self.read_array(&check, nu, p, |x, n| fmi2GetDirectionalDerivative(c, up, n, kp, nk, dp, x));
                    self.trace.push(what);
                }
                10 => {
                    // The string variables (there are none) and the other status kinds.
                    let r = self.rng.pick(&[0, 1, vr::V, u32::MAX]);
                    let n = self.rng.below(3);
                    let vrs = vec![r; n];
                    let mut strs: Vec<fmi2String> = vec![ptr::null(); n];
                    let s = fmi2GetString(c, vrs.as_ptr(), n, strs.as_mut_ptr());
                    self.status(format!("fmi2GetString({vrs:?})"), s, p);
                    let text = CString::new("fuzz").unwrap();
                    let strs: Vec<fmi2String> = vec![text.as_ptr(); n];
                    let p2 = panics();
                    let s = fmi2SetString(c, vrs.as_ptr(), n, strs.as_ptr());
                    self.status(format!("fmi2SetString({vrs:?})"), s, p2);
                    let kind = self.rng.pick(&[0, 1, 2, 3, 4, 9]);
                    let (mut st, mut i, mut sp) = (0, 0, ptr::null());
                    for (name, s) in [
                        ("fmi2GetStatus", fmi2GetStatus(c, kind, &mut st)),
                        ("fmi2GetIntegerStatus", fmi2GetIntegerStatus(c, kind, &mut i)),
                        ("fmi2GetStringStatus", fmi2GetStringStatus(c, kind, &mut sp)),
                        ("fmi2CancelStep", fmi2CancelStep(c)),
                    ] {
                        self.status(format!("{name}({kind})"), s, p2);
                    }
                }
                12..=15 => self.fmi3_call(op - 12, p),
                _ => {
                    let n = self.rng.below(3);
                    let vrs: Vec<u32> = (0..n).map(|_| self.rng.pick(&[vr::ETA1, vr::TIP_X, vr::V, 9999])).collect();
                    let orders: Vec<i32> = (0..n).map(|_| self.rng.pick(&[1, 0, 2, -1])).collect();
                    let mut out = vec![0.0; n];
                    let s = fmi2GetRealOutputDerivatives(c, vrs.as_ptr(), n, orders.as_ptr(), out.as_mut_ptr());
                    self.status(format!("fmi2GetRealOutputDerivatives({vrs:?}, {orders:?})"), s, p);
                    let cats = [CString::new("logAll").unwrap(), CString::new("nonsense").unwrap()];
                    let cp: Vec<fmi2String> = cats.iter().map(|s| s.as_ptr()).collect();
                    let nc = self.rng.below(3);
                    let p2 = panics();
                    let s = fmi2SetDebugLogging(c, self.rng.below(2) as i32, nc, cp.as_ptr());
                    self.status(format!("fmi2SetDebugLogging({nc} categories)"), s, p2);
                }
            }
        }
    }

    /// The FMI 3.0 calls, on the FMI 3.0 instance (sometimes NULL or the FMI 2.0 one): values
    /// with arrays and wrong sizes, the life cycle, FMU states, derivatives. Statuses must be
    /// FMI 3.0 ones, Float64 reads that succeed finite, nothing written past a buffer.
    unsafe fn fmi3_call(&mut self, op: usize, p: usize) {
        use magpipe::fmi3::*;
        let c = match self.rng.below(40) {
            0 => ptr::null_mut(),
            1 => self.c,
            _ => self.c3,
        };
        let mut vrs3 = vec![
            vr::V,
            vr::BA,
            vr::ALPHA,
            vr::BETA,
            vr::T0,
            vr::ETA1,
            vr::SHAPE_X_FIRST,
            vr::Q_FIRST,
            vr::DER_P_FIRST,
            900,
            9999,
            vr::N,
            vr::MODEL,
        ];
        if self.physical {
            vrs3.extend([vr::U, vr::INNER_DIAMETER, vr::U_PER_V, vr::CRITICAL_FLOW_SPEED]);
        }
        let status = |f: &mut Self, what: String, s: i32| {
            if !(0..=3).contains(&s) {
                f.fail(format!("{what} returned {s}, not an fmi3Status"));
            }
            f.status(what, s as fmi2Status, p);
        };
        unsafe {
            match op {
                0 => {
                    let n = self.rng.below(3);
                    let vrs: Vec<u32> = (0..n).map(|_| self.rng.pick(&vrs3)).collect();
                    let nv = self.rng.pick(&[n, n + 2, n + 20, 0, 42]);
                    const CANARY: u64 = 0x7ff4_dead_beef_0000;
                    let mut out = vec![f64::from_bits(CANARY); nv + 4];
                    let s = fmi3GetFloat64(c, vrs.as_ptr(), n, out.as_mut_ptr(), nv);
                    if (s == 0 || s == 1) && out[..nv].iter().any(|x| !x.is_finite()) {
                        self.fail(format!("fmi3GetFloat64({vrs:?}, {nv}) returned {s} with a non-finite value"));
                    }
                    if out[nv..].iter().any(|x| x.to_bits() != CANARY) {
                        self.fail(format!("fmi3GetFloat64({vrs:?}, {nv}) wrote past nValues"));
                    }
                    status(self, format!("fmi3GetFloat64({vrs:?}, {nv})"), s);
                    let vals: Vec<f64> = (0..nv).map(|_| weird_real(&mut self.rng)).collect();
                    let s = fmi3SetFloat64(c, vrs.as_ptr(), n, vals.as_ptr(), nv);
                    status(self, format!("fmi3SetFloat64({vrs:?}, {vals:?})"), s);
                    let r = self.rng.pick(&vrs3);
                    let x = self.rng.pick(&[0i64, 1, 3, -1, 40, i64::MAX, i64::MIN]);
                    let s = fmi3SetInt64(c, &r, 1, &x, 1);
                    status(self, format!("fmi3SetInt64({r}, {x})"), s);
                    let mut y = [0i32; 2];
                    let s = fmi3GetInt32(c, &r, 1, y.as_mut_ptr(), self.rng.pick(&[1, 2]));
                    status(self, format!("fmi3GetInt32({r})"), s);
                    let mut b = [false; 2];
                    let s = fmi3GetBoolean(c, &vr::FLOW_IMPULSE, 1, b.as_mut_ptr(), 1);
                    status(self, "fmi3GetBoolean(flow_impulse)".into(), s);
                }
                1 => {
                    let (mut e, mut t, mut r, mut last) = (false, false, false, 0.0);
                    let s = match self.rng.below(6) {
                        0 => fmi3EnterInitializationMode(c, self.rng.chance(2), weird_real(&mut self.rng), 0.0, false, 0.0),
                        1 => fmi3ExitInitializationMode(c),
                        2 | 3 => fmi3DoStep(c, last, step_size(&mut self.rng), false, &mut e, &mut t, &mut r, &mut last),
                        4 => fmi3Terminate(c),
                        _ => fmi3Reset(c),
                    };
                    if s == 0 && !last.is_finite() {
                        self.fail("fmi3DoStep returned a non-finite lastSuccessfulTime".into());
                    }
                    status(self, "fmi3 life cycle".into(), s);
                    let s = fmi3EnterStepMode(c);
                    status(self, "fmi3EnterStepMode".into(), s);
                }
                2 => {
                    let mut slot = ptr::null_mut();
                    let s = fmi3GetFMUState(c, &mut slot);
                    if s == 0 && c == self.c3 {
                        self.states3.push(slot);
                    }
                    status(self, "fmi3GetFMUState".into(), s);
                    let h = if self.states3.is_empty() || self.rng.chance(5) {
                        7usize as *mut std::ffi::c_void
                    } else {
                        self.rng.pick(&self.states3)
                    };
                    let mut size = 0usize;
                    let s = fmi3SerializedFMUStateSize(c, h, &mut size);
                    status(self, "fmi3SerializedFMUStateSize".into(), s);
                    if s == 0 {
                        let mut buf = vec![0u8; size];
                        let s = fmi3SerializeFMUState(c, h, buf.as_mut_ptr(), size);
                        status(self, "fmi3SerializeFMUState".into(), s);
                        let bytes = if self.rng.chance(2) { corrupt(&mut self.rng, &buf) } else { buf };
                        let mut back = ptr::null_mut();
                        let s = fmi3DeserializeFMUState(c, bytes.as_ptr(), bytes.len(), &mut back);
                        status(self, format!("fmi3DeserializeFMUState({} bytes)", bytes.len()), s);
                        if s == 0 && c == self.c3 {
                            self.states3.push(back);
                        }
                    }
                    let s = fmi3SetFMUState(c, h);
                    status(self, "fmi3SetFMUState".into(), s);
                }
                _ => {
                    let n = self.rng.below(3);
                    let unknowns: Vec<u32> = (0..n).map(|_| self.rng.pick(&vrs3)).collect();
                    let knowns: Vec<u32> = (0..self.rng.below(3)).map(|_| self.rng.pick(&vrs3)).collect();
                    let (ns, no) = (self.rng.below(12), self.rng.below(12));
                    let seed: Vec<f64> = (0..ns).map(|_| self.rng.uniform(-1.0, 1.0)).collect();
                    let mut out = vec![0.0; no];
                    let s = if self.rng.chance(2) {
                        fmi3GetDirectionalDerivative(
                            c,
                            unknowns.as_ptr(),
                            unknowns.len(),
                            knowns.as_ptr(),
                            knowns.len(),
                            seed.as_ptr(),
                            ns,
                            out.as_mut_ptr(),
                            no,
                        )
                    } else {
                        fmi3GetAdjointDerivative(
                            c,
                            unknowns.as_ptr(),
                            unknowns.len(),
                            knowns.as_ptr(),
                            knowns.len(),
                            seed.as_ptr(),
                            ns,
                            out.as_mut_ptr(),
                            no,
                        )
                    };
                    if s == 0 && out.iter().any(|x| !x.is_finite()) {
                        self.fail(format!("fmi3 derivatives {unknowns:?} / {knowns:?} returned OK with a non-finite value"));
                    }
                    status(self, format!("fmi3 derivatives {unknowns:?} / {knowns:?} ({ns}, {no})"), s);
                }
            }
        }
    }

    /// A call that fills `n` doubles (sometimes into NULL): if it returns fmi2OK or
    /// fmi2Warning they are finite (unless `what` is empty: no finiteness to expect), and
    /// nothing is written past them (canaries).
    fn read_array(&mut self, what: &str, n: usize, p: usize, call: impl FnOnce(*mut f64, usize) -> fmi2Status) {
        const CANARY: u64 = 0x7ff4_dead_beef_0000;
        let mut out = vec![f64::from_bits(CANARY); n + 4];
        let op = if n > 0 && self.rng.chance(20) { ptr::null_mut() } else { out.as_mut_ptr() };
        let s = call(op, n);
        let shown = format!("{what}({n}) = {:?}", &out[..n]);
        if (s == OK || s == WARNING) && !what.is_empty() && out[..n].iter().any(|x| !x.is_finite()) {
            self.fail(format!("{shown} returned {s} with a non-finite value"));
        }
        if out[n..].iter().any(|x| x.to_bits() != CANARY) {
            self.fail(format!("{shown} wrote past its size"));
        }
        self.status(shown, s, p);
    }

    /// Pointers for a (vr, value) pair of arrays, sometimes NULL.
    fn arrays<T>(&mut self, vrs: &[u32], vals: &[T]) -> (*const u32, *const T) {
        let vp = if !vrs.is_empty() && self.rng.chance(25) { ptr::null() } else { vrs.as_ptr() };
        let xp = if !vals.is_empty() && self.rng.chance(25) { ptr::null() } else { vals.as_ptr() };
        (vp, xp)
    }

    /// A state handle: a live one, a freed/foreign id, NULL.
    fn state_handle(&mut self) -> fmi2FMUstate {
        if !self.states.is_empty() && self.rng.below(4) != 0 {
            return self.rng.pick(&self.states);
        }
        self.rng.pick(&[ptr::null_mut(), 1usize as fmi2FMUstate, 0xdead_beef_usize as fmi2FMUstate, usize::MAX as fmi2FMUstate])
    }
}

/// The calls of the seeded test (ops 0..24 of `one_call`); the byte-driven generator adds the
/// rest of the C API (Model Exchange, directional derivatives, strings, the remaining status
/// functions).
pub const SEEDED_OPS: usize = 24;
pub const ALL_OPS: usize = SEEDED_OPS + 16;

/// The outputs of the reference run on a fresh MagPipe instance (computed once per process).
pub fn reference(full: bool) -> &'static [u64] {
    reference_of(full, false)
}

/// The outputs of the reference run on a fresh MagPipe or (`physical`) MagPipePhysical
/// instance (computed once per process).
pub fn reference_of(full: bool, physical: bool) -> &'static [u64] {
    static R: [OnceLock<Vec<u64>>; 4] = [OnceLock::new(), OnceLock::new(), OnceLock::new(), OnceLock::new()];
    R[2 * physical as usize + full as usize].get_or_init(|| fresh_reference(full, physical))
}

/// One sequence: an instance of a type the source picks, half the time initialised, then
/// `calls` calls (or, for a byte source, calls until the bytes are used up, at most `calls`),
/// then, for co-simulation, the reset check.
fn sequence(rng: Rng, ops: usize, calls: usize, stats: Stats, label: String) -> Fuzzer {
    // The byte-driven sequences (and their recordings) compare the cheaper outputs.
    let full = ops == SEEDED_OPS;
    install_panic_counter();
    let mut rng = rng;
    let physical = rng.chance(4);
    let ty = if rng.chance(8) { fmi2Type_fmi2ModelExchange } else { fmi2Type_fmi2CoSimulation };
    let c = instantiate_variant(ty, None, physical);
    assert!(!c.is_null());
    let mut stats = stats;
    stats.physical += usize::from(physical);
    let variant = if physical { "MagPipePhysical" } else { "MagPipe" };
    let mut f = Fuzzer {
        rng,
        c,
        ty,
        time: 0.0,
        states: Vec::new(),
        good_bytes: None,
        reference: reference_of(full, physical).to_vec(),
        full,
        physical,
        stats,
        trace: vec![format!("{label}, {variant}, type {ty}")],
        foreign: Box::new([0x5a5a_5a5a_5a5a_5a5a; 64]),
        ops,
        c3: instantiate3(physical),
        states3: Vec::new(),
    };
    // Start from an initialised instance half of the time (reaches the step code sooner).
    if f.rng.chance(2) && ty == fmi2Type_fmi2CoSimulation {
        unsafe {
            fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0);
            fmi2EnterInitializationMode(f.c);
            fmi2ExitInitializationMode(f.c);
        }
    }
    for _ in 0..calls {
        if f.rng.exhausted() {
            break;
        }
        f.one_call();
    }
    // Whatever happened, fmi2Reset gives a working instance again (co-simulation).
    if f.ty == fmi2Type_fmi2CoSimulation {
        f.check_reset_recovers();
    }
    unsafe { fmi2FreeInstance(f.c) };
    f.c = ptr::null_mut();
    // Whatever happened, fmi3Reset gives a working FMI 3.0 instance again.
    let p = panics();
    let s = unsafe { magpipe::fmi3::fmi3Reset(f.c3) };
    let s2 = unsafe { magpipe::fmi3::fmi3EnterInitializationMode(f.c3, false, 0.0, 0.0, false, 0.0) };
    if (s, s2) != (OK as i32, OK as i32) || panics() != p {
        f.fail(format!("fmi3Reset, fmi3EnterInitializationMode after the sequence returned {s}, {s2}"));
    }
    unsafe { magpipe::fmi3::fmi3FreeInstance(f.c3) };
    f.stats.sequences += 1;
    f
}

/// A fresh FMI 3.0 co-simulation instance of MagPipe3 or (`physical`) MagPipePhysical3 without
/// a logger.
fn instantiate3(physical: bool) -> *mut std::ffi::c_void {
    let name = CString::new("fuzz3").unwrap();
    let token = if physical { magpipe::fmu::variables::PHYSICAL_INSTANTIATION_TOKEN } else { magpipe::fmu::variables::INSTANTIATION_TOKEN };
    let token = CString::new(token).unwrap();
    let c = unsafe {
        magpipe::fmi3::fmi3InstantiateCoSimulation(
            name.as_ptr(),
            token.as_ptr(),
            ptr::null(),
            false,
            false,
            false,
            false,
            ptr::null(),
            0,
            ptr::null_mut(),
            None,
            ptr::null(),
        )
    };
    assert!(!c.is_null());
    c
}

pub fn run_sequences(seed: u64, sequences: usize, calls_per_sequence: usize) -> Stats {
    let mut stats = Stats::default();
    for k in 0..sequences {
        let rng = Rng::new(seed ^ (k as u64).wrapping_mul(0x9e37_79b9));
        stats = sequence(rng, SEEDED_OPS, calls_per_sequence, stats, format!("sequence {k} (seed {seed:#x})")).stats;
    }
    stats
}

/// At most this many calls per fuzzer input (bounds the time an input can take).
pub const MAX_CALLS: usize = 200;

/// The `call_sequence` fuzz target: the input bytes drive one sequence of calls against one
/// instance, every invariant checked (a violation panics with the last calls).
pub fn call_sequence(data: &[u8]) -> Stats {
    sequence(Rng::from_bytes(data), ALL_OPS, MAX_CALLS, Stats::default(), format!("fuzz input of {} bytes", data.len())).stats
}

/// The seeded sequence `seed` of `calls` calls (over all ops) and the input bytes that make
/// [`call_sequence`] replay it (the seed corpus of the `call_sequence` target).
pub fn recorded_sequence(seed: u64, calls: usize) -> (Stats, Vec<u8>) {
    let f = sequence(Rng::recording(seed), ALL_OPS, calls, Stats::default(), format!("recorded sequence (seed {seed:#x})"));
    (f.stats, f.rng.recorded().to_vec())
}

/// The bytes `deserialize_state` hands to fmi2DeSerializeFMUstate: the input itself if its
/// first byte is even, else the rest of the input as the payload of a correct header (magic,
/// version, length and checksum), so that the fuzzer gets past the checksum into the decoder
/// and the value checks.
pub fn state_bytes(data: &[u8]) -> Vec<u8> {
    match data.split_first() {
        Some((mode, rest)) if mode & 1 == 1 => envelope(rest),
        Some((_, rest)) => rest.to_vec(),
        None => Vec::new(),
    }
}

/// The inverse of [`state_bytes`] for a serialized state: the input that gives it in each mode.
pub fn state_inputs(serialized: &[u8]) -> [Vec<u8>; 2] {
    let raw = [&[0u8][..], serialized].concat();
    let wrapped = [&[1u8][..], &serialized[HEADER_LEN..]].concat();
    [raw, wrapped]
}

/// The `deserialize_state` fuzz target: [`state_bytes`] of the input into
/// fmi2DeSerializeFMUstate on an initialised co-simulation instance. It must return fmi2OK or
/// fmi2Error without a panic; if fmi2OK, fmi2SetFMUstate, fmi2GetReal, a step of 0.01 T0 and
/// fmi2GetReal again return valid statuses and, when fmi2OK/fmi2Warning, finite outputs; in the
/// end fmi2Reset returns fmi2OK and (after an accepted state) restores an instance that
/// reproduces a fresh one bit for bit. Returns the status of fmi2DeSerializeFMUstate.
pub fn deserialize_state(data: &[u8]) -> fmi2Status {
    install_panic_counter();
    let p0 = panics();
    let bytes = state_bytes(data);
    let mut f = Fmu::new("deserialize");
    f.init();
    let (s, h) = f.deserialize(&bytes);
    assert!(s == OK || s == ERROR, "fmi2DeSerializeFMUstate({} bytes) returned {s}", bytes.len());
    let finite = |what: &str, (gs, out): (fmi2Status, Vec<f64>)| {
        assert!(is_status(gs), "{what} returned {gs}");
        assert!(gs > WARNING || out.iter().all(|x| x.is_finite()), "{what} returned {gs} with {out:?}");
    };
    if s == OK {
        let st = f.set_state(h);
        assert!(is_status(st), "fmi2SetFMUstate returned {st}");
        if st == OK {
            finite("fmi2GetReal after fmi2SetFMUstate", f.get_real(&output_vrs()));
            let (ts, t) = f.last_successful_time();
            assert!(ts != OK || t.is_finite(), "fmi2GetRealStatus returned OK with {t}");
            // A step of 0.01 T0 (model time; the default T0 is 0.95 s): how long a step of h
            // seconds runs grows with h / T0 without a cap (docs/hardening.md).
            let t0 = f.get_real(&[vr::T0]).1[0];
            let ds = f.do_step_at(t, 0.01 * if t0.is_finite() && t0 > 0.0 { t0 } else { 1.0 });
            assert!(is_status(ds), "fmi2DoStep returned {ds}");
            finite("fmi2GetReal after fmi2DoStep", f.get_real(&output_vrs()));
        }
    }
    assert_eq!(panics(), p0, "a panic inside the FMU");
    assert_eq!(f.reset(), OK, "fmi2Reset");
    if s == OK {
        // (Only after an accepted state: the reference run costs more than the rest; the
        // refusals' fmi2Error is what call_sequence checks the reset after.)
        assert_eq!(f.free_state(h), OK, "fmi2FreeFMUstate");
        assert_eq!(
            reference_run(f.c, false).as_deref(),
            Ok(reference(false)),
            "after fmi2Reset the reference run differs from a fresh instance's"
        );
        assert_eq!(panics(), p0, "a panic inside the FMU");
    }
    s
}

pub fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

/// A co-simulation instance after three steps, its state serialized.
pub fn stepped_with_state() -> (Fmu, Vec<u8>) {
    let mut f = Fmu::new("regression");
    assert_eq!(f.set_real(&[vr::V, vr::BA, vr::ALPHA], &[10.0, 10.0 / magpipe::fmu::variables::start::P_PER_BA, 1.0]), OK);
    f.init();
    for _ in 0..3 {
        assert_eq!(f.step(0.01), OK);
    }
    let (s, h) = f.get_state();
    assert_eq!(s, OK);
    let bytes = f.serialize(h);
    (f, bytes)
}
