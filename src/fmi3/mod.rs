//! The FMI 3.0 co-simulation and Model Exchange interfaces (`MagPipe3.fmu`): one-line
//! `extern "C"` shims over the same safe [`Instance`] as FMI 2.0. What FMI 3.0 adds is mapped
//! here and nowhere else: arrays (one value reference for all elements) become the FMI 2.0
//! scalars the instance knows ([`fmi3_scalars`]), Int32/Int64/Boolean become its Integers and
//! Booleans, and the types, clocks and modes this model has no use for answer fmi3Error with a
//! logged reason. Every function checks its pointers and catches panics, as in FMI 2.0.

#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]

use std::ffi::{c_char, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::abi::{self, c_str, out_ptr, slice, slice_mut, state_handle, state_id, to_cstring, ERROR};
use crate::fmu::logging::{Category, Level, Logger, Sink};
use crate::fmu::variables::{fmi3_scalars, Fmi3Type, INSTANTIATION_TOKEN, ME_MODES, PHYSICAL_INSTANTIATION_TOKEN};
use crate::fmu::{FmuError, FmuResult, Instance, Interface, Outcome, Variant};

type Status = i32;
type LogMessage = Option<unsafe extern "C" fn(*mut c_void, Status, *const c_char, *const c_char)>;

/// Marks a live FMI 3.0 instance (checked on every call; cleared by fmi3FreeInstance).
const MAGIC: u64 = 0x4d61_6750_6970_6533; // "MagPipe3"

/// The importer's logger with its environment pointer.
struct Callback {
    log: unsafe extern "C" fn(*mut c_void, Status, *const c_char, *const c_char),
    environment: *mut c_void,
}

// SAFETY: as for FMI 2.0: the importer calls one instance from one thread at a time and its
// logger may be called from whichever thread calls the instance.
unsafe impl Send for Callback {}

impl Callback {
    fn log(&self, level: Level, category: &str, message: &str) {
        let status = match level {
            Level::Ok => abi::OK,
            Level::Warning => abi::WARNING,
            Level::Discard => abi::DISCARD,
            Level::Error => ERROR,
        };
        // SAFETY: NUL-terminated strings that outlive the call; FMI 3.0's logger is not variadic.
        unsafe { (self.log)(self.environment, status, to_cstring(category).as_ptr(), to_cstring(message).as_ptr()) }
    }
}

/// [`abi::call`] with the FMI 3.0 component's magic.
unsafe fn call(c: *mut c_void, function: &'static str, f: impl FnOnce(&mut Instance) -> FmuResult) -> Status {
    // SAFETY: forwarded contract of `abi::call`.
    unsafe { abi::call(c, MAGIC, function, f) }
}

/// The FMI 2.0 scalar value references of FMI 3.0 variables of type `ty`, checked against the
/// number of values the caller passes.
fn scalars(vrs: &[u32], ty: Fmi3Type, n_values: usize) -> Result<Vec<u32>, FmuError> {
    let mut out = Vec::with_capacity(n_values);
    for &vr in vrs {
        match fmi3_scalars(vr) {
            Some((t, first, count)) if t == ty => out.extend(first..first + count as u32),
            _ => return Err(FmuError::BadArgument(format!("no {ty:?} variable has value reference {vr}"))),
        }
    }
    if out.len() != n_values {
        return Err(FmuError::BadArgument(format!("the variables have {} values, but nValues = {n_values}", out.len())));
    }
    Ok(out)
}

unsafe fn instantiate(
    name: *const c_char,
    token: *const c_char,
    logging_on: bool,
    env: *mut c_void,
    log: LogMessage,
    interface: Interface,
    refusal: Option<&str>,
) -> *mut c_void {
    catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: the importer's strings, or NULL.
        let (name, token) = unsafe { (c_str(name), c_str(token)) };
        let sink = log.map(|log| {
            let callback = Callback { log, environment: env };
            Box::new(move |l, c: &str, m: &str| callback.log(l, c, m)) as Sink
        });
        let logger = Logger::new(sink, name.unwrap_or(""), logging_on);
        let refuse = |msg: String| {
            logger.log(Level::Error, Category::Error, &format!("fmi3Instantiate: {msg}"));
            std::ptr::null_mut()
        };
        match (name, token) {
            _ if refusal.is_some() => refuse(refusal.unwrap_or_default().to_string()),
            (None, _) => refuse("instanceName is NULL or not UTF-8".into()),
            // The token says which FMU the library serves: MagPipe or MagPipePhysical.
            (_, Some(INSTANTIATION_TOKEN)) => abi::new_component(Instance::new(logger, interface, "fmi3", Variant::Regular), MAGIC),
            (_, Some(PHYSICAL_INSTANTIATION_TOKEN)) => {
                abi::new_component(Instance::new(logger, interface, "fmi3", Variant::Physical), MAGIC)
            }
            (_, t) => refuse(format!(
                "instantiationToken {t:?} does not match this FMU's {INSTANTIATION_TOKEN} (MagPipePhysical: {PHYSICAL_INSTANTIATION_TOKEN})"
            )),
        }
    }))
    .unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub extern "C" fn fmi3GetVersion() -> *const c_char {
    c"3.0".as_ptr()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateModelExchange(
    name: *const c_char,
    token: *const c_char,
    _resources: *const c_char,
    _visible: bool,
    logging_on: bool,
    env: *mut c_void,
    log: LogMessage,
) -> *mut c_void {
    unsafe { instantiate(name, token, logging_on, env, log, Interface::ModelExchange, None) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
    name: *const c_char,
    token: *const c_char,
    _resources: *const c_char,
    _visible: bool,
    logging_on: bool,
    event_mode_used: bool,
    early_return_allowed: bool,
    _required: *const u32,
    _n_required: usize,
    env: *mut c_void,
    log: LogMessage,
    _update: *const c_void,
) -> *mut c_void {
    // hasEventMode = false, canReturnEarlyAfterIntermediateUpdate not declared.
    let refusal =
        (event_mode_used || early_return_allowed).then_some("eventModeUsed and earlyReturnAllowed must be false (hasEventMode = false)");
    unsafe { instantiate(name, token, logging_on, env, log, Interface::CoSimulation, refusal) }
}

#[no_mangle]
pub extern "C" fn fmi3InstantiateScheduledExecution(
    _: *const c_char,
    _: *const c_char,
    _: *const c_char,
    _: bool,
    _: bool,
    _: *mut c_void,
    _: LogMessage,
    _: *const c_void,
    _: *const c_void,
    _: *const c_void,
) -> *mut c_void {
    std::ptr::null_mut()
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeInstance(c: *mut c_void) {
    // SAFETY: `c` is NULL or came from an fmi3Instantiate function (the magic is checked).
    unsafe { abi::free_component(c, MAGIC) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetDebugLogging(c: *mut c_void, on: bool, n: usize, categories: *const *const c_char) -> Status {
    unsafe {
        call(c, "fmi3SetDebugLogging", |i| {
            let names = slice(categories, n, "categories")?
                .iter()
                .map(|&p| c_str(p).ok_or(FmuError::BadArgument("a category is NULL".into())))
                .collect::<Result<Vec<_>, _>>()?;
            i.set_debug_logging(on, &names)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3EnterInitializationMode(
    c: *mut c_void,
    tol_defined: bool,
    tol: f64,
    start: f64,
    stop_defined: bool,
    stop: f64,
) -> Status {
    unsafe {
        call(c, "fmi3EnterInitializationMode", |i| {
            i.setup_experiment(tol_defined.then_some(tol), start, stop_defined.then_some(stop))?;
            i.enter_initialization_mode()
        })
    }
}

macro_rules! shim {
    ($name:ident => $method:ident) => {
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: *mut c_void) -> Status {
            unsafe { call(c, stringify!($name), |i| i.$method()) }
        }
    };
}
shim!(fmi3ExitInitializationMode => exit_initialization_mode);
shim!(fmi3Terminate => terminate);
shim!(fmi3Reset => reset);
shim!(fmi3EnterEventMode => enter_event_mode);
shim!(fmi3EnterContinuousTimeMode => enter_continuous_time_mode);

/// Functions of features MagPipe does not declare (other types, clocks, configuration and
/// event modes in co-simulation): fmi3Error with the reason.
macro_rules! unsupported {
    ($($name:ident($($arg:ty),*) => $why:literal;)*) => {$(
        #[no_mangle]
        pub unsafe extern "C" fn $name(c: *mut c_void, $(_: $arg),*) -> Status {
            unsafe { call(c, stringify!($name), |_| Err(FmuError::Unsupported($why))) }
        }
    )*};
}
unsupported! {
    fmi3GetFloat32(*const u32, usize, *mut f32, usize) => "MagPipe has no Float32 variables";
    fmi3GetInt8(*const u32, usize, *mut i8, usize) => "MagPipe has no Int8 variables";
    fmi3GetUInt8(*const u32, usize, *mut u8, usize) => "MagPipe has no UInt8 variables";
    fmi3GetInt16(*const u32, usize, *mut i16, usize) => "MagPipe has no Int16 variables";
    fmi3GetUInt16(*const u32, usize, *mut u16, usize) => "MagPipe has no UInt16 variables";
    fmi3GetUInt32(*const u32, usize, *mut u32, usize) => "MagPipe has no UInt32 variables";
    fmi3GetUInt64(*const u32, usize, *mut u64, usize) => "MagPipe has no UInt64 variables";
    fmi3GetString(*const u32, usize, *mut *const c_char, usize) => "MagPipe has no String variables";
    fmi3GetBinary(*const u32, usize, *mut usize, *mut *const u8, usize) => "MagPipe has no Binary variables";
    fmi3GetClock(*const u32, usize, *mut bool) => "MagPipe has no clocks";
    fmi3SetFloat32(*const u32, usize, *const f32, usize) => "MagPipe has no Float32 variables";
    fmi3SetInt8(*const u32, usize, *const i8, usize) => "MagPipe has no Int8 variables";
    fmi3SetUInt8(*const u32, usize, *const u8, usize) => "MagPipe has no UInt8 variables";
    fmi3SetInt16(*const u32, usize, *const i16, usize) => "MagPipe has no Int16 variables";
    fmi3SetUInt16(*const u32, usize, *const u16, usize) => "MagPipe has no UInt16 variables";
    fmi3SetUInt32(*const u32, usize, *const u32, usize) => "MagPipe has no UInt32 variables";
    fmi3SetUInt64(*const u32, usize, *const u64, usize) => "MagPipe has no UInt64 variables";
    fmi3SetString(*const u32, usize, *const *const c_char, usize) => "MagPipe has no String variables";
    fmi3SetBinary(*const u32, usize, *const usize, *const *const u8, usize) => "MagPipe has no Binary variables";
    fmi3SetClock(*const u32, usize, *const bool) => "MagPipe has no clocks";
    fmi3GetNumberOfVariableDependencies(u32, *mut usize) => "per-element dependencies are not provided (see ModelStructure)";
    fmi3GetVariableDependencies(u32, *mut usize, *mut u32, *mut usize, *mut i32, usize) => "per-element dependencies are not provided (see ModelStructure)";
    fmi3EnterConfigurationMode() => "MagPipe has no structural parameters";
    fmi3ExitConfigurationMode() => "MagPipe has no structural parameters";
    fmi3GetIntervalDecimal(*const u32, usize, *mut f64, *mut i32) => "MagPipe has no clocks";
    fmi3GetIntervalFraction(*const u32, usize, *mut u64, *mut u64, *mut i32) => "MagPipe has no clocks";
    fmi3GetShiftDecimal(*const u32, usize, *mut f64) => "MagPipe has no clocks";
    fmi3GetShiftFraction(*const u32, usize, *mut u64, *mut u64) => "MagPipe has no clocks";
    fmi3SetIntervalDecimal(*const u32, usize, *const f64) => "MagPipe has no clocks";
    fmi3SetIntervalFraction(*const u32, usize, *const u64, *const u64) => "MagPipe has no clocks";
    fmi3SetShiftDecimal(*const u32, usize, *const f64) => "MagPipe has no clocks";
    fmi3SetShiftFraction(*const u32, usize, *const u64, *const u64) => "MagPipe has no clocks";
    fmi3EvaluateDiscreteStates() => "MagPipe has no discrete states";
    fmi3EnterStepMode() => "co-simulation has no event mode (hasEventMode = false): fmi3ExitInitializationMode enters step mode";
    fmi3GetOutputDerivatives(*const u32, usize, *const i32, *mut f64, usize) => "output derivatives are not provided (maxOutputDerivativeOrder = 0)";
    fmi3ActivateModelPartition(u32, f64) => "MagPipe has no scheduled execution";
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFloat64(c: *mut c_void, vr: *const u32, nvr: usize, values: *mut f64, n: usize) -> Status {
    unsafe {
        call(c, "fmi3GetFloat64", |i| {
            i.get_real(&scalars(slice(vr, nvr, "valueReferences")?, Fmi3Type::Float64, n)?, slice_mut(values, n, "values")?)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFloat64(c: *mut c_void, vr: *const u32, nvr: usize, values: *const f64, n: usize) -> Status {
    unsafe {
        call(c, "fmi3SetFloat64", |i| {
            i.set_real(&scalars(slice(vr, nvr, "valueReferences")?, Fmi3Type::Float64, n)?, slice(values, n, "values")?)
        })
    }
}

/// Integers (Int32) and Enumerations (Int64) through the instance's Integers.
unsafe fn get_integers<T: TryFrom<i32>>(
    c: *mut c_void,
    f: &'static str,
    ty: Fmi3Type,
    vr: *const u32,
    nvr: usize,
    values: *mut T,
    n: usize,
) -> Status {
    unsafe {
        call(c, f, |i| {
            let vrs = scalars(slice(vr, nvr, "valueReferences")?, ty, n)?;
            let mut x = vec![0; n];
            let r = i.get_integer(&vrs, &mut x)?;
            for (o, v) in slice_mut(values, n, "values")?.iter_mut().zip(x) {
                *o = T::try_from(v).map_err(|_| FmuError::BadArgument("value out of range".into()))?;
            }
            Ok(r)
        })
    }
}

unsafe fn set_integers<T: Copy + TryInto<i32>>(
    c: *mut c_void,
    f: &'static str,
    ty: Fmi3Type,
    vr: *const u32,
    nvr: usize,
    values: *const T,
    n: usize,
) -> Status {
    unsafe {
        call(c, f, |i| {
            let vrs = scalars(slice(vr, nvr, "valueReferences")?, ty, n)?;
            let x = slice(values, n, "values")?
                .iter()
                .map(|&v| v.try_into().map_err(|_| FmuError::BadArgument("an Int64 value beyond the Int32 range".into())))
                .collect::<Result<Vec<i32>, _>>()?;
            i.set_integer(&vrs, &x)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt32(c: *mut c_void, vr: *const u32, nvr: usize, values: *mut i32, n: usize) -> Status {
    unsafe { get_integers(c, "fmi3GetInt32", Fmi3Type::Int32, vr, nvr, values, n) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetInt64(c: *mut c_void, vr: *const u32, nvr: usize, values: *mut i64, n: usize) -> Status {
    unsafe { get_integers(c, "fmi3GetInt64", Fmi3Type::Int64, vr, nvr, values, n) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt32(c: *mut c_void, vr: *const u32, nvr: usize, values: *const i32, n: usize) -> Status {
    unsafe { set_integers(c, "fmi3SetInt32", Fmi3Type::Int32, vr, nvr, values, n) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetInt64(c: *mut c_void, vr: *const u32, nvr: usize, values: *const i64, n: usize) -> Status {
    unsafe { set_integers(c, "fmi3SetInt64", Fmi3Type::Int64, vr, nvr, values, n) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetBoolean(c: *mut c_void, vr: *const u32, nvr: usize, values: *mut bool, n: usize) -> Status {
    unsafe {
        call(c, "fmi3GetBoolean", |i| {
            i.get_boolean(&scalars(slice(vr, nvr, "valueReferences")?, Fmi3Type::Boolean, n)?, slice_mut(values, n, "values")?)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetBoolean(c: *mut c_void, vr: *const u32, nvr: usize, values: *const u8, n: usize) -> Status {
    // Read as bytes: any non-zero byte is true (a C bool argument may hold other values).
    unsafe {
        call(c, "fmi3SetBoolean", |i| {
            i.set_boolean(
                &scalars(slice(vr, nvr, "valueReferences")?, Fmi3Type::Boolean, n)?,
                &slice(values, n, "values")?.iter().map(|&b| b != 0).collect::<Vec<_>>(),
            )
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetFMUState(c: *mut c_void, state: *mut *mut c_void) -> Status {
    unsafe {
        call(c, "fmi3GetFMUState", |i| {
            let slot = out_ptr(state, "FMUState")?;
            *slot = state_handle(i.get_state(if slot.is_null() { None } else { Some(state_id(*slot)?) })?);
            Ok(Outcome::Ok)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetFMUState(c: *mut c_void, state: *mut c_void) -> Status {
    unsafe { call(c, "fmi3SetFMUState", |i| i.set_state(state_id(state)?)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3FreeFMUState(c: *mut c_void, state: *mut *mut c_void) -> Status {
    unsafe {
        call(c, "fmi3FreeFMUState", |i| match state.as_mut() {
            Some(slot) if !slot.is_null() => {
                let r = i.free_state(state_id(*slot)?)?;
                *slot = std::ptr::null_mut();
                Ok(r)
            }
            _ => Ok(Outcome::Ok),
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializedFMUStateSize(c: *mut c_void, state: *mut c_void, size: *mut usize) -> Status {
    unsafe {
        call(c, "fmi3SerializedFMUStateSize", |i| Ok((*out_ptr(size, "size")? = i.serialize_state(state_id(state)?)?.len(), Outcome::Ok).1))
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SerializeFMUState(c: *mut c_void, state: *mut c_void, bytes: *mut u8, size: usize) -> Status {
    unsafe {
        call(c, "fmi3SerializeFMUState", |i| {
            let b = i.serialize_state(state_id(state)?)?;
            if size < b.len() {
                return Err(FmuError::BadArgument(format!("buffer of {size} bytes, the state needs {}", b.len())));
            }
            slice_mut(bytes, b.len(), "serializedState")?.copy_from_slice(&b);
            Ok(Outcome::Ok)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DeserializeFMUState(c: *mut c_void, bytes: *const u8, size: usize, state: *mut *mut c_void) -> Status {
    unsafe {
        call(c, "fmi3DeserializeFMUState", |i| {
            let slot = out_ptr(state, "FMUState")?;
            *slot = state_handle(i.deserialize_state(slice(bytes, size, "serializedState")?)?);
            Ok(Outcome::Ok)
        })
    }
}

/// Directional (`adjoint` false) or adjoint derivatives with FMI 3.0 value references.
#[allow(clippy::too_many_arguments)]
unsafe fn derivatives(
    c: *mut c_void,
    f: &'static str,
    adjoint: bool,
    unknowns: *const u32,
    nu: usize,
    knowns: *const u32,
    nk: usize,
    seed: *const f64,
    ns: usize,
    out: *mut f64,
    no: usize,
) -> Status {
    unsafe {
        call(c, f, |i| {
            let expand = |p, n, what| -> Result<Vec<u32>, FmuError> {
                let mut v = Vec::new();
                for &vr in slice(p, n, what)? {
                    let (_, first, count) =
                        fmi3_scalars(vr).ok_or_else(|| FmuError::BadArgument(format!("{what}: no variable has value reference {vr}")))?;
                    v.extend(first..first + count as u32);
                }
                Ok(v)
            };
            let (u, k) = (expand(unknowns, nu, "unknowns")?, expand(knowns, nk, "knowns")?);
            let (n_seed, n_out) = if adjoint { (u.len(), k.len()) } else { (k.len(), u.len()) };
            if ns != n_seed || no != n_out {
                return Err(FmuError::BadArgument(format!(
                    "nSeed = {ns}, nSensitivity = {no}: the variables have {n_seed} and {n_out} elements"
                )));
            }
            let (s, o) = (slice(seed, ns, "seed")?, slice_mut(out, no, "sensitivity")?);
            if adjoint {
                i.adjoint_derivative(&u, &k, s, o)
            } else {
                i.directional_derivative(&u, &k, s, o)
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
    c: *mut c_void,
    u: *const u32,
    nu: usize,
    k: *const u32,
    nk: usize,
    s: *const f64,
    ns: usize,
    o: *mut f64,
    no: usize,
) -> Status {
    unsafe { derivatives(c, "fmi3GetDirectionalDerivative", false, u, nu, k, nk, s, ns, o, no) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetAdjointDerivative(
    c: *mut c_void,
    u: *const u32,
    nu: usize,
    k: *const u32,
    nk: usize,
    s: *const f64,
    ns: usize,
    o: *mut f64,
    no: usize,
) -> Status {
    unsafe { derivatives(c, "fmi3GetAdjointDerivative", true, u, nu, k, nk, s, ns, o, no) }
}

/// Write `false` to each of the FMI 3.0 flags the model never raises (NULL is refused).
unsafe fn no_flags(flags: &[*mut bool]) -> Result<(), FmuError> {
    for &f in flags {
        // SAFETY: the importer's output pointers.
        *unsafe { out_ptr(f, "an output flag") }? = false;
    }
    Ok(())
}

#[no_mangle]
pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
    c: *mut c_void,
    a: *mut bool,
    b: *mut bool,
    d: *mut bool,
    e: *mut bool,
    f: *mut bool,
    t: *mut f64,
) -> Status {
    unsafe {
        call(c, "fmi3UpdateDiscreteStates", |i| {
            let r = i.new_discrete_states()?;
            no_flags(&[a, b, d, e, f])?;
            *out_ptr(t, "nextEventTime")? = 0.0;
            Ok(r)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3CompletedIntegratorStep(c: *mut c_void, _no_set: bool, enter: *mut bool, terminate: *mut bool) -> Status {
    unsafe {
        call(c, "fmi3CompletedIntegratorStep", |i| i.completed_integrator_step().and_then(|r| no_flags(&[enter, terminate]).map(|()| r)))
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetTime(c: *mut c_void, t: f64) -> Status {
    unsafe { call(c, "fmi3SetTime", |i| i.set_time(t)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3SetContinuousStates(c: *mut c_void, x: *const f64, n: usize) -> Status {
    unsafe { call(c, "fmi3SetContinuousStates", |i| i.set_continuous_states(slice(x, n, "continuousStates")?)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(c: *mut c_void, d: *mut f64, n: usize) -> Status {
    unsafe { call(c, "fmi3GetContinuousStateDerivatives", |i| i.get_derivatives(slice_mut(d, n, "derivatives")?)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetEventIndicators(c: *mut c_void, _z: *mut f64, n: usize) -> Status {
    unsafe { call(c, "fmi3GetEventIndicators", |i| i.get_event_indicators(n)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetContinuousStates(c: *mut c_void, x: *mut f64, n: usize) -> Status {
    unsafe { call(c, "fmi3GetContinuousStates", |i| i.get_continuous_states(slice_mut(x, n, "continuousStates")?)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(c: *mut c_void, x: *mut f64, n: usize) -> Status {
    unsafe { call(c, "fmi3GetNominalsOfContinuousStates", |i| i.get_nominals(slice_mut(x, n, "nominals")?)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(c: *mut c_void, n: *mut usize) -> Status {
    unsafe { call(c, "fmi3GetNumberOfEventIndicators", |_| Ok((*out_ptr(n, "nEventIndicators")? = 0, Outcome::Ok).1)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(c: *mut c_void, n: *mut usize) -> Status {
    unsafe { call(c, "fmi3GetNumberOfContinuousStates", |_| Ok((*out_ptr(n, "nContinuousStates")? = 2 * ME_MODES, Outcome::Ok).1)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi3DoStep(
    c: *mut c_void,
    current: f64,
    h: f64,
    _no_set: bool,
    event: *mut bool,
    terminate: *mut bool,
    early: *mut bool,
    last: *mut f64,
) -> Status {
    unsafe {
        call(c, "fmi3DoStep", |i| {
            no_flags(&[event, terminate, early])?;
            let last = out_ptr(last, "lastSuccessfulTime")?;
            let r = i.do_step(current, h);
            *last = i.last_successful_time().unwrap_or(current);
            *out_ptr(terminate, "terminateSimulation")? = matches!(r, Err(FmuError::StepFailed { .. }));
            r
        })
    }
}
