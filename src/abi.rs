//! The unsafe plumbing both FMI ABIs share (src/fmi2/, src/fmi3/): the component an instance
//! pointer points to, the checked call of a safe [`Instance`] method (no panic crosses the C
//! boundary), and the checked reading of C arrays, strings and output pointers. FMI 2.0 and
//! 3.0 number their statuses alike (OK 0, Warning 1, Discard 2, Error 3), so one mapping serves.

use std::ffi::{c_char, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};

use crate::fmu::{FmuError, FmuResult, Instance, Outcome};

/// OK, Warning, Discard, Error in both FMI versions.
pub const OK: i32 = 0;
pub const WARNING: i32 = 1;
pub const DISCARD: i32 = 2;
pub const ERROR: i32 = 3;

/// What an instance pointer points to. `repr(C)` puts `magic` at offset 0, so the check of a
/// foreign pointer reads its first 8 bytes only (tests/fmu_fuzz_calls.rs passes foreign
/// pointers, under AddressSanitizer too).
#[repr(C)]
struct Component {
    magic: u64,
    instance: Instance,
}

const _: () = assert!(std::mem::offset_of!(Component, magic) == 0);

/// A new component holding `instance`, marked with the ABI's `magic`.
pub fn new_component(instance: Instance, magic: u64) -> *mut c_void {
    Box::into_raw(Box::new(Component { magic, instance })) as *mut c_void
}

/// Free a component (NULL and foreign pointers are ignored).
///
/// # Safety
/// `c` must be NULL or a pointer from [`new_component`] with this `magic`, not yet freed.
pub unsafe fn free_component(c: *mut c_void, magic: u64) {
    let comp = c as *mut Component;
    // SAFETY: see the contract; the magic is cleared before the memory is released.
    if !comp.is_null() && unsafe { (*comp).magic } == magic {
        let _ = catch_unwind(AssertUnwindSafe(|| unsafe {
            (*comp).magic = 0;
            drop(Box::from_raw(comp));
        }));
    }
}

pub fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    p.downcast_ref::<&str>().map(|s| s.to_string()).or_else(|| p.downcast_ref::<String>().cloned()).unwrap_or_else(|| "panic".into())
}

/// The status of a call's result: a failed step is Discard, every other error Error.
pub fn status(r: &FmuResult) -> i32 {
    match r {
        Ok(Outcome::Ok) => OK,
        Ok(Outcome::Warning) => WARNING,
        Ok(Outcome::Discard) | Err(FmuError::StepFailed { .. }) => DISCARD,
        Err(_) => ERROR,
    }
}

/// Run `f` on the instance behind `c` (NULL or foreign: Error) and turn its result into a
/// status: an error is logged and moves the instance to the error (or step-failed) state; a
/// panic is caught and leaves the instance in the error state.
///
/// # Safety
/// `c` must be NULL or a pointer from [`new_component`]; the importer must not call the same
/// instance from two threads at once (FMI 2.0 section 2.1.5, FMI 3.0 section 2.2.2).
pub unsafe fn call(c: *mut c_void, magic: u64, function: &'static str, f: impl FnOnce(&mut Instance) -> FmuResult) -> i32 {
    let comp = c as *mut Component;
    // SAFETY: see the contract: a live component's first 8 bytes are its magic.
    if comp.is_null() || unsafe { (*comp).magic } != magic {
        return ERROR;
    }
    // SAFETY: a live component, used by one thread at a time.
    let inst = unsafe { &mut (*comp).instance };
    let ptr: *mut Instance = inst;
    match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(r) => {
            if let Err(e) = &r {
                // SAFETY: `ptr` is the live instance; the closure's borrow has ended.
                unsafe { &mut *ptr }.fail(function, e);
            }
            status(&r)
        }
        Err(p) => {
            // SAFETY: as above.
            let inst = unsafe { &mut *ptr };
            let what = panic_text(p.as_ref());
            let _ = catch_unwind(AssertUnwindSafe(|| inst.fail_internal(function, &what)));
            ERROR
        }
    }
}

/// A slice from an FMI array argument: `n == 0` gives an empty slice whatever the pointer.
///
/// # Safety
/// A non-NULL `p` points to `n` values (the FMI calling convention).
pub unsafe fn slice<'a, T>(p: *const T, n: usize, what: &'static str) -> Result<&'a [T], FmuError> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(FmuError::BadArgument(format!("{what} is NULL but {n} values were announced")));
    }
    // SAFETY: see the contract.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

/// As [`slice`], writable.
///
/// # Safety
/// A non-NULL `p` points to `n` writable values.
pub unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &'static str) -> Result<&'a mut [T], FmuError> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(FmuError::BadArgument(format!("{what} is NULL but {n} values were announced")));
    }
    // SAFETY: see the contract.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

/// An output pointer (NULL is refused).
///
/// # Safety
/// A non-NULL `p` points to a writable value.
pub unsafe fn out_ptr<'a, T>(p: *mut T, what: &'static str) -> Result<&'a mut T, FmuError> {
    // SAFETY: see the contract.
    unsafe { p.as_mut() }.ok_or_else(|| FmuError::BadArgument(format!("{what} is NULL")))
}

/// A UTF-8 string argument (None: NULL or not UTF-8).
///
/// # Safety
/// A non-NULL `p` is NUL-terminated.
pub unsafe fn c_str<'a>(p: *const c_char) -> Option<&'a str> {
    // SAFETY: see the contract.
    (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_str().ok()).flatten()
}

/// A C string of `s` with any interior NUL replaced.
pub fn to_cstring(s: &str) -> CString {
    CString::new(s.replace('\0', "\u{FFFD}")).unwrap_or_default()
}

/// The opaque FMU-state handle of an instance's state id, and back (ids, never pointers: a
/// foreign or freed handle is refused by the instance, never dereferenced).
pub fn state_handle(id: u64) -> *mut c_void {
    id as usize as *mut c_void
}

pub fn state_id(s: *mut c_void) -> Result<u64, FmuError> {
    if s.is_null() {
        Err(FmuError::BadArgument("FMU state is NULL".into()))
    } else {
        Ok(s as usize as u64)
    }
}
