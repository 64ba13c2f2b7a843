//! The C boundary: the 34 exported `fmi2*` functions, and all of the crate's `unsafe` code.
//!
//! Every export has one shape: catch any panic (a panic becomes `fmi2Fatal` plus a log line,
//! never an abort of the host), check the instance pointer, check the arrays, call one safe
//! method of [`Instance`], return its status. The instance is `Box::into_raw` in
//! fmi2Instantiate and `Box::from_raw` in fmi2FreeInstance; FMU states likewise.
#![allow(unsafe_code)]
#![allow(non_snake_case)] // the exported names are the standard's

mod types;

// The boundary turns panics into fmi2Fatal with catch_unwind, which needs unwinding panics.
#[cfg(panic = "abort")]
compile_error!("rescue-fmu must be built with panic = \"unwind\": its C boundary catches panics");

use crate::fmi::{Func, Status, StatusKind};
use crate::instance::{Instance, ModelData};
use crate::logger::LogSink;
use std::ffi::{c_char, c_int, c_void, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
pub use types::*;

const COMPONENT_MAGIC: u64 = 0x5245_5343_5545_4230; // "RESCUEB0"
const STATE_MAGIC: u64 = 0x5245_5343_5545_5354; // "RESCUEST"

/// What an `fmi2Component` points to.
struct Component {
    magic: u64,
    instance: Instance,
    /// Strings handed out by the last fmi2GetString; valid until the next one.
    strings: Vec<CString>,
}

/// What an `fmi2FMUstate` points to.
struct FmuState {
    magic: u64,
    data: ModelData,
    /// The serialized bytes, once asked for (SerializedFMUstateSize then SerializeFMUstate).
    bytes: Option<Vec<u8>>,
}

fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        format!("panic: {s}")
    } else if let Some(s) = payload.downcast_ref::<String>() {
        format!("panic: {s}")
    } else {
        "panic".into()
    }
}

/// A NUL-free C copy of `s` (NUL bytes are shown as `\0`).
fn c_string(s: &str) -> CString {
    CString::new(s.replace('\0', "\\0")).unwrap_or_default()
}

/// The panic boundary and instance check shared by every export taking an `fmi2Component`.
fn with_component(
    c: Fmi2Component,
    f: Func,
    body: impl FnOnce(&mut Component) -> Status,
) -> Fmi2Status {
    if c.is_null() {
        return Status::Error.code(); // nobody to log through
    }
    let ptr = c.cast::<Component>();
    // SAFETY: a non-NULL component is, by the FMI contract, a pointer fmi2Instantiate returned
    // and fmi2FreeInstance has not yet freed; it is used by one thread at a time.
    let comp = unsafe { &mut *ptr };
    if comp.magic != COMPONENT_MAGIC {
        return Status::Error.code();
    }
    match catch_unwind(AssertUnwindSafe(|| body(comp))) {
        Ok(status) => status.code(),
        Err(payload) => {
            let msg = panic_message(payload.as_ref());
            // `fatal` sets the state before logging, so even a second panic leaves it Fatal.
            let _ = catch_unwind(AssertUnwindSafe(|| comp.instance.fatal(f, &msg)));
            Status::Fatal.code()
        }
    }
}

/// `n` elements at `p` as a slice; `None` for NULL (with `n > 0`), misaligned or oversized.
///
/// # Safety
/// A non-NULL `p` must point to `n` initialised `T`s that stay valid and unaliased for `'a`.
unsafe fn slice<'a, T>(p: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        return Some(&[]);
    }
    if p.is_null() || !p.is_aligned() || n > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return None;
    }
    // SAFETY: non-NULL, aligned, within isize::MAX bytes; validity is the caller's promise.
    Some(unsafe { std::slice::from_raw_parts(p, n) })
}

/// Mutable counterpart of [`slice`].
///
/// # Safety
/// As for [`slice`], and nothing else may access the memory during `'a`.
unsafe fn slice_mut<'a, T>(p: *mut T, n: usize) -> Option<&'a mut [T]> {
    if n == 0 {
        return Some(&mut []);
    }
    if p.is_null() || !p.is_aligned() || n > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return None;
    }
    // SAFETY: as in `slice`; exclusive access is the caller's promise.
    Some(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

fn bad_array(inst: &mut Instance, f: Func, name: &str, n: usize) -> Status {
    inst.error(
        f,
        &format!("argument {name} is NULL or misaligned while its length is {n}"),
    )
}

/// The C string at `p` as UTF-8, or why not.
///
/// # Safety
/// A non-NULL `p` must point to a NUL-terminated string valid for `'a`.
unsafe fn utf8<'a>(p: *const c_char, what: &str) -> Result<&'a str, String> {
    if p.is_null() {
        return Err(format!("{what} is NULL"));
    }
    // SAFETY: non-NULL and NUL-terminated by the caller's promise.
    unsafe { CStr::from_ptr(p) }
        .to_str()
        .map_err(|_| format!("{what} is not UTF-8"))
}

/// The FMU state at `p`, if it is one of ours.
///
/// # Safety
/// A non-NULL `p` must be an `fmi2FMUstate` this library created and has not freed.
unsafe fn fmu_state<'a>(p: Fmi2FmuState) -> Option<&'a mut FmuState> {
    if p.is_null() {
        return None;
    }
    // SAFETY: see above; the magic number catches a pointer from another FMU.
    let s = unsafe { &mut *p.cast::<FmuState>() };
    (s.magic == STATE_MAGIC).then_some(s)
}

/// Stores `data` in `*state`: a new state if `*state` is NULL (GetFMUstate and
/// DeSerializeFMUstate allocate then), else overwrites the state it points to.
///
/// # Safety
/// `state` non-NULL, pointing to an fmi2FMUstate that is NULL or a state of this FMU.
unsafe fn store_state(
    inst: &mut Instance,
    f: Func,
    state: *mut Fmi2FmuState,
    data: ModelData,
) -> Status {
    // SAFETY: `state` is readable and writable by the caller's promise.
    let existing = unsafe { *state };
    if existing.is_null() {
        let boxed = Box::new(FmuState {
            magic: STATE_MAGIC,
            data,
            bytes: None,
        });
        // SAFETY: as above.
        unsafe { *state = Box::into_raw(boxed).cast::<c_void>() };
        return Status::Ok;
    }
    // SAFETY: a non-NULL *state is one of ours by the caller's promise (magic checked).
    match unsafe { fmu_state(existing) } {
        Some(s) => {
            s.data = data;
            s.bytes = None;
            Status::Ok
        }
        None => inst.error(f, "*FMUstate is not an FMU state of this FMU"),
    }
}

fn host_sink(logger: Fmi2CallbackLogger, env: Fmi2ComponentEnvironment, name: CString) -> LogSink {
    Box::new(move |status: Status, category: &str, message: &str| {
        let category = c_string(category);
        let message = c_string(message);
        // SAFETY: `logger` is the non-NULL callback the host passed to fmi2Instantiate, valid for
        // the instance's life; every string is NUL-terminated and outlives the call; the format
        // "%s" consumes exactly the one `char*` passed after it.
        unsafe {
            logger(
                env,
                name.as_ptr(),
                status.code(),
                category.as_ptr(),
                c"%s".as_ptr(),
                message.as_ptr(),
            )
        }
    })
}

// ----------------------------------------------------------------------------------------
// Instance-independent functions
// ----------------------------------------------------------------------------------------

/// `fmi2GetTypesPlatform`: "default" (returns a constant: nothing here can panic).
#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`: "2.0" (returns a constant: nothing here can panic).
#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: a new instance, or NULL (with a log line when a logger was given).
///
/// # Safety
/// Strings NULL or NUL-terminated; `functions` NULL or a valid `fmi2CallbackFunctions` whose
/// logger stays callable until fmi2FreeInstance.
#[no_mangle]
pub unsafe extern "C" fn fmi2Instantiate(
    instance_name: Fmi2String,
    fmu_type: c_int,
    fmu_guid: Fmi2String,
    fmu_resource_location: Fmi2String,
    functions: *const Fmi2CallbackFunctions,
    _visible: Fmi2Boolean,
    logging_on: Fmi2Boolean,
) -> Fmi2Component {
    let result = catch_unwind(AssertUnwindSafe(|| {
        if functions.is_null() {
            return std::ptr::null_mut();
        }
        // SAFETY: non-NULL and valid by the caller's promise; copied, not kept.
        let callbacks = unsafe { std::ptr::read(functions) };
        let Some(logger) = callbacks.logger else {
            return std::ptr::null_mut(); // FMI: never call a NULL logger; refuse instead
        };
        let env = callbacks.component_environment;
        // SAFETY: NULL or NUL-terminated by the caller's promise.
        let name = unsafe { opt_lossy(instance_name) }.unwrap_or_default();
        let sink = host_sink(
            logger,
            env,
            c_string(if name.is_empty() { "?" } else { &name }),
        );
        let mut sink = Some(sink);
        let mut log = |msg: &str| {
            if let Some(s) = sink.as_mut() {
                s(Status::Error, "logStatusError", msg);
            }
        };
        if fmu_type != 1 {
            log(&format!(
                "fmi2Instantiate: fmuType = {fmu_type}: this FMU supports Co-Simulation (1) only"
            ));
            return std::ptr::null_mut();
        }
        // SAFETY: as above.
        let guid = unsafe { opt_lossy(fmu_guid) }.unwrap_or_default();
        // SAFETY: as above.
        let location = unsafe { opt_lossy(fmu_resource_location) };
        let sink = sink.take().expect("sink is set above");
        match Instance::new(&name, &guid, location.as_deref(), sink, logging_on != 0) {
            Ok(instance) => Box::into_raw(Box::new(Component {
                magic: COMPONENT_MAGIC,
                instance,
                strings: Vec::new(),
            }))
            .cast::<c_void>(),
            Err(_) => std::ptr::null_mut(), // already logged
        }
    }));
    result.unwrap_or(std::ptr::null_mut())
}

/// # Safety
/// `p` NULL or a NUL-terminated string.
unsafe fn opt_lossy(p: *const c_char) -> Option<String> {
    if p.is_null() {
        None
    } else {
        // SAFETY: non-NULL and NUL-terminated by the caller's promise.
        Some(unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
    }
}

/// `fmi2FreeInstance`: frees the instance (NULL is ignored).
///
/// # Safety
/// `c` NULL or an instance from fmi2Instantiate not yet freed; not used afterwards.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
    if c.is_null() {
        return;
    }
    let _ = catch_unwind(AssertUnwindSafe(|| {
        let ptr = c.cast::<Component>();
        // SAFETY: `c` came from Box::into_raw in fmi2Instantiate and is freed exactly once.
        let comp = unsafe { &mut *ptr };
        if comp.magic != COMPONENT_MAGIC {
            return;
        }
        comp.magic = 0;
        // SAFETY: as above.
        drop(unsafe { Box::from_raw(ptr) });
    }));
}

// ----------------------------------------------------------------------------------------
// Life cycle
// ----------------------------------------------------------------------------------------

/// `fmi2SetDebugLogging`.
///
/// # Safety
/// `categories` NULL or `n` NUL-terminated strings.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: Fmi2Component,
    logging_on: Fmi2Boolean,
    n: usize,
    categories: *const Fmi2String,
) -> Fmi2Status {
    let f = Func::SetDebugLogging;
    with_component(c, f, |comp| {
        // SAFETY: `n` strings by the caller's promise.
        let Some(ptrs) = (unsafe { slice(categories, n) }) else {
            return bad_array(&mut comp.instance, f, "categories", n);
        };
        let mut names = Vec::with_capacity(n);
        for (i, p) in ptrs.iter().enumerate() {
            // SAFETY: each entry NUL-terminated by the caller's promise.
            match unsafe { utf8(*p, &format!("categories[{i}]")) } {
                Ok(s) => names.push(s),
                Err(e) => return comp.instance.error(f, &e),
            }
        }
        comp.instance.set_debug_logging(logging_on != 0, &names)
    })
}

/// `fmi2SetupExperiment`.
///
/// # Safety
/// `c` as for every instance function.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: Fmi2Component,
    _tolerance_defined: Fmi2Boolean,
    _tolerance: f64,
    start_time: f64,
    stop_time_defined: Fmi2Boolean,
    stop_time: f64,
) -> Fmi2Status {
    with_component(c, Func::SetupExperiment, |comp| {
        comp.instance
            .setup_experiment(start_time, (stop_time_defined != 0).then_some(stop_time))
    })
}

/// `fmi2EnterInitializationMode`.
///
/// # Safety
/// `c` NULL or a live instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
    with_component(c, Func::EnterInitializationMode, |comp| {
        comp.instance.enter_initialization_mode()
    })
}

/// `fmi2ExitInitializationMode`.
///
/// # Safety
/// `c` NULL or a live instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
    with_component(c, Func::ExitInitializationMode, |comp| {
        comp.instance.exit_initialization_mode()
    })
}

/// `fmi2Terminate`.
///
/// # Safety
/// `c` NULL or a live instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
    with_component(c, Func::Terminate, |comp| comp.instance.terminate())
}

/// `fmi2Reset`.
///
/// # Safety
/// `c` NULL or a live instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
    with_component(c, Func::Reset, |comp| comp.instance.reset())
}

// ----------------------------------------------------------------------------------------
// Getters and setters
// ----------------------------------------------------------------------------------------

/// `fmi2GetReal`.
///
/// # Safety
/// `vr` and `value` NULL or `nvr` elements each.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut f64,
) -> Fmi2Status {
    let f = Func::GetReal;
    with_component(c, f, |comp| {
        // SAFETY: `nvr` elements by the caller's promise.
        let Some(vr) = (unsafe { slice(vr, nvr) }) else {
            return bad_array(&mut comp.instance, f, "vr", nvr);
        };
        // SAFETY: as above.
        let Some(out) = (unsafe { slice_mut(value, nvr) }) else {
            return bad_array(&mut comp.instance, f, "value", nvr);
        };
        comp.instance.get_real(vr, out)
    })
}

/// `fmi2GetInteger`.
///
/// # Safety
/// `vr` and `value` NULL or `nvr` elements each.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut c_int,
) -> Fmi2Status {
    let f = Func::GetInteger;
    with_component(c, f, |comp| {
        // SAFETY: `nvr` elements by the caller's promise.
        let Some(vr) = (unsafe { slice(vr, nvr) }) else {
            return bad_array(&mut comp.instance, f, "vr", nvr);
        };
        // SAFETY: as above.
        let Some(out) = (unsafe { slice_mut(value, nvr) }) else {
            return bad_array(&mut comp.instance, f, "value", nvr);
        };
        comp.instance.get_integer(vr, out)
    })
}

/// `fmi2GetBoolean`.
///
/// # Safety
/// `vr` and `value` NULL or `nvr` elements each.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    let f = Func::GetBoolean;
    with_component(c, f, |comp| {
        // SAFETY: `nvr` elements by the caller's promise.
        let Some(vr) = (unsafe { slice(vr, nvr) }) else {
            return bad_array(&mut comp.instance, f, "vr", nvr);
        };
        // SAFETY: as above.
        let Some(out) = (unsafe { slice_mut(value, nvr) }) else {
            return bad_array(&mut comp.instance, f, "value", nvr);
        };
        let mut flags = vec![false; nvr];
        let status = comp.instance.get_boolean(vr, &mut flags);
        if status <= Status::Warning {
            for (o, b) in out.iter_mut().zip(flags) {
                *o = c_int::from(b);
            }
        }
        status
    })
}

/// `fmi2GetString`: the strings stay valid until the next fmi2GetString on this instance.
///
/// # Safety
/// `vr` and `value` NULL or `nvr` elements each.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *mut Fmi2String,
) -> Fmi2Status {
    let f = Func::GetString;
    with_component(c, f, |comp| {
        // SAFETY: `nvr` elements by the caller's promise.
        let Some(vr) = (unsafe { slice(vr, nvr) }) else {
            return bad_array(&mut comp.instance, f, "vr", nvr);
        };
        // SAFETY: as above.
        let Some(out) = (unsafe { slice_mut(value, nvr) }) else {
            return bad_array(&mut comp.instance, f, "value", nvr);
        };
        let mut texts = vec![String::new(); nvr];
        let status = comp.instance.get_string(vr, &mut texts);
        if status <= Status::Warning {
            comp.strings = texts.iter().map(|s| c_string(s)).collect();
            for (o, s) in out.iter_mut().zip(&comp.strings) {
                *o = s.as_ptr();
            }
        }
        status
    })
}

/// `fmi2SetReal`.
///
/// # Safety
/// `vr` and `value` NULL or `nvr` elements each.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetReal(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const f64,
) -> Fmi2Status {
    let f = Func::SetReal;
    with_component(c, f, |comp| {
        // SAFETY: `nvr` elements by the caller's promise.
        let Some(vr) = (unsafe { slice(vr, nvr) }) else {
            return bad_array(&mut comp.instance, f, "vr", nvr);
        };
        // SAFETY: as above.
        let Some(values) = (unsafe { slice(value, nvr) }) else {
            return bad_array(&mut comp.instance, f, "value", nvr);
        };
        comp.instance.set_real(vr, values)
    })
}

/// `fmi2SetInteger`.
///
/// # Safety
/// `vr` and `value` NULL or `nvr` elements each.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetInteger(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const c_int,
) -> Fmi2Status {
    let f = Func::SetInteger;
    with_component(c, f, |comp| {
        // SAFETY: `nvr` elements by the caller's promise.
        let Some(vr) = (unsafe { slice(vr, nvr) }) else {
            return bad_array(&mut comp.instance, f, "vr", nvr);
        };
        // SAFETY: as above.
        let Some(values) = (unsafe { slice(value, nvr) }) else {
            return bad_array(&mut comp.instance, f, "value", nvr);
        };
        comp.instance.set_integer(vr, values)
    })
}

/// `fmi2SetBoolean`.
///
/// # Safety
/// `vr` and `value` NULL or `nvr` elements each.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2Boolean,
) -> Fmi2Status {
    let f = Func::SetBoolean;
    with_component(c, f, |comp| {
        // SAFETY: `nvr` elements by the caller's promise.
        let Some(vr) = (unsafe { slice(vr, nvr) }) else {
            return bad_array(&mut comp.instance, f, "vr", nvr);
        };
        // SAFETY: as above.
        let Some(values) = (unsafe { slice(value, nvr) }) else {
            return bad_array(&mut comp.instance, f, "value", nvr);
        };
        let flags: Vec<bool> = values.iter().map(|b| *b != 0).collect();
        comp.instance.set_boolean(vr, &flags)
    })
}

/// `fmi2SetString`.
///
/// # Safety
/// `vr` and `value` NULL or `nvr` elements each; each string NUL-terminated.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetString(
    c: Fmi2Component,
    vr: *const Fmi2ValueReference,
    nvr: usize,
    value: *const Fmi2String,
) -> Fmi2Status {
    let f = Func::SetString;
    with_component(c, f, |comp| {
        // SAFETY: `nvr` elements by the caller's promise.
        let Some(vr) = (unsafe { slice(vr, nvr) }) else {
            return bad_array(&mut comp.instance, f, "vr", nvr);
        };
        // SAFETY: as above.
        let Some(ptrs) = (unsafe { slice(value, nvr) }) else {
            return bad_array(&mut comp.instance, f, "value", nvr);
        };
        let mut texts = Vec::with_capacity(nvr);
        for (i, p) in ptrs.iter().enumerate() {
            // SAFETY: NUL-terminated by the caller's promise.
            match unsafe { utf8(*p, &format!("value[{i}]")) } {
                Ok(s) => texts.push(s),
                Err(e) => return comp.instance.error(f, &e),
            }
        }
        comp.instance.set_string(vr, &texts)
    })
}

// ----------------------------------------------------------------------------------------
// FMU states
// ----------------------------------------------------------------------------------------

/// `fmi2GetFMUstate`: a new state, or overwrites `*state` if it is one already.
///
/// # Safety
/// `state` NULL or pointing to NULL or to a state of this FMU.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, state: *mut Fmi2FmuState) -> Fmi2Status {
    let f = Func::GetFMUstate;
    with_component(c, f, |comp| {
        if state.is_null() {
            return comp.instance.error(f, "argument FMUstate is NULL");
        }
        let data = match comp.instance.get_fmu_state() {
            Ok(d) => d,
            Err(s) => return s,
        };
        // SAFETY: `state` is non-NULL and points to an fmi2FMUstate by the caller's promise.
        unsafe { store_state(&mut comp.instance, f, state, data) }
    })
}

/// `fmi2SetFMUstate`.
///
/// # Safety
/// `state` NULL or a state of this FMU.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, state: Fmi2FmuState) -> Fmi2Status {
    let f = Func::SetFMUstate;
    with_component(c, f, |comp| {
        // SAFETY: NULL or one of ours by the caller's promise (magic checked).
        match unsafe { fmu_state(state) } {
            Some(s) => comp.instance.set_fmu_state(&s.data),
            None => comp.instance.error(
                f,
                "argument FMUstate is NULL or not an FMU state of this FMU",
            ),
        }
    })
}

/// `fmi2FreeFMUstate`: frees `*state` and sets it to NULL (a NULL `*state` is a no-op).
///
/// # Safety
/// `state` NULL or pointing to NULL or to a state of this FMU not yet freed.
#[no_mangle]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: Fmi2Component,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    let f = Func::FreeFMUstate;
    with_component(c, f, |comp| {
        let status = comp.instance.check_state_call(f);
        if status != Status::Ok {
            return status;
        }
        if state.is_null() {
            return comp.instance.error(f, "argument FMUstate is NULL");
        }
        // SAFETY: non-NULL, points to an fmi2FMUstate by the caller's promise.
        let p = unsafe { *state };
        if p.is_null() {
            return Status::Ok;
        }
        // SAFETY: one of ours by the caller's promise (magic checked).
        match unsafe { fmu_state(p) } {
            Some(s) => {
                s.magic = 0;
                // SAFETY: `p` came from Box::into_raw in this module and is freed once: the
                // caller's pointer is set to NULL right after.
                drop(unsafe { Box::from_raw(p.cast::<FmuState>()) });
                // SAFETY: as above.
                unsafe { *state = std::ptr::null_mut() };
                Status::Ok
            }
            None => comp
                .instance
                .error(f, "*FMUstate is not an FMU state of this FMU"),
        }
    })
}

/// The serialized bytes of `s`, computed once.
fn state_bytes<'s>(inst: &mut Instance, f: Func, s: &'s mut FmuState) -> Result<&'s [u8], Status> {
    if s.bytes.is_none() {
        s.bytes = Some(inst.serialize_state(f, &s.data)?);
    }
    Ok(s.bytes.as_deref().unwrap_or_default())
}

/// `fmi2SerializedFMUstateSize`.
///
/// # Safety
/// `state` NULL or a state of this FMU; `size` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: Fmi2Component,
    state: Fmi2FmuState,
    size: *mut usize,
) -> Fmi2Status {
    let f = Func::SerializedFMUstateSize;
    with_component(c, f, |comp| {
        if size.is_null() {
            return comp.instance.error(f, "argument size is NULL");
        }
        // SAFETY: NULL or one of ours by the caller's promise (magic checked).
        let Some(s) = (unsafe { fmu_state(state) }) else {
            return comp.instance.error(
                f,
                "argument FMUstate is NULL or not an FMU state of this FMU",
            );
        };
        match state_bytes(&mut comp.instance, f, s) {
            Ok(bytes) => {
                // SAFETY: non-NULL and writable by the caller's promise.
                unsafe { *size = bytes.len() };
                Status::Ok
            }
            Err(status) => status,
        }
    })
}

/// `fmi2SerializeFMUstate`: `size` must be what fmi2SerializedFMUstateSize said.
///
/// # Safety
/// `state` NULL or a state of this FMU; `buffer` NULL or `size` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: Fmi2Component,
    state: Fmi2FmuState,
    buffer: *mut Fmi2Byte,
    size: usize,
) -> Fmi2Status {
    let f = Func::SerializeFMUstate;
    with_component(c, f, |comp| {
        // SAFETY: NULL or one of ours by the caller's promise (magic checked).
        let Some(s) = (unsafe { fmu_state(state) }) else {
            return comp.instance.error(
                f,
                "argument FMUstate is NULL or not an FMU state of this FMU",
            );
        };
        let bytes = match state_bytes(&mut comp.instance, f, s) {
            Ok(b) => b,
            Err(status) => return status,
        };
        if size != bytes.len() {
            let msg = format!(
                "size = {size}, but the state takes {} bytes (ask fmi2SerializedFMUstateSize)",
                bytes.len()
            );
            return comp.instance.error(f, &msg);
        }
        // SAFETY: `size` writable bytes by the caller's promise.
        let Some(out) = (unsafe { slice_mut(buffer.cast::<u8>(), size) }) else {
            return bad_array(&mut comp.instance, f, "serializedState", size);
        };
        out.copy_from_slice(bytes);
        Status::Ok
    })
}

/// `fmi2DeSerializeFMUstate`: a state from bytes made by fmi2SerializeFMUstate (in any process).
///
/// # Safety
/// `buffer` NULL or `size` readable bytes; `state` NULL or pointing to NULL or to a state of
/// this FMU.
#[no_mangle]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: Fmi2Component,
    buffer: *const Fmi2Byte,
    size: usize,
    state: *mut Fmi2FmuState,
) -> Fmi2Status {
    let f = Func::DeSerializeFMUstate;
    with_component(c, f, |comp| {
        if state.is_null() {
            return comp.instance.error(f, "argument FMUstate is NULL");
        }
        // SAFETY: `size` readable bytes by the caller's promise.
        let Some(bytes) = (unsafe { slice(buffer.cast::<u8>(), size) }) else {
            return bad_array(&mut comp.instance, f, "serializedState", size);
        };
        let data = match comp.instance.deserialize_state(bytes) {
            Ok(d) => d,
            Err(s) => return s,
        };
        // SAFETY: `state` is non-NULL and points to an fmi2FMUstate by the caller's promise.
        unsafe { store_state(&mut comp.instance, f, state, data) }
    })
}

// ----------------------------------------------------------------------------------------
// Not provided (the capability flags say so)
// ----------------------------------------------------------------------------------------

/// `fmi2GetDirectionalDerivative`: not provided (providesDirectionalDerivative = false).
///
/// # Safety
/// `c` NULL or a live instance; the arrays are not read.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: Fmi2Component,
    _v_unknown: *const Fmi2ValueReference,
    _n_unknown: usize,
    _v_known: *const Fmi2ValueReference,
    _n_known: usize,
    _dv_known: *const f64,
    _dv_unknown: *mut f64,
) -> Fmi2Status {
    let f = Func::GetDirectionalDerivative;
    with_component(c, f, |comp| {
        comp.instance
            .unsupported(f, "providesDirectionalDerivative = false")
    })
}

/// `fmi2SetRealInputDerivatives`: not provided (canInterpolateInputs = false).
///
/// # Safety
/// `c` NULL or a live instance; the arrays are not read.
#[no_mangle]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const c_int,
    _value: *const f64,
) -> Fmi2Status {
    let f = Func::SetRealInputDerivatives;
    with_component(c, f, |comp| {
        comp.instance.unsupported(f, "canInterpolateInputs = false")
    })
}

/// `fmi2GetRealOutputDerivatives`: not provided (maxOutputDerivativeOrder = 0).
///
/// # Safety
/// `c` NULL or a live instance; the arrays are not written.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: Fmi2Component,
    _vr: *const Fmi2ValueReference,
    _nvr: usize,
    _order: *const c_int,
    _value: *mut f64,
) -> Fmi2Status {
    let f = Func::GetRealOutputDerivatives;
    with_component(c, f, |comp| {
        comp.instance.unsupported(f, "maxOutputDerivativeOrder = 0")
    })
}

// ----------------------------------------------------------------------------------------
// Stepping and status
// ----------------------------------------------------------------------------------------

/// `fmi2DoStep`.
///
/// # Safety
/// `c` NULL or a live instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2DoStep(
    c: Fmi2Component,
    current_communication_point: f64,
    communication_step_size: f64,
    _no_set_fmu_state_prior_to_current_point: Fmi2Boolean,
) -> Fmi2Status {
    with_component(c, Func::DoStep, |comp| {
        comp.instance
            .do_step(current_communication_point, communication_step_size)
    })
}

/// `fmi2CancelStep`: steps are synchronous, so there is nothing to cancel.
///
/// # Safety
/// `c` NULL or a live instance.
#[no_mangle]
pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
    with_component(c, Func::CancelStep, |comp| comp.instance.cancel_step())
}

/// Writes `r`'s value through `out` (checked non-NULL) and returns the status.
///
/// # Safety
/// `out` NULL or writable.
unsafe fn put<T>(inst: &mut Instance, f: Func, out: *mut T, r: Result<T, Status>) -> Status {
    match r {
        Ok(v) if out.is_null() => {
            drop(v);
            inst.error(f, "argument value is NULL")
        }
        Ok(v) => {
            // SAFETY: non-NULL and writable by the caller's promise.
            unsafe { *out = v };
            Status::Ok
        }
        Err(s) => s,
    }
}

/// `fmi2GetStatus`.
///
/// # Safety
/// `value` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Status,
) -> Fmi2Status {
    let f = Func::GetStatus;
    with_component(c, f, |comp| {
        let r = comp
            .instance
            .get_status(StatusKind::from_code(kind))
            .map(Status::code);
        // SAFETY: NULL or writable by the caller's promise.
        unsafe { put(&mut comp.instance, f, value, r) }
    })
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime`.
///
/// # Safety
/// `value` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut f64,
) -> Fmi2Status {
    let f = Func::GetRealStatus;
    with_component(c, f, |comp| {
        let r = comp.instance.get_real_status(StatusKind::from_code(kind));
        // SAFETY: NULL or writable by the caller's promise.
        unsafe { put(&mut comp.instance, f, value, r) }
    })
}

/// `fmi2GetIntegerStatus`.
///
/// # Safety
/// `value` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut c_int,
) -> Fmi2Status {
    let f = Func::GetIntegerStatus;
    with_component(c, f, |comp| {
        let r = comp
            .instance
            .get_integer_status(StatusKind::from_code(kind));
        // SAFETY: NULL or writable by the caller's promise.
        unsafe { put(&mut comp.instance, f, value, r) }
    })
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated`.
///
/// # Safety
/// `value` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2Boolean,
) -> Fmi2Status {
    let f = Func::GetBooleanStatus;
    with_component(c, f, |comp| {
        let r = comp
            .instance
            .get_boolean_status(StatusKind::from_code(kind))
            .map(c_int::from);
        // SAFETY: NULL or writable by the caller's promise.
        unsafe { put(&mut comp.instance, f, value, r) }
    })
}

/// `fmi2GetStringStatus`.
///
/// # Safety
/// `value` NULL or writable.
#[no_mangle]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: Fmi2Component,
    kind: c_int,
    value: *mut Fmi2String,
) -> Fmi2Status {
    let f = Func::GetStringStatus;
    with_component(c, f, |comp| {
        // Never Ok: there is no string status to report.
        let r = comp
            .instance
            .get_string_status(StatusKind::from_code(kind))
            .map(|_| std::ptr::null());
        // SAFETY: NULL or writable by the caller's promise.
        unsafe { put(&mut comp.instance, f, value, r) }
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::RefCell;
    use std::rc::Rc;

    fn component(lines: Rc<RefCell<Vec<String>>>) -> Box<Component> {
        let sink: LogSink =
            Box::new(move |s, c, m| lines.borrow_mut().push(format!("{s:?} {c} {m}")));
        let instance = Instance::new("t", crate::GUID, None, sink, false).expect("instantiates");
        Box::new(Component {
            magic: COMPONENT_MAGIC,
            instance,
            strings: Vec::new(),
        })
    }

    #[test]
    fn a_panic_becomes_fatal_and_a_log_line() {
        let lines = Rc::new(RefCell::new(Vec::new()));
        let raw = Box::into_raw(component(lines.clone())).cast::<c_void>();
        let status = with_component(raw, Func::DoStep, |_| panic!("boom"));
        assert_eq!(status, Status::Fatal.code());
        let log = lines.borrow().join("\n");
        assert!(
            log.contains("Fatal logStatusFatal fmi2DoStep: internal error: panic: boom"),
            "{log}"
        );
        // After a fatal error only fmi2FreeInstance is allowed.
        // SAFETY: `raw` is live until the fmi2FreeInstance below.
        let s = unsafe { fmi2Reset(raw) };
        assert_eq!(s, Status::Error.code());
        // SAFETY: `raw` came from Box::into_raw above and is freed once.
        unsafe { fmi2FreeInstance(raw) };
    }

    #[test]
    fn null_component_is_an_error_not_a_crash() {
        // SAFETY: NULL is checked before any use.
        unsafe {
            assert_eq!(
                fmi2DoStep(std::ptr::null_mut(), 0.0, 0.1, 0),
                Status::Error.code()
            );
            assert_eq!(
                fmi2GetReal(
                    std::ptr::null_mut(),
                    std::ptr::null(),
                    1,
                    std::ptr::null_mut()
                ),
                3
            );
            fmi2FreeInstance(std::ptr::null_mut());
        }
    }
}
