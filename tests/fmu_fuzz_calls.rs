//! Deterministic fuzz-style test of the C boundary (issue 7): a seeded xorshift PRNG drives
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
//! `MAGPIPE_FUZZ_SEQUENCES=N` runs N sequences instead of the default (for a longer soak);
//! `MAGPIPE_FUZZ_SEED=S` changes the seed. The bad-input table of docs/hardening.md is
//! checked against `bad_input_table` (`MAGPIPE_BLESS=1` rewrites it).

mod fmu_common;

use std::cell::Cell;
use std::ffi::CString;
use std::ptr;

use fmi_sys::fmi2::*;
use fmu_common::*;
use magpipe::fmi2::state::{self, HEADER_LEN};
use magpipe::fmi2::variables::{vr, GUID};
use magpipe::fmi2::*;

// ----- PRNG ----------------------------------------------------------------------------------

/// xorshift64* (Vigna): tiny, deterministic, good enough to pick calls and arguments.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Rng {
        // splitmix64 of the seed: distinct, non-zero states for consecutive seeds.
        let mut z = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        Rng((z ^ (z >> 31)) | 1)
    }
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n as u64) as usize
    }
    fn chance(&mut self, one_in: usize) -> bool {
        self.below(one_in) == 0
    }
    fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.below(xs.len())]
    }
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

// ----- panic detection -------------------------------------------------------------------------

thread_local! {
    static PANICS: Cell<usize> = const { Cell::new(0) };
}

/// Count panics on this thread (the FMU's `catch_unwind` hides them behind fmi2Error).
fn install_panic_counter() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            PANICS.with(|p| p.set(p.get() + 1));
            default(info);
        }));
    });
}

fn panics() -> usize {
    PANICS.with(|p| p.get())
}

// ----- the fuzzed instance ---------------------------------------------------------------------

fn is_status(s: fmi2Status) -> bool {
    (fmi2Status_fmi2OK..=fmi2Status_fmi2Pending).contains(&s)
}

/// Instantiate a co-simulation (or Model Exchange) instance with the given logger.
fn instantiate(ty: fmi2Type, cb: Option<&fmi2CallbackFunctions>) -> fmi2Component {
    let name = CString::new("fuzz").unwrap();
    let guid = CString::new(GUID).unwrap();
    let cb = cb.map_or(ptr::null(), |c| c as *const _);
    unsafe { fmi2Instantiate(name.as_ptr(), ty, guid.as_ptr(), ptr::null(), cb, 0, 0) }
}

/// The reference run: setup, init, three steps of 0.01 s, all outputs (as bits).
fn reference_run(c: fmi2Component) -> Result<Vec<u64>, String> {
    unsafe {
        let check = |what: &str, s: fmi2Status| if s == OK { Ok(()) } else { Err(format!("{what} returned {s}")) };
        check("fmi2SetupExperiment", fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0))?;
        check("fmi2EnterInitializationMode", fmi2EnterInitializationMode(c))?;
        check("fmi2ExitInitializationMode", fmi2ExitInitializationMode(c))?;
        let mut t = 0.0;
        for _ in 0..3 {
            check("fmi2DoStep", fmi2DoStep(c, t, 0.01, 0))?;
            t += 0.01;
        }
        let vrs = output_vrs();
        let mut out = vec![f64::NAN; vrs.len()];
        check("fmi2GetReal", fmi2GetReal(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()))?;
        Ok(out.iter().map(|x| x.to_bits()).collect())
    }
}

fn fresh_reference() -> Vec<u64> {
    let c = instantiate(fmi2Type_fmi2CoSimulation, None);
    let r = reference_run(c).expect("reference run of a fresh instance");
    unsafe { fmi2FreeInstance(c) };
    r
}

/// Real value references: every valid one and some invalid ones.
fn real_vrs() -> Vec<u32> {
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
    ];
    v.extend(output_vrs());
    v.extend([vr::Q_FIRST, vr::Q_FIRST + 2, vr::P_FIRST, vr::DER_Q_FIRST, vr::DER_P_FIRST + 1]);
    v.extend([3, 9, 99, 107, 199, 221, 321, 1000, 1033, 4033, 9999, u32::MAX, vr::S, vr::FLOW_IMPULSE]);
    v
}

const INT_VRS: [u32; 10] = [vr::S, vr::N, vr::MODEL, vr::SOLVER, vr::NODES_PER_PANEL, vr::INITIAL_STATE, vr::V, 26, 999, u32::MAX];

fn weird_real(rng: &mut Rng) -> f64 {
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

/// A plausible value for a Real variable (so that sequences get past the checks often).
fn plausible_real(rng: &mut Rng, r: u32) -> f64 {
    match r {
        vr::V => rng.uniform(0.0, 12.0),
        vr::BA => rng.uniform(-0.06, 0.06),
        vr::ALPHA => rng.uniform(-4.0, 4.0),
        vr::TOLERANCE => rng.pick(&[1e-4, 1e-6, 1e-8]),
        vr::RK4_STEP => rng.pick(&[0.005, 0.01, 0.02]),
        vr::INITIAL_PERTURBATION => rng.uniform(-0.1, 0.1),
        vr::COIL_TIME_CONSTANT => rng.pick(&[0.0, 0.01, 0.1]),
        vr::T0 => rng.uniform(0.5, 2.0),
        vr::L => rng.uniform(0.1, 1.0),
        _ => weird_real(rng),
    }
}

/// Integer values: mostly in range and cheap (N <= 4), sometimes anything.
fn int_value(rng: &mut Rng, r: u32) -> i32 {
    if rng.chance(3) {
        let any = rng.next() as i32;
        return rng.pick(&[0, -1, 1, 2, 5, 33, 65, 100, i32::MIN, i32::MAX, any]);
    }
    match r {
        vr::S => rng.pick(&[1, 2, 3]),
        vr::N => rng.pick(&[1, 2, 3, 4]),
        vr::MODEL => rng.below(4) as i32,
        vr::SOLVER => rng.below(5) as i32,
        vr::NODES_PER_PANEL => rng.pick(&[0, 4, 8]),
        vr::INITIAL_STATE => rng.below(2) as i32,
        _ => rng.next() as i32,
    }
}

/// Step sizes: sensible ones (bounded run time per call) and bad ones.
fn step_size(rng: &mut Rng) -> f64 {
    rng.pick(&[0.0, 1e-9, 1e-3, 0.01, 0.02, 0.05, -0.0, -0.01, -1e300, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, f64::MAX])
}

/// Mutations of a serialized state.
fn corrupt(rng: &mut Rng, good: &[u8]) -> Vec<u8> {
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
fn envelope(payload: &[u8]) -> Vec<u8> {
    let mut b = state::MAGIC.to_vec();
    b.extend_from_slice(&state::VERSION.to_le_bytes());
    b.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    b.extend_from_slice(&state::checksum(payload).to_le_bytes());
    b.extend_from_slice(payload);
    b
}

/// A well-formed state whose values were tampered with (a crafted buffer, valid checksum).
fn crafted(rng: &mut Rng, good: &[u8]) -> Vec<u8> {
    let mut s = state::decode(good).expect("a state the FMU serialized decodes");
    let x = weird_real(rng);
    match rng.below(10) {
        0 => s.time = x,
        1 => s.params.modes = int_value(rng, vr::N),
        2 => s.inputs.v = x,
        3 => s.inputs.dv_dt = x,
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
            } else {
                s.params.segments = int_value(rng, vr::S);
            }
        }
    }
    state::encode(&s).expect("encode")
}

use magpipe::fmi2::instance::Phase;

/// Statistics of a fuzz run.
#[derive(Debug, Default)]
struct Stats {
    sequences: usize,
    calls: usize,
    by_status: [usize; 6],
    resets_checked: usize,
    deserialize_refused: usize,
    deserialize_accepted: usize,
}

struct Fuzzer {
    rng: Rng,
    c: fmi2Component,
    ty: fmi2Type,
    time: f64,
    states: Vec<fmi2FMUstate>,
    good_bytes: Option<Vec<u8>>,
    reference: Vec<u64>,
    stats: Stats,
    trace: Vec<String>,
    /// A block of memory that is not a component (a "wrong instance pointer").
    foreign: Box<[u64; 64]>,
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
        match reference_run(self.c) {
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
        let op = self.rng.below(24);
        unsafe {
            match op {
                0 => {
                    // Re-instantiate (sometimes with bad arguments: NULL is returned, the old
                    // instance stays).
                    let name = CString::new("fuzz").unwrap();
                    let guid = CString::new(GUID).unwrap();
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
                    let all = real_vrs();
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
                    let all = real_vrs();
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
                        self.c = instantiate(fmi2Type_fmi2CoSimulation, None);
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
                _ => {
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
                    let r = self.rng.pick(&[vr::V, vr::BA, vr::ALPHA, vr::BETA, 77]);
                    let order = self.rng.pick(&[1, 1, 0, 2, -1]);
                    let d = if self.rng.chance(2) { self.rng.uniform(-1.0, 1.0) } else { weird_real(&mut self.rng) };
                    let s = fmi2SetRealInputDerivatives(c, &r, 1, &order, &d);
                    self.status(format!("fmi2SetRealInputDerivatives({r}, {order}, {d})"), s, p);
                }
            }
        }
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

fn run_sequences(seed: u64, sequences: usize, calls_per_sequence: usize) -> Stats {
    install_panic_counter();
    let reference = fresh_reference();
    let mut stats = Stats::default();
    for k in 0..sequences {
        let mut rng = Rng::new(seed ^ (k as u64).wrapping_mul(0x9e37_79b9));
        let ty = if rng.chance(8) { fmi2Type_fmi2ModelExchange } else { fmi2Type_fmi2CoSimulation };
        let c = instantiate(ty, None);
        assert!(!c.is_null());
        let mut f = Fuzzer {
            rng,
            c,
            ty,
            time: 0.0,
            states: Vec::new(),
            good_bytes: None,
            reference: reference.clone(),
            stats: std::mem::take(&mut stats),
            trace: vec![format!("sequence {k} (seed {seed:#x}), type {ty}")],
            foreign: Box::new([0x5a5a_5a5a_5a5a_5a5a; 64]),
        };
        // Start from an initialised instance half of the time (reaches the step code sooner).
        if f.rng.chance(2) && ty == fmi2Type_fmi2CoSimulation {
            unsafe {
                fmi2SetupExperiment(f.c, 0, 0.0, 0.0, 0, 0.0);
                fmi2EnterInitializationMode(f.c);
                fmi2ExitInitializationMode(f.c);
            }
        }
        for _ in 0..calls_per_sequence {
            f.one_call();
        }
        // Whatever happened, fmi2Reset gives a working instance again (co-simulation).
        if f.ty == fmi2Type_fmi2CoSimulation {
            f.check_reset_recovers();
        }
        unsafe { fmi2FreeInstance(f.c) };
        stats = f.stats;
        stats.sequences += 1;
        let _ = f.ty;
    }
    stats
}

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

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
}

// ----- fixed regression cases ------------------------------------------------------------------

/// A co-simulation instance after three steps, its state serialized.
fn stepped_with_state() -> (Fmu, Vec<u8>) {
    let mut f = Fmu::new("regression");
    assert_eq!(f.set_real(&[vr::V, vr::BA, vr::ALPHA], &[10.0, 10.0 / magpipe::fmi2::variables::start::P_PER_BA, 1.0]), OK);
    f.init();
    for _ in 0..3 {
        assert_eq!(f.step(0.01), OK);
    }
    let (s, h) = f.get_state();
    assert_eq!(s, OK);
    let bytes = f.serialize(h);
    (f, bytes)
}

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
    edit("p1 = 1e300", &|s| s.sim.as_mut().unwrap().y[3] = 1e300);
    edit("q1 = NaN", &|s| s.sim.as_mut().unwrap().y[0] = f64::NAN);
    edit("y of the wrong length", &|s| s.sim.as_mut().unwrap().y.push(0.0));
    edit("static_q of the wrong length", &|s| s.sim.as_mut().unwrap().analysis.static_q = vec![1.0; 7]);
    edit("static_q NaN", &|s| s.sim.as_mut().unwrap().analysis.static_q = vec![f64::NAN; 3]);
    edit("critical_velocity NaN", &|s| s.sim.as_mut().unwrap().analysis.critical_velocity = f64::NAN);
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
    // Refused by fmi2DeSerializeFMUstate itself (before the fix, the first eight were accepted
    // and refused only by a later fmi2SetFMUstate).
    let refused = [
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
    let cases: Vec<Case> = vec![
        ("fmi2SetReal(v = NaN)", false, Box::new(move |c| unsafe { fmi2SetReal(c, &vr::V, 1, &nan) })),
        ("fmi2SetReal(v = +inf)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::V, 1, &f64::INFINITY) })),
        ("fmi2SetReal(v = 1e300)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::V, 1, &1e300) })),
        ("fmi2SetReal(T0 = -1)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::T0, 1, &-1.0) })),
        ("fmi2SetReal(tolerance = 0)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::TOLERANCE, 1, &0.0) })),
        ("fmi2SetReal(unknown vr 9999)", false, Box::new(|c| unsafe { fmi2SetReal(c, &9999, 1, &1.0) })),
        ("fmi2SetReal(output eta1)", false, Box::new(|c| unsafe { fmi2SetReal(c, &vr::ETA1, 1, &1.0) })),
        ("fmi2SetReal(vr = NULL, nvr = 1)", false, Box::new(|c| unsafe { fmi2SetReal(c, ptr::null(), 1, &1.0) })),
        ("fmi2SetReal(parameter beta after initialisation)", true, Box::new(|c| unsafe { fmi2SetReal(c, &vr::BETA, 1, &0.2) })),
        ("fmi2SetInteger(N = 0)", false, Box::new(|c| unsafe { fmi2SetInteger(c, &vr::N, 1, &0) })),
        ("fmi2SetInteger(N = 33)", false, Box::new(|c| unsafe { fmi2SetInteger(c, &vr::N, 1, &33) })),
        ("fmi2SetInteger(solver = -1)", false, Box::new(|c| unsafe { fmi2SetInteger(c, &vr::SOLVER, 1, &-1) })),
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
    rows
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
    let ok_allowed = ["fmi2DoStep(h = 0)", "fmi2DoStep(h = 1e300) at rest", "fmi2FreeFMUstate(NULL)", "fmi2Reset in the Error state"];
    for (input, status, _) in &rows {
        assert_ne!(status, "invalid", "{input}");
        assert_eq!(status == "fmi2OK", ok_allowed.contains(&input.as_str()), "{input}: {status}");
    }
}
