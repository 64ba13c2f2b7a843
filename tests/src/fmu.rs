//! RescueBoat.so loaded as an FMI 2.0 importer loads it: `dlopen` (libloading), the 34 `fmi2*`
//! symbols looked up by name, a C logger callback, raw pointers and lengths.
//!
//! [`library_path`] builds the FMU binary with cargo (a no-op when it is up to date) in the
//! profile of the running test, so the tests never load a stale `.so`. The workspace root
//! doubles as the FMU's `resources/` folder: it holds `scenarios/` and `vessels/` in the same
//! layout as the packaged FMU.
#![allow(unsafe_code)] // this module is the C side of the boundary: all of it is FFI

use std::ffi::{c_char, c_int, c_uint, c_void, CStr, CString};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

/// `fmi2Component`.
pub type Component = *mut c_void;
/// `fmi2FMUstate`.
pub type FmuState = *mut c_void;

/// `fmi2OK`.
pub const OK: c_int = 0;
/// `fmi2Warning`.
pub const WARNING: c_int = 1;
/// `fmi2Discard`.
pub const DISCARD: c_int = 2;
/// `fmi2Error`.
pub const ERROR: c_int = 3;
/// `fmi2Fatal`.
pub const FATAL: c_int = 4;
/// `fmi2CoSimulation`.
pub const CO_SIMULATION: c_int = 1;
/// `fmi2LastSuccessfulTime`.
pub const LAST_SUCCESSFUL_TIME: c_int = 2;
/// `fmi2Terminated` (status kind).
pub const TERMINATED: c_int = 3;

/// The host logger as the FMU calls it: `(env, instance, status, category, "%s", message)`.
///
/// fmi2CallbackLogger is variadic; a Rust callee cannot be (C-variadic definitions are
/// unstable), so it takes the single `char*` the FMU always passes after its `"%s"` format as a
/// sixth parameter. On x86-64 System V and AArch64 Linux, integer and pointer arguments of a
/// variadic call travel in the same registers as those of a fixed one, so this is the same
/// call. Other platforms are not supported by these tests.
pub type LoggerFn = unsafe extern "C" fn(
    *mut c_void,
    *const c_char,
    c_int,
    *const c_char,
    *const c_char,
    *const c_char,
);

/// `fmi2CallbackFunctions`.
#[repr(C)]
#[derive(Debug)]
pub struct CallbackFunctions {
    /// `logger`.
    pub logger: Option<LoggerFn>,
    /// `allocateMemory`.
    pub allocate_memory: Option<unsafe extern "C" fn(usize, usize) -> *mut c_void>,
    /// `freeMemory`.
    pub free_memory: Option<unsafe extern "C" fn(*mut c_void)>,
    /// `stepFinished`.
    pub step_finished: Option<unsafe extern "C" fn(*mut c_void, c_int)>,
    /// `componentEnvironment`.
    pub component_environment: *mut c_void,
}

/// One line the FMU logged.
#[derive(Clone, Debug, PartialEq)]
pub struct LogLine {
    /// The instance name the FMU passed.
    pub instance: String,
    /// The fmi2Status of the message.
    pub status: c_int,
    /// The log category.
    pub category: String,
    /// The format argument (must be "%s").
    pub format: String,
    /// The message.
    pub message: String,
}

/// Collects what an instance logs; its address is the `componentEnvironment`.
#[derive(Debug, Default)]
pub struct Log {
    lines: Mutex<Vec<LogLine>>,
}

impl Log {
    /// Everything logged so far.
    pub fn lines(&self) -> Vec<LogLine> {
        self.lines.lock().map(|l| l.clone()).unwrap_or_default()
    }

    /// Forgets what was logged.
    pub fn clear(&self) {
        if let Ok(mut l) = self.lines.lock() {
            l.clear();
        }
    }

    /// All messages, one per line, for assertions and failure output.
    pub fn text(&self) -> String {
        self.lines()
            .iter()
            .map(|l| format!("[{} {}] {}", l.status, l.category, l.message))
            .collect::<Vec<_>>()
            .join("\n")
    }
}

fn lossy(p: *const c_char) -> String {
    if p.is_null() {
        return "<NULL>".into();
    }
    // SAFETY: the FMU passes NUL-terminated strings valid for the call.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

/// The logger callback: appends to the [`Log`] at `env`.
///
/// # Safety
/// `env` must be NULL or point to a live [`Log`]; the strings NULL or NUL-terminated.
pub unsafe extern "C" fn capture_logger(
    env: *mut c_void,
    instance: *const c_char,
    status: c_int,
    category: *const c_char,
    format: *const c_char,
    arg: *const c_char,
) {
    if env.is_null() {
        return;
    }
    // SAFETY: `env` is the &Log the test passed as componentEnvironment.
    let log = unsafe { &*env.cast::<Log>() };
    let line = LogLine {
        instance: lossy(instance),
        status,
        category: lossy(category),
        format: lossy(format),
        message: lossy(arg),
    };
    if let Ok(mut l) = log.lines.lock() {
        l.push(line);
    }
}

macro_rules! api {
    ($($field:ident: $sym:literal => fn($($arg:ty),*) $(-> $ret:ty)?;)*) => {
        /// The 34 functions of the FMU binary, looked up by name.
        #[allow(missing_docs)]
        #[derive(Debug)]
        pub struct Api {
            $(pub $field: unsafe extern "C" fn($($arg),*) $(-> $ret)?,)*
            _lib: libloading::Library,
        }

        impl Api {
            /// Loads the binary at `path` and every fmi2 function; a missing one is an error.
            pub fn load(path: &Path) -> Result<Api, String> {
                // SAFETY: loading a shared library runs its initialisers; the FMU has none
                // besides Rust's standard runtime set-up.
                let lib = unsafe { libloading::Library::new(path) }
                    .map_err(|e| format!("cannot load {}: {e}", path.display()))?;
                $(
                    // SAFETY: the symbol has this C signature in fmi2Functions.h.
                    let $field = unsafe {
                        *lib.get::<unsafe extern "C" fn($($arg),*) $(-> $ret)?>($sym.as_bytes())
                            .map_err(|e| format!("{}: missing {}: {e}", path.display(), $sym))?
                    };
                )*
                Ok(Api { $($field,)* _lib: lib })
            }
        }
    };
}

type Vr = c_uint;

api! {
    get_types_platform: "fmi2GetTypesPlatform" => fn() -> *const c_char;
    get_version: "fmi2GetVersion" => fn() -> *const c_char;
    set_debug_logging: "fmi2SetDebugLogging" => fn(Component, c_int, usize, *const *const c_char) -> c_int;
    instantiate: "fmi2Instantiate" => fn(*const c_char, c_int, *const c_char, *const c_char, *const CallbackFunctions, c_int, c_int) -> Component;
    free_instance: "fmi2FreeInstance" => fn(Component);
    setup_experiment: "fmi2SetupExperiment" => fn(Component, c_int, f64, f64, c_int, f64) -> c_int;
    enter_initialization_mode: "fmi2EnterInitializationMode" => fn(Component) -> c_int;
    exit_initialization_mode: "fmi2ExitInitializationMode" => fn(Component) -> c_int;
    terminate: "fmi2Terminate" => fn(Component) -> c_int;
    reset: "fmi2Reset" => fn(Component) -> c_int;
    get_real: "fmi2GetReal" => fn(Component, *const Vr, usize, *mut f64) -> c_int;
    get_integer: "fmi2GetInteger" => fn(Component, *const Vr, usize, *mut c_int) -> c_int;
    get_boolean: "fmi2GetBoolean" => fn(Component, *const Vr, usize, *mut c_int) -> c_int;
    get_string: "fmi2GetString" => fn(Component, *const Vr, usize, *mut *const c_char) -> c_int;
    set_real: "fmi2SetReal" => fn(Component, *const Vr, usize, *const f64) -> c_int;
    set_integer: "fmi2SetInteger" => fn(Component, *const Vr, usize, *const c_int) -> c_int;
    set_boolean: "fmi2SetBoolean" => fn(Component, *const Vr, usize, *const c_int) -> c_int;
    set_string: "fmi2SetString" => fn(Component, *const Vr, usize, *const *const c_char) -> c_int;
    get_fmu_state: "fmi2GetFMUstate" => fn(Component, *mut FmuState) -> c_int;
    set_fmu_state: "fmi2SetFMUstate" => fn(Component, FmuState) -> c_int;
    free_fmu_state: "fmi2FreeFMUstate" => fn(Component, *mut FmuState) -> c_int;
    serialized_fmu_state_size: "fmi2SerializedFMUstateSize" => fn(Component, FmuState, *mut usize) -> c_int;
    serialize_fmu_state: "fmi2SerializeFMUstate" => fn(Component, FmuState, *mut c_char, usize) -> c_int;
    deserialize_fmu_state: "fmi2DeSerializeFMUstate" => fn(Component, *const c_char, usize, *mut FmuState) -> c_int;
    get_directional_derivative: "fmi2GetDirectionalDerivative" => fn(Component, *const Vr, usize, *const Vr, usize, *const f64, *mut f64) -> c_int;
    set_real_input_derivatives: "fmi2SetRealInputDerivatives" => fn(Component, *const Vr, usize, *const c_int, *const f64) -> c_int;
    get_real_output_derivatives: "fmi2GetRealOutputDerivatives" => fn(Component, *const Vr, usize, *const c_int, *mut f64) -> c_int;
    do_step: "fmi2DoStep" => fn(Component, f64, f64, c_int) -> c_int;
    cancel_step: "fmi2CancelStep" => fn(Component) -> c_int;
    get_status: "fmi2GetStatus" => fn(Component, c_int, *mut c_int) -> c_int;
    get_real_status: "fmi2GetRealStatus" => fn(Component, c_int, *mut f64) -> c_int;
    get_integer_status: "fmi2GetIntegerStatus" => fn(Component, c_int, *mut c_int) -> c_int;
    get_boolean_status: "fmi2GetBooleanStatus" => fn(Component, c_int, *mut c_int) -> c_int;
    get_string_status: "fmi2GetStringStatus" => fn(Component, c_int, *mut *const c_char) -> c_int;
}

/// The workspace root (holds modelDescription/, scenarios/, vessels/).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from(".."))
}

/// Builds the FMU binary (`cargo build -p rescue-fmu --lib`, release if the running test is a
/// release build) once per process and returns its path.
///
/// # Panics
/// If cargo fails or the library is not where cargo puts it: the tests cannot run then.
pub fn library_path() -> PathBuf {
    static PATH: OnceLock<Result<PathBuf, String>> = OnceLock::new();
    PATH.get_or_init(build_library)
        .clone()
        .unwrap_or_else(|e| panic!("{e}"))
}

fn build_library() -> Result<PathBuf, String> {
    let exe = std::env::current_exe().map_err(|e| e.to_string())?;
    // target/<profile>/deps/<test>, or target/<profile>/<bench> for benches run directly
    let mut profile_dir = exe.parent().ok_or("no exe dir")?.to_path_buf();
    if profile_dir.file_name().is_some_and(|n| n == "deps") {
        profile_dir = profile_dir.parent().ok_or("no profile dir")?.to_path_buf();
    }
    let target_dir = profile_dir.parent().ok_or("no target dir")?.to_path_buf();
    let release = profile_dir.file_name().is_some_and(|n| n == "release");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut cmd = std::process::Command::new(cargo);
    cmd.current_dir(workspace_root())
        .args(["build", "--quiet", "-p", "rescue-fmu", "--lib"])
        .env("CARGO_TARGET_DIR", &target_dir);
    if release {
        cmd.arg("--release");
    }
    let out = cmd.output().map_err(|e| format!("cannot run cargo: {e}"))?;
    if !out.status.success() {
        return Err(format!(
            "cargo build -p rescue-fmu failed:\n{}",
            String::from_utf8_lossy(&out.stderr)
        ));
    }
    let lib = profile_dir.join("librescue_fmu.so");
    if lib.is_file() {
        Ok(lib)
    } else {
        Err(format!("{} was not built", lib.display()))
    }
}

/// The loaded FMU binary, once per process.
pub fn api() -> &'static Api {
    static API: OnceLock<Api> = OnceLock::new();
    API.get_or_init(|| Api::load(&library_path()).unwrap_or_else(|e| panic!("{e}")))
}

/// modelDescription.xml of the workspace.
pub fn model_description() -> &'static rescue_fmu::description::ModelDescription {
    static MD: OnceLock<rescue_fmu::description::ModelDescription> = OnceLock::new();
    MD.get_or_init(|| {
        let path = workspace_root().join("modelDescription/modelDescription.xml");
        let xml =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        rescue_fmu::description::parse(&xml).unwrap_or_else(|e| panic!("{e}"))
    })
}

/// The value reference of variable `name`, from modelDescription.xml.
///
/// # Panics
/// If there is no such variable (a typo in a test).
pub fn vr(name: &str) -> c_uint {
    model_description()
        .variables
        .iter()
        .find(|v| v.name == name)
        .map(|v| v.vr)
        .unwrap_or_else(|| panic!("no variable {name:?} in modelDescription.xml"))
}

/// `path` as a percent-encoded `file://` URI.
pub fn file_uri(path: &Path) -> String {
    let mut uri = String::from("file://");
    for b in path.to_string_lossy().bytes() {
        if b.is_ascii_alphanumeric() || b"/-._~".contains(&b) {
            uri.push(char::from(b));
        } else {
            uri.push_str(&format!("%{b:02X}"));
        }
    }
    uri
}

/// An `fmi2FMUstate` handed out by the FMU (or NULL); only the FMU makes non-NULL ones.
#[derive(Debug)]
pub struct State(FmuState);

impl State {
    /// The NULL state, for bad-call tests.
    pub fn null() -> State {
        State(std::ptr::null_mut())
    }

    /// Whether this is NULL.
    pub fn is_null(&self) -> bool {
        self.0.is_null()
    }

    /// The raw pointer, for direct calls.
    pub fn raw(&self) -> FmuState {
        self.0
    }
}

/// An instance of the FMU with its logger, freed on drop.
#[derive(Debug)]
pub struct Instance {
    /// The raw component (for bad-call tests).
    pub c: Component,
    /// What it logged.
    pub log: Box<Log>,
    _callbacks: Box<CallbackFunctions>,
}

/// How to instantiate.
#[derive(Clone, Debug)]
pub struct Options {
    /// Instance name.
    pub name: String,
    /// GUID passed to fmi2Instantiate.
    pub guid: String,
    /// Resource location URI (`None` = NULL).
    pub resources: Option<String>,
    /// fmuType.
    pub fmu_type: c_int,
    /// loggingOn.
    pub logging_on: bool,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            name: "boat".into(),
            guid: model_description().guid.clone(),
            resources: Some(file_uri(&workspace_root())),
            fmu_type: CO_SIMULATION,
            logging_on: false,
        }
    }
}

fn cs(s: &str) -> CString {
    CString::new(s).expect("test strings have no NUL")
}

impl Instance {
    /// fmi2Instantiate with `opts`; `Err(log)` when it returned NULL.
    pub fn try_new(opts: &Options) -> Result<Instance, Box<Log>> {
        let log = Box::<Log>::default();
        let callbacks = Box::new(CallbackFunctions {
            logger: Some(capture_logger),
            allocate_memory: None,
            free_memory: None,
            step_finished: None,
            component_environment: (&*log as *const Log).cast_mut().cast::<c_void>(),
        });
        let name = cs(&opts.name);
        let guid = cs(&opts.guid);
        let res = opts.resources.as_deref().map(cs);
        // SAFETY: valid strings and callbacks that outlive the instance (boxed, moved into it).
        let c = unsafe {
            (api().instantiate)(
                name.as_ptr(),
                opts.fmu_type,
                guid.as_ptr(),
                res.as_ref().map_or(std::ptr::null(), |r| r.as_ptr()),
                &*callbacks,
                0,
                c_int::from(opts.logging_on),
            )
        };
        if c.is_null() {
            return Err(log);
        }
        Ok(Instance {
            c,
            log,
            _callbacks: callbacks,
        })
    }

    /// fmi2Instantiate with default options.
    ///
    /// # Panics
    /// If instantiation fails.
    pub fn new() -> Instance {
        Self::try_new(&Options::default())
            .unwrap_or_else(|log| panic!("instantiate failed: {}", log.text()))
    }

    /// fmi2SetupExperiment(start, stop?).
    pub fn setup(&self, start: f64, stop: Option<f64>) -> c_int {
        // SAFETY: live instance.
        unsafe {
            (api().setup_experiment)(
                self.c,
                0,
                0.0,
                start,
                c_int::from(stop.is_some()),
                stop.unwrap_or(0.0),
            )
        }
    }

    /// fmi2EnterInitializationMode.
    pub fn enter_init(&self) -> c_int {
        // SAFETY: live instance.
        unsafe { (api().enter_initialization_mode)(self.c) }
    }

    /// fmi2ExitInitializationMode.
    pub fn exit_init(&self) -> c_int {
        // SAFETY: live instance.
        unsafe { (api().exit_initialization_mode)(self.c) }
    }

    /// Setup (start 0, stop as given), enter and exit initialization; panics unless all OK.
    ///
    /// # Panics
    /// If any of the three calls fails.
    pub fn initialize(&self, stop: Option<f64>) {
        assert_eq!(self.setup(0.0, stop), OK, "{}", self.log.text());
        assert_eq!(self.enter_init(), OK, "{}", self.log.text());
        assert_eq!(self.exit_init(), OK, "{}", self.log.text());
    }

    /// fmi2DoStep(t, h).
    pub fn step(&self, t: f64, h: f64) -> c_int {
        // SAFETY: live instance.
        unsafe { (api().do_step)(self.c, t, h, 1) }
    }

    /// fmi2Reset.
    pub fn reset(&self) -> c_int {
        // SAFETY: live instance.
        unsafe { (api().reset)(self.c) }
    }

    /// fmi2Terminate.
    pub fn terminate(&self) -> c_int {
        // SAFETY: live instance.
        unsafe { (api().terminate)(self.c) }
    }

    /// fmi2SetReal of (vr, value) pairs.
    pub fn set_reals(&self, pairs: &[(c_uint, f64)]) -> c_int {
        let vrs: Vec<c_uint> = pairs.iter().map(|p| p.0).collect();
        let vals: Vec<f64> = pairs.iter().map(|p| p.1).collect();
        // SAFETY: live instance, arrays of pairs.len().
        unsafe { (api().set_real)(self.c, vrs.as_ptr(), vrs.len(), vals.as_ptr()) }
    }

    /// fmi2SetInteger of (vr, value) pairs.
    pub fn set_integers(&self, pairs: &[(c_uint, c_int)]) -> c_int {
        let vrs: Vec<c_uint> = pairs.iter().map(|p| p.0).collect();
        let vals: Vec<c_int> = pairs.iter().map(|p| p.1).collect();
        // SAFETY: live instance, arrays of pairs.len().
        unsafe { (api().set_integer)(self.c, vrs.as_ptr(), vrs.len(), vals.as_ptr()) }
    }

    /// fmi2SetBoolean of (vr, value) pairs.
    pub fn set_booleans(&self, pairs: &[(c_uint, bool)]) -> c_int {
        let vrs: Vec<c_uint> = pairs.iter().map(|p| p.0).collect();
        let vals: Vec<c_int> = pairs.iter().map(|p| c_int::from(p.1)).collect();
        // SAFETY: live instance, arrays of pairs.len().
        unsafe { (api().set_boolean)(self.c, vrs.as_ptr(), vrs.len(), vals.as_ptr()) }
    }

    /// fmi2SetString of one value.
    pub fn set_string(&self, vr: c_uint, value: &str) -> c_int {
        let v = cs(value);
        let p = v.as_ptr();
        // SAFETY: live instance, one vr and one string.
        unsafe { (api().set_string)(self.c, &vr, 1, &p) }
    }

    /// fmi2GetReal of `vrs`; the status and the values.
    pub fn get_reals(&self, vrs: &[c_uint]) -> (c_int, Vec<f64>) {
        let mut out = vec![f64::NAN; vrs.len()];
        // SAFETY: live instance, arrays of vrs.len().
        let s = unsafe { (api().get_real)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (s, out)
    }

    /// One Real by name; panics unless the call is OK.
    ///
    /// # Panics
    /// If fmi2GetReal does not return fmi2OK.
    pub fn real(&self, name: &str) -> f64 {
        let (s, v) = self.get_reals(&[vr(name)]);
        assert_eq!(s, OK, "getReal {name}: {}", self.log.text());
        v[0]
    }

    /// fmi2GetInteger of `vrs`.
    pub fn get_integers(&self, vrs: &[c_uint]) -> (c_int, Vec<c_int>) {
        let mut out = vec![-1; vrs.len()];
        // SAFETY: live instance, arrays of vrs.len().
        let s = unsafe { (api().get_integer)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (s, out)
    }

    /// fmi2GetBoolean of `vrs`.
    pub fn get_booleans(&self, vrs: &[c_uint]) -> (c_int, Vec<bool>) {
        let mut out = vec![-1; vrs.len()];
        // SAFETY: live instance, arrays of vrs.len().
        let s = unsafe { (api().get_boolean)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (s, out.iter().map(|b| *b != 0).collect())
    }

    /// fmi2GetString of one value, copied out.
    pub fn get_string(&self, vr: c_uint) -> (c_int, Option<String>) {
        let mut p: *const c_char = std::ptr::null();
        // SAFETY: live instance, one vr and one out pointer.
        let s = unsafe { (api().get_string)(self.c, &vr, 1, &mut p) };
        let text = (!p.is_null()).then(|| lossy(p));
        (s, text)
    }

    /// fmi2GetFMUstate into a new state.
    pub fn get_state(&self) -> (c_int, State) {
        let mut st: FmuState = std::ptr::null_mut();
        // SAFETY: live instance, out pointer to NULL.
        let s = unsafe { (api().get_fmu_state)(self.c, &mut st) };
        (s, State(st))
    }

    /// fmi2SetFMUstate.
    pub fn set_state(&self, st: &State) -> c_int {
        // SAFETY: live instance; `st` from this FMU or NULL.
        unsafe { (api().set_fmu_state)(self.c, st.0) }
    }

    /// fmi2FreeFMUstate.
    pub fn free_state(&self, st: &mut State) -> c_int {
        // SAFETY: live instance; `st` from this FMU or NULL.
        unsafe { (api().free_fmu_state)(self.c, &mut st.0) }
    }

    /// fmi2SerializedFMUstateSize + fmi2SerializeFMUstate.
    pub fn serialize(&self, st: &State) -> Result<Vec<u8>, c_int> {
        let mut size = 0usize;
        // SAFETY: live instance; `st` from this FMU.
        let s = unsafe { (api().serialized_fmu_state_size)(self.c, st.0, &mut size) };
        if s != OK {
            return Err(s);
        }
        let mut buf = vec![0u8; size];
        // SAFETY: buffer of `size` bytes.
        let s = unsafe {
            (api().serialize_fmu_state)(self.c, st.0, buf.as_mut_ptr().cast::<c_char>(), size)
        };
        if s != OK {
            return Err(s);
        }
        Ok(buf)
    }

    /// fmi2DeSerializeFMUstate into a new state.
    pub fn deserialize(&self, bytes: &[u8]) -> (c_int, State) {
        let mut st: FmuState = std::ptr::null_mut();
        // SAFETY: live instance; buffer of bytes.len().
        let s = unsafe {
            (api().deserialize_fmu_state)(
                self.c,
                bytes.as_ptr().cast::<c_char>(),
                bytes.len(),
                &mut st,
            )
        };
        (s, State(st))
    }
}

impl Default for Instance {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: the instance is live and freed exactly once.
        unsafe { (api().free_instance)(self.c) };
    }
}

/// The names of the defined, global dynamic symbols of an ELF64 little-endian shared object.
pub fn exported_symbols(path: &Path) -> Result<Vec<String>, String> {
    let b = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let u16_at = |o: usize| b.get(o..o + 2).map(|s| u16::from_le_bytes([s[0], s[1]]));
    let u32_at = |o: usize| {
        b.get(o..o + 4)
            .map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
    };
    let u64_at = |o: usize| {
        b.get(o..o + 8).map(|s| {
            let mut a = [0u8; 8];
            a.copy_from_slice(s);
            u64::from_le_bytes(a)
        })
    };
    let bad = || format!("{}: not an ELF64 little-endian file", path.display());
    if b.get(..4) != Some(b"\x7fELF") || b.get(4) != Some(&2) || b.get(5) != Some(&1) {
        return Err(bad());
    }
    let shoff = u64_at(0x28).ok_or_else(bad)? as usize;
    let shentsize = usize::from(u16_at(0x3a).ok_or_else(bad)?);
    let shnum = usize::from(u16_at(0x3c).ok_or_else(bad)?);
    let section = |i: usize| -> Option<(u32, usize, usize, u32, usize)> {
        let o = shoff + i * shentsize;
        Some((
            u32_at(o + 4)?,             // sh_type
            u64_at(o + 0x18)? as usize, // sh_offset
            u64_at(o + 0x20)? as usize, // sh_size
            u32_at(o + 0x28)?,          // sh_link
            u64_at(o + 0x38)? as usize, // sh_entsize
        ))
    };
    const SHT_DYNSYM: u32 = 11;
    for i in 0..shnum {
        let (ty, off, size, link, entsize) = section(i).ok_or_else(bad)?;
        if ty != SHT_DYNSYM || entsize == 0 {
            continue;
        }
        let (_, stroff, strsize, _, _) = section(link as usize).ok_or_else(bad)?;
        let strtab = b.get(stroff..stroff + strsize).ok_or_else(bad)?;
        let mut names = Vec::new();
        for k in 0..size / entsize {
            let o = off + k * entsize;
            let name_off = u32_at(o).ok_or_else(bad)? as usize;
            let info = *b.get(o + 4).ok_or_else(bad)?;
            let shndx = u16_at(o + 6).ok_or_else(bad)?;
            let binding = info >> 4;
            if shndx == 0 || !(binding == 1 || binding == 2) {
                continue; // undefined, or local
            }
            let tail = strtab.get(name_off..).ok_or_else(bad)?;
            let end = tail.iter().position(|c| *c == 0).unwrap_or(tail.len());
            names.push(String::from_utf8_lossy(&tail[..end]).into_owned());
        }
        names.sort();
        return Ok(names);
    }
    Err(format!("{}: no .dynsym section", path.display()))
}
