//! The FMI 2.0 co-simulation and Model Exchange interfaces: the only `unsafe` code and the only
//! `extern "C"` functions of the crate.
//!
//! Every function of the FMI 2.0 common, co-simulation and Model Exchange APIs is exported
//! unmangled; each one
//! checks its pointers, runs the safe [`instance::Instance`] method inside
//! `std::panic::catch_unwind` (no panic crosses the C boundary) and maps the outcome to an
//! `fmi2Status`. A function of the other interface than the instance's returns fmi2Error with
//! a logged reason. Several instances
//! are independent (no global mutable state) and may be used from different threads.

#![allow(non_snake_case)]
#![allow(clippy::missing_safety_doc)]

pub mod ffi;

use std::ffi::{c_char, c_void};
use std::panic::{catch_unwind, AssertUnwindSafe};

use ffi::*;

use crate::abi::{self, c_str, out_ptr, slice, slice_mut, state_handle, state_id, to_cstring};
use crate::fmu::logging::{Category, Level, Logger, Sink};
use crate::fmu::variables;
use crate::fmu::{FmuError, FmuResult, Instance, Interface, Outcome, Variant};

/// Marks a live FMI 2.0 instance (checked on every call; cleared by fmi2FreeInstance).
const MAGIC: u64 = 0x4d61_6750_6970_6532; // "MagPipe2"

fn level_status(level: Level) -> fmi2Status {
    match level {
        Level::Ok => fmi2Status_fmi2OK,
        Level::Warning => fmi2Status_fmi2Warning,
        Level::Discard => fmi2Status_fmi2Discard,
        Level::Error => fmi2Status_fmi2Error,
    }
}

/// The importer's logger callback with its environment pointer.
struct Callback {
    logger: unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...),
    environment: fmi2ComponentEnvironment,
    instance_name: std::ffi::CString,
}

// SAFETY: the callback and its environment pointer are handed to us by the importer for this
// instance; the FMI standard has the importer call one instance from one thread at a time, and
// a logger callback must be callable from whichever thread calls the instance.
unsafe impl Send for Callback {}

impl Callback {
    /// Deliver one message: passed as the argument of a `"%s"` format, so no text of ours is
    /// ever read as a format string.
    fn log(&self, level: Level, category: &str, message: &str) {
        let (msg, cat) = (to_cstring(message), to_cstring(category));
        const FORMAT: &[u8] = b"%s\0";
        // SAFETY: the importer gave us this logger for this instance. Every pointer passed is a
        // valid NUL-terminated string that outlives the call, as the variadic C signature expects.
        unsafe {
            (self.logger)(
                self.environment,
                self.instance_name.as_ptr(),
                level_status(level),
                cat.as_ptr(),
                FORMAT.as_ptr() as *const c_char,
                msg.as_ptr(),
            );
        }
    }
}

/// The instance's log sink.
fn sink(callback: Callback) -> Sink {
    Box::new(move |level, category, message| callback.log(level, category, message))
}

/// [`abi::call`] with the FMI 2.0 component's magic.
unsafe fn call(c: fmi2Component, function: &'static str, f: impl FnOnce(&mut Instance) -> FmuResult) -> fmi2Status {
    // SAFETY: forwarded contract of `abi::call`; its statuses are fmi2Status's numbers.
    unsafe { abi::call(c, MAGIC, function, f) as fmi2Status }
}

/// Log every call when logAll is on.
fn trace(inst: &Instance, message: impl FnOnce() -> String) {
    inst.log(Level::Ok, Category::All, message);
}

// ----- common functions --------------------------------------------------------------------

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    fmi2TypesPlatform.as_ptr() as *const c_char
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    fmi2Version.as_ptr() as *const c_char
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetDebugLogging", |inst| {
            let cats = slice(categories, nCategories, "categories")?;
            let mut names = Vec::with_capacity(cats.len());
            for &p in cats {
                names.push(c_str(p).ok_or_else(|| FmuError::BadArgument("a category name is NULL or not UTF-8".into()))?);
            }
            inst.set_debug_logging(loggingOn != 0, &names)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    _fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    let r = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: NULL callbacks are accepted; otherwise the struct is the importer's.
        let callbacks = unsafe { functions.as_ref() };
        let (logger_fn, env) = callbacks.map_or((None, std::ptr::null_mut()), |f| (f.logger, f.componentEnvironment));
        // SAFETY: NUL-terminated strings of the importer, or NULL.
        let name = unsafe { c_str(instanceName) };
        let instance_name = name.unwrap_or("");
        let callback = logger_fn.map(|logger| Callback { logger, environment: env, instance_name: to_cstring(instance_name) });
        let logger = Logger::new(callback.map(sink), instance_name, loggingOn != 0);
        let refuse = |msg: String| {
            logger.log(Level::Error, Category::Error, &format!("fmi2Instantiate: {msg}"));
            std::ptr::null_mut()
        };
        if name.is_none() {
            return refuse("instanceName is NULL or not UTF-8".into());
        }
        let interface = match fmuType {
            t if t == fmi2Type_fmi2CoSimulation => Interface::CoSimulation,
            t if t == fmi2Type_fmi2ModelExchange => Interface::ModelExchange,
            t => return refuse(format!("fmuType {t}: must be fmi2ModelExchange (0) or fmi2CoSimulation (1)")),
        };
        // SAFETY: as above.
        // The GUID says which FMU the library serves: MagPipe or MagPipePhysical.
        let variant = match unsafe { c_str(fmuGUID) } {
            Some(g) if g == variables::GUID => Variant::Regular,
            Some(g) if g == variables::PHYSICAL_GUID => Variant::Physical,
            g => {
                return refuse(format!(
                    "GUID {g:?} does not match this FMU's {} (MagPipePhysical: {})",
                    variables::GUID,
                    variables::PHYSICAL_GUID
                ))
            }
        };
        let inst = Instance::new(logger, interface, "fmi2", variant);
        trace(&inst, || format!("fmi2Instantiate({:?}): instantiated", inst.logger.instance_name()));
        abi::new_component(inst, MAGIC)
    }));
    r.unwrap_or(std::ptr::null_mut())
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    // SAFETY: `c` is NULL or came from fmi2Instantiate (the magic is checked).
    unsafe { abi::free_component(c, MAGIC) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetupExperiment", |inst| {
            trace(inst, || {
                format!(
                    "fmi2SetupExperiment(tolerance {toleranceDefined}: {tolerance}, start {startTime}, stop {stopTimeDefined}: {stopTime})"
                )
            });
            inst.setup_experiment((toleranceDefined != 0).then_some(tolerance), startTime, (stopTimeDefined != 0).then_some(stopTime))
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    unsafe {
        call(c, "fmi2EnterInitializationMode", |inst| {
            trace(inst, || "fmi2EnterInitializationMode".into());
            inst.enter_initialization_mode()
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    unsafe {
        call(c, "fmi2ExitInitializationMode", |inst| {
            trace(inst, || "fmi2ExitInitializationMode".into());
            inst.exit_initialization_mode()
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    unsafe {
        call(c, "fmi2Terminate", |inst| {
            trace(inst, || "fmi2Terminate".into());
            inst.terminate()
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    unsafe {
        call(c, "fmi2Reset", |inst| {
            trace(inst, || "fmi2Reset".into());
            inst.reset()
        })
    }
}

// ----- getting and setting values ------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2Real) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetReal", |inst| {
            let (vrs, out) = (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?);
            let r = inst.get_real(vrs, out);
            trace(inst, || format!("fmi2GetReal({vrs:?}) = {out:?}"));
            r
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetInteger", |inst| {
            let (vrs, out) = (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?);
            inst.get_integer(vrs, out)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetBoolean", |inst| {
            let (vrs, out) = (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?);
            let mut b = vec![false; vrs.len()];
            let r = inst.get_boolean(vrs, &mut b)?;
            for (o, x) in out.iter_mut().zip(b) {
                *o = x as fmi2Boolean;
            }
            Ok(r)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *mut fmi2String) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetString", |inst| {
            let (vrs, _) = (slice(vr, nvr, "vr")?, slice_mut(value, nvr, "value")?);
            inst.get_string(vrs)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(c: fmi2Component, vr: *const fmi2ValueReference, nvr: usize, value: *const fmi2Real) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetReal", |inst| {
            let (vrs, vals) = (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?);
            trace(inst, || format!("fmi2SetReal({vrs:?}, {vals:?})"));
            inst.set_real(vrs, vals)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetInteger", |inst| {
            let (vrs, vals) = (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?);
            trace(inst, || format!("fmi2SetInteger({vrs:?}, {vals:?})"));
            inst.set_integer(vrs, vals)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetBoolean", |inst| {
            let (vrs, vals) = (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?);
            trace(inst, || format!("fmi2SetBoolean({vrs:?}, {vals:?})"));
            let b: Vec<bool> = vals.iter().map(|&x| x != 0).collect();
            inst.set_boolean(vrs, &b)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetString", |inst| {
            let (vrs, _) = (slice(vr, nvr, "vr")?, slice(value, nvr, "value")?);
            inst.set_string(vrs)
        })
    }
}

// ----- FMU state ---------------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetFMUstate", |inst| {
            let slot = out_ptr(FMUstate, "FMUstate")?;
            let handle = if slot.is_null() { None } else { Some(state_id(*slot)?) };
            let id = inst.get_state(handle)?;
            *slot = state_handle(id);
            trace(inst, || format!("fmi2GetFMUstate -> {id:#x}"));
            Ok(Outcome::Ok)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetFMUstate", |inst| {
            let id = state_id(FMUstate)?;
            trace(inst, || format!("fmi2SetFMUstate({id:#x})"));
            inst.set_state(id)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        call(c, "fmi2FreeFMUstate", |inst| {
            // FMI 2.0: a NULL pointer or a NULL state is a no-op.
            let Some(slot) = FMUstate.as_mut() else { return Ok(Outcome::Ok) };
            if slot.is_null() {
                return Ok(Outcome::Ok);
            }
            let r = inst.free_state(state_id(*slot)?)?;
            *slot = std::ptr::null_mut();
            Ok(r)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(c: fmi2Component, FMUstate: fmi2FMUstate, size: *mut usize) -> fmi2Status {
    unsafe {
        call(c, "fmi2SerializedFMUstateSize", |inst| {
            let out = out_ptr(size, "size")?;
            *out = inst.serialize_state(state_id(FMUstate)?)?.len();
            Ok(Outcome::Ok)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SerializeFMUstate", |inst| {
            let bytes = inst.serialize_state(state_id(FMUstate)?)?;
            if size < bytes.len() {
                return Err(FmuError::BadArgument(format!("buffer of {size} bytes, the state needs {}", bytes.len())));
            }
            let out = slice_mut(serializedState as *mut u8, bytes.len(), "serializedState")?;
            out.copy_from_slice(&bytes);
            Ok(Outcome::Ok)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2DeSerializeFMUstate", |inst| {
            let slot = out_ptr(FMUstate, "FMUstate")?;
            let bytes = slice(serializedState as *const u8, size, "serializedState")?;
            let id = inst.deserialize_state(bytes)?;
            *slot = state_handle(id);
            Ok(Outcome::Ok)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    vUnknown_ref: *const fmi2ValueReference,
    nUnknown: usize,
    vKnown_ref: *const fmi2ValueReference,
    nKnown: usize,
    dvKnown: *const fmi2Real,
    dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetDirectionalDerivative", |inst| {
            let unknowns = slice(vUnknown_ref, nUnknown, "vUnknown_ref")?;
            let knowns = slice(vKnown_ref, nKnown, "vKnown_ref")?;
            let dv = slice(dvKnown, nKnown, "dvKnown")?;
            let out = slice_mut(dvUnknown, nUnknown, "dvUnknown")?;
            trace(inst, || format!("fmi2GetDirectionalDerivative({unknowns:?}, {knowns:?}, {dv:?})"));
            inst.directional_derivative(unknowns, knowns, dv, out)
        })
    }
}

// ----- co-simulation -----------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    order: *const fmi2Integer,
    value: *const fmi2Real,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetRealInputDerivatives", |inst| {
            let (vrs, orders, vals) = (slice(vr, nvr, "vr")?, slice(order, nvr, "order")?, slice(value, nvr, "value")?);
            trace(inst, || format!("fmi2SetRealInputDerivatives({vrs:?}, {orders:?}, {vals:?})"));
            inst.set_real_input_derivatives(vrs, orders, vals)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetRealOutputDerivatives", |_| {
            if nvr == 0 {
                Ok(Outcome::Ok)
            } else {
                Err(FmuError::Unsupported("output derivatives are not provided (maxOutputDerivativeOrder = 0)"))
            }
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2DoStep", |inst| {
            trace(inst, || {
                format!(
                    "fmi2DoStep(currentCommunicationPoint = {currentCommunicationPoint}, communicationStepSize = {communicationStepSize})"
                )
            });
            inst.do_step(currentCommunicationPoint, communicationStepSize)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    unsafe {
        call(c, "fmi2CancelStep", |_| {
            Err(FmuError::Unsupported("there is no asynchronous step to cancel (fmi2DoStep never returns fmi2Pending)"))
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(c: fmi2Component, _s: fmi2StatusKind, _value: *mut fmi2Status) -> fmi2Status {
    unsafe { call(c, "fmi2GetStatus", |inst| inst.no_status("fmi2GetStatus")) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Real) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetRealStatus", |inst| {
            if s != fmi2StatusKind_fmi2LastSuccessfulTime {
                return inst.no_status("fmi2GetRealStatus");
            }
            let out = out_ptr(value, "value")?;
            *out = inst.last_successful_time()?;
            Ok(Outcome::Ok)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(c: fmi2Component, _s: fmi2StatusKind, _value: *mut fmi2Integer) -> fmi2Status {
    unsafe { call(c, "fmi2GetIntegerStatus", |inst| inst.no_status("fmi2GetIntegerStatus")) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(c: fmi2Component, s: fmi2StatusKind, value: *mut fmi2Boolean) -> fmi2Status {
    unsafe {
        call(c, "fmi2GetBooleanStatus", |inst| {
            if s != fmi2StatusKind_fmi2Terminated {
                return inst.no_status("fmi2GetBooleanStatus");
            }
            let out = out_ptr(value, "value")?;
            *out = inst.terminated_status()? as fmi2Boolean;
            Ok(Outcome::Ok)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(c: fmi2Component, _s: fmi2StatusKind, _value: *mut fmi2String) -> fmi2Status {
    unsafe { call(c, "fmi2GetStringStatus", |inst| inst.no_status("fmi2GetStringStatus")) }
}

// ----- Model Exchange ----------------------------------------------------------------------

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterEventMode(c: fmi2Component) -> fmi2Status {
    unsafe { call(c, "fmi2EnterEventMode", |inst| inst.enter_event_mode()) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2NewDiscreteStates(c: fmi2Component, eventInfo: *mut fmi2EventInfo) -> fmi2Status {
    unsafe {
        call(c, "fmi2NewDiscreteStates", |inst| {
            let info = out_ptr(eventInfo, "fmi2EventInfo")?;
            let outcome = inst.new_discrete_states()?;
            // No events: nothing changed, no next time event.
            *info = fmi2EventInfo {
                newDiscreteStatesNeeded: 0,
                terminateSimulation: 0,
                nominalsOfContinuousStatesChanged: 0,
                valuesOfContinuousStatesChanged: 0,
                nextEventTimeDefined: 0,
                nextEventTime: 0.0,
            };
            Ok(outcome)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2EnterContinuousTimeMode(c: fmi2Component) -> fmi2Status {
    unsafe { call(c, "fmi2EnterContinuousTimeMode", |inst| inst.enter_continuous_time_mode()) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2CompletedIntegratorStep(
    c: fmi2Component,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
    enterEventMode: *mut fmi2Boolean,
    terminateSimulation: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        call(c, "fmi2CompletedIntegratorStep", |inst| {
            let enter = out_ptr(enterEventMode, "enterEventMode")?;
            let terminate = out_ptr(terminateSimulation, "terminateSimulation")?;
            let outcome = inst.completed_integrator_step()?;
            *enter = 0;
            *terminate = 0;
            Ok(outcome)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetTime(c: fmi2Component, time: fmi2Real) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetTime", |inst| {
            trace(inst, || format!("fmi2SetTime({time})"));
            inst.set_time(time)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2SetContinuousStates(c: fmi2Component, x: *const fmi2Real, nx: usize) -> fmi2Status {
    unsafe {
        call(c, "fmi2SetContinuousStates", |inst| {
            let x = slice(x, nx, "x")?;
            trace(inst, || format!("fmi2SetContinuousStates({x:?})"));
            inst.set_continuous_states(x)
        })
    }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetDerivatives(c: fmi2Component, derivatives: *mut fmi2Real, nx: usize) -> fmi2Status {
    unsafe { call(c, "fmi2GetDerivatives", |inst| inst.get_derivatives(slice_mut(derivatives, nx, "derivatives")?)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetEventIndicators(c: fmi2Component, _eventIndicators: *mut fmi2Real, ni: usize) -> fmi2Status {
    unsafe { call(c, "fmi2GetEventIndicators", |inst| inst.get_event_indicators(ni)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetContinuousStates(c: fmi2Component, x: *mut fmi2Real, nx: usize) -> fmi2Status {
    unsafe { call(c, "fmi2GetContinuousStates", |inst| inst.get_continuous_states(slice_mut(x, nx, "x")?)) }
}

#[no_mangle]
pub unsafe extern "C" fn fmi2GetNominalsOfContinuousStates(c: fmi2Component, x_nominal: *mut fmi2Real, nx: usize) -> fmi2Status {
    unsafe { call(c, "fmi2GetNominalsOfContinuousStates", |inst| inst.get_nominals(slice_mut(x_nominal, nx, "x_nominal")?)) }
}

// The exported functions have exactly the signatures of the FMI 2.0 headers (checked here at
// compile time against the header types of [`ffi`]).
const _: () = {
    let _: fmi2GetTypesPlatformTYPE = Some(fmi2GetTypesPlatform);
    let _: fmi2GetVersionTYPE = Some(fmi2GetVersion);
    let _: fmi2SetDebugLoggingTYPE = Some(fmi2SetDebugLogging);
    let _: fmi2InstantiateTYPE = Some(fmi2Instantiate);
    let _: fmi2FreeInstanceTYPE = Some(fmi2FreeInstance);
    let _: fmi2SetupExperimentTYPE = Some(fmi2SetupExperiment);
    let _: fmi2EnterInitializationModeTYPE = Some(fmi2EnterInitializationMode);
    let _: fmi2ExitInitializationModeTYPE = Some(fmi2ExitInitializationMode);
    let _: fmi2TerminateTYPE = Some(fmi2Terminate);
    let _: fmi2ResetTYPE = Some(fmi2Reset);
    let _: fmi2GetRealTYPE = Some(fmi2GetReal);
    let _: fmi2GetIntegerTYPE = Some(fmi2GetInteger);
    let _: fmi2GetBooleanTYPE = Some(fmi2GetBoolean);
    let _: fmi2GetStringTYPE = Some(fmi2GetString);
    let _: fmi2SetRealTYPE = Some(fmi2SetReal);
    let _: fmi2SetIntegerTYPE = Some(fmi2SetInteger);
    let _: fmi2SetBooleanTYPE = Some(fmi2SetBoolean);
    let _: fmi2SetStringTYPE = Some(fmi2SetString);
    let _: fmi2GetFMUstateTYPE = Some(fmi2GetFMUstate);
    let _: fmi2SetFMUstateTYPE = Some(fmi2SetFMUstate);
    let _: fmi2FreeFMUstateTYPE = Some(fmi2FreeFMUstate);
    let _: fmi2SerializedFMUstateSizeTYPE = Some(fmi2SerializedFMUstateSize);
    let _: fmi2SerializeFMUstateTYPE = Some(fmi2SerializeFMUstate);
    let _: fmi2DeSerializeFMUstateTYPE = Some(fmi2DeSerializeFMUstate);
    let _: fmi2GetDirectionalDerivativeTYPE = Some(fmi2GetDirectionalDerivative);
    let _: fmi2SetRealInputDerivativesTYPE = Some(fmi2SetRealInputDerivatives);
    let _: fmi2GetRealOutputDerivativesTYPE = Some(fmi2GetRealOutputDerivatives);
    let _: fmi2DoStepTYPE = Some(fmi2DoStep);
    let _: fmi2CancelStepTYPE = Some(fmi2CancelStep);
    let _: fmi2GetStatusTYPE = Some(fmi2GetStatus);
    let _: fmi2GetRealStatusTYPE = Some(fmi2GetRealStatus);
    let _: fmi2GetIntegerStatusTYPE = Some(fmi2GetIntegerStatus);
    let _: fmi2GetBooleanStatusTYPE = Some(fmi2GetBooleanStatus);
    let _: fmi2GetStringStatusTYPE = Some(fmi2GetStringStatus);
    let _: fmi2EnterEventModeTYPE = Some(fmi2EnterEventMode);
    let _: fmi2NewDiscreteStatesTYPE = Some(fmi2NewDiscreteStates);
    let _: fmi2EnterContinuousTimeModeTYPE = Some(fmi2EnterContinuousTimeMode);
    let _: fmi2CompletedIntegratorStepTYPE = Some(fmi2CompletedIntegratorStep);
    let _: fmi2SetTimeTYPE = Some(fmi2SetTime);
    let _: fmi2SetContinuousStatesTYPE = Some(fmi2SetContinuousStates);
    let _: fmi2GetDerivativesTYPE = Some(fmi2GetDerivatives);
    let _: fmi2GetEventIndicatorsTYPE = Some(fmi2GetEventIndicators);
    let _: fmi2GetContinuousStatesTYPE = Some(fmi2GetContinuousStates);
    let _: fmi2GetNominalsOfContinuousStatesTYPE = Some(fmi2GetNominalsOfContinuousStates);
};

#[allow(dead_code)]
fn _assert_send() {
    fn send<T: Send>() {}
    send::<Instance>();
    let _ = std::mem::size_of::<*mut c_void>();
}
