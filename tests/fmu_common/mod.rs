//! A thin Rust driver of the FMU's C functions for the integration tests (the same symbols an
//! importer loads from MagPipe.so, called in-process through the rlib).
#![allow(dead_code)]

use std::cell::RefCell;
use std::ffi::{c_char, c_void, CStr, CString};
use std::ptr;

use magpipe::fmi2::ffi::*;
use magpipe::fmi2::*;
use magpipe::fmu::variables::{vr, GUID, SHAPE_POINTS};

pub const OK: fmi2Status = fmi2Status_fmi2OK;
pub const WARNING: fmi2Status = fmi2Status_fmi2Warning;
pub const DISCARD: fmi2Status = fmi2Status_fmi2Discard;
pub const ERROR: fmi2Status = fmi2Status_fmi2Error;

/// Value references of every Real output, in a fixed order.
pub fn output_vrs() -> Vec<u32> {
    let mut v = vec![vr::ZETA1, vr::ETA1, vr::THETA1, vr::TIP_X, vr::TIP_Y, vr::CRITICAL_VELOCITY, vr::STABILITY_MARGIN];
    v.extend((0..SHAPE_POINTS as u32).map(|k| vr::SHAPE_X_FIRST + k));
    v.extend((0..SHAPE_POINTS as u32).map(|k| vr::SHAPE_Y_FIRST + k));
    v
}

/// The messages an instance logged: the componentEnvironment of [`callbacks`].
#[derive(Default)]
pub struct Log {
    pub messages: RefCell<Vec<(fmi2Status, String)>>,
}

/// A non-variadic stand-in for the variadic logger: the FMU always calls it with the format
/// "%s" and one string argument, which the x86-64 System V convention passes in the sixth
/// integer register whether the callee is variadic or not.
#[cfg(all(target_arch = "x86_64", target_os = "linux"))]
pub unsafe extern "C" fn capture(
    env: fmi2ComponentEnvironment,
    _name: fmi2String,
    status: fmi2Status,
    _category: fmi2String,
    format: fmi2String,
    arg: *const c_char,
) {
    let log = unsafe { &*(env as *const Log) };
    let format = unsafe { CStr::from_ptr(format) }.to_string_lossy();
    let text = if format == "%s" { unsafe { CStr::from_ptr(arg) }.to_string_lossy().into_owned() } else { format.into_owned() };
    log.messages.borrow_mut().push((status, text));
}

pub fn callbacks(log: &Log) -> fmi2CallbackFunctions {
    #[cfg(all(target_arch = "x86_64", target_os = "linux"))]
    // SAFETY: see `capture`; the FMU passes exactly one vararg, a C string.
    let logger: fmi2CallbackLogger = Some(unsafe {
        std::mem::transmute::<
            unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, *const c_char),
            unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...),
        >(capture)
    });
    #[cfg(not(all(target_arch = "x86_64", target_os = "linux")))]
    let logger: fmi2CallbackLogger = None;
    fmi2CallbackFunctions {
        logger,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: log as *const Log as *mut c_void,
    }
}

/// Callbacks with every member NULL (a logger of None included).
pub fn null_callbacks() -> fmi2CallbackFunctions {
    fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: ptr::null_mut(),
    }
}

/// One instance; freed on drop.
pub struct Fmu {
    pub c: fmi2Component,
    pub time: f64,
    /// The messages of an instance made by [`Fmu::logged`] (freed after the instance).
    log: Option<Box<Log>>,
}

// The component pointer is owned by this value and used from one thread at a time.
unsafe impl Send for Fmu {}

impl Fmu {
    /// Instantiate with NULL callbacks and NULL resource location.
    pub fn new(name: &str) -> Fmu {
        Fmu::with_callbacks(name, None, None)
    }

    /// Instantiate with these callbacks (NULL if None); `log` is kept alive with the instance.
    pub fn with_callbacks(name: &str, callbacks: Option<&fmi2CallbackFunctions>, log: Option<Box<Log>>) -> Fmu {
        Fmu::with_guid(name, GUID, callbacks, log)
    }

    /// A MagPipePhysical instance (the same library, its GUID) with a logger like [`Fmu::logged`].
    pub fn logged_physical(name: &str) -> Fmu {
        let log = Box::new(Log::default());
        let cb = callbacks(&log);
        Fmu::with_guid(name, magpipe::fmu::variables::PHYSICAL_GUID, Some(&cb), Some(log))
    }

    /// Instantiate the FMU of `guid` with these callbacks (NULL if None).
    pub fn with_guid(name: &str, guid: &str, callbacks: Option<&fmi2CallbackFunctions>, log: Option<Box<Log>>) -> Fmu {
        let name = CString::new(name).unwrap();
        let guid = CString::new(guid).unwrap();
        let cb = callbacks.map_or(ptr::null(), |c| c as *const _);
        let c = unsafe { fmi2Instantiate(name.as_ptr(), fmi2Type_fmi2CoSimulation, guid.as_ptr(), ptr::null(), cb, 0, 0) };
        assert!(!c.is_null(), "fmi2Instantiate returned NULL");
        Fmu { c, time: 0.0, log }
    }

    /// Instantiate with a logger that records every message (see [`Fmu::messages`]).
    pub fn logged(name: &str) -> Fmu {
        let log = Box::new(Log::default());
        let cb = callbacks(&log);
        Fmu::with_callbacks(name, Some(&cb), Some(log))
    }

    /// The messages logged so far (an instance made by [`Fmu::logged`]), and forget them.
    pub fn take_messages(&mut self) -> Vec<(fmi2Status, String)> {
        self.log.as_ref().map(|l| l.messages.take()).unwrap_or_default()
    }

    pub fn set_real(&mut self, vrs: &[u32], values: &[f64]) -> fmi2Status {
        unsafe { fmi2SetReal(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }
    pub fn set_integer(&mut self, vrs: &[u32], values: &[i32]) -> fmi2Status {
        unsafe { fmi2SetInteger(self.c, vrs.as_ptr(), vrs.len(), values.as_ptr()) }
    }
    pub fn set_boolean(&mut self, vrs: &[u32], values: &[bool]) -> fmi2Status {
        let v: Vec<fmi2Boolean> = values.iter().map(|&b| b as fmi2Boolean).collect();
        unsafe { fmi2SetBoolean(self.c, vrs.as_ptr(), vrs.len(), v.as_ptr()) }
    }
    pub fn get_real(&mut self, vrs: &[u32]) -> (fmi2Status, Vec<f64>) {
        let mut out = vec![f64::NAN; vrs.len()];
        let s = unsafe { fmi2GetReal(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (s, out)
    }
    pub fn real(&mut self, r: u32) -> f64 {
        let (s, v) = self.get_real(&[r]);
        assert_eq!(s, OK, "fmi2GetReal({r})");
        v[0]
    }
    pub fn outputs(&mut self) -> Vec<f64> {
        let (s, v) = self.get_real(&output_vrs());
        assert_eq!(s, OK, "fmi2GetReal(outputs)");
        v
    }
    pub fn setup(&mut self) -> fmi2Status {
        unsafe { fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0) }
    }
    pub fn enter_init(&mut self) -> fmi2Status {
        unsafe { fmi2EnterInitializationMode(self.c) }
    }
    pub fn exit_init(&mut self) -> fmi2Status {
        unsafe { fmi2ExitInitializationMode(self.c) }
    }
    /// setup + enter + exit, all OK.
    pub fn init(&mut self) {
        assert_eq!(self.setup(), OK);
        assert_eq!(self.enter_init(), OK);
        assert_eq!(self.exit_init(), OK);
        self.time = 0.0;
    }
    pub fn do_step_at(&mut self, t: f64, h: f64) -> fmi2Status {
        unsafe { fmi2DoStep(self.c, t, h, 0) }
    }
    /// A step from the tracked time; advances it on success.
    pub fn step(&mut self, h: f64) -> fmi2Status {
        let s = self.do_step_at(self.time, h);
        if s == OK || s == fmi2Status_fmi2Warning {
            self.time += h;
        }
        s
    }
    /// `steps` steps of `h`, all fmi2OK: every output after every step, as bits.
    pub fn run_bits(&mut self, steps: usize, h: f64) -> Vec<u64> {
        let mut bits = Vec::new();
        for n in 0..steps {
            assert_eq!(self.step(h), OK, "step {n}");
            bits.extend(self.outputs().iter().map(|x| x.to_bits()));
        }
        bits
    }
    pub fn reset(&mut self) -> fmi2Status {
        self.time = 0.0;
        unsafe { fmi2Reset(self.c) }
    }
    pub fn terminate(&mut self) -> fmi2Status {
        unsafe { fmi2Terminate(self.c) }
    }
    pub fn get_state(&mut self) -> (fmi2Status, fmi2FMUstate) {
        let mut s: fmi2FMUstate = ptr::null_mut();
        let st = unsafe { fmi2GetFMUstate(self.c, &mut s) };
        (st, s)
    }
    pub fn set_state(&mut self, s: fmi2FMUstate) -> fmi2Status {
        unsafe { fmi2SetFMUstate(self.c, s) }
    }
    pub fn free_state(&mut self, mut s: fmi2FMUstate) -> fmi2Status {
        unsafe { fmi2FreeFMUstate(self.c, &mut s) }
    }
    pub fn serialize(&mut self, s: fmi2FMUstate) -> Vec<u8> {
        let mut n = 0usize;
        assert_eq!(unsafe { fmi2SerializedFMUstateSize(self.c, s, &mut n) }, OK);
        let mut buf = vec![0u8; n];
        assert_eq!(unsafe { fmi2SerializeFMUstate(self.c, s, buf.as_mut_ptr() as *mut fmi2Byte, n) }, OK);
        buf
    }
    pub fn deserialize(&mut self, bytes: &[u8]) -> (fmi2Status, fmi2FMUstate) {
        let mut s: fmi2FMUstate = ptr::null_mut();
        let st = unsafe { fmi2DeSerializeFMUstate(self.c, bytes.as_ptr() as *const fmi2Byte, bytes.len(), &mut s) };
        (st, s)
    }
    pub fn terminated_status(&mut self) -> (fmi2Status, bool) {
        let mut b: fmi2Boolean = 0;
        let s = unsafe { fmi2GetBooleanStatus(self.c, fmi2StatusKind_fmi2Terminated, &mut b) };
        (s, b != 0)
    }
    pub fn last_successful_time(&mut self) -> (fmi2Status, f64) {
        let mut t = f64::NAN;
        let s = unsafe { fmi2GetRealStatus(self.c, fmi2StatusKind_fmi2LastSuccessfulTime, &mut t) };
        (s, t)
    }
    /// fmi2SetDebugLogging(on) for these categories (all of them if empty).
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> fmi2Status {
        let names: Vec<CString> = categories.iter().map(|c| CString::new(*c).unwrap()).collect();
        let ptrs: Vec<fmi2String> = names.iter().map(|c| c.as_ptr()).collect();
        unsafe { fmi2SetDebugLogging(self.c, on as fmi2Boolean, ptrs.len(), if ptrs.is_empty() { ptr::null() } else { ptrs.as_ptr() }) }
    }
    pub fn set_input_derivative(&mut self, r: u32, d: f64) -> fmi2Status {
        unsafe { fmi2SetRealInputDerivatives(self.c, &r, 1, &1, &d) }
    }
    pub fn raw(&self) -> *mut c_void {
        self.c
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        unsafe { fmi2FreeInstance(self.c) }
    }
}

/// T0 of the default parameters.
pub fn t0() -> f64 {
    magpipe::fmu::variables::start::T0
}
