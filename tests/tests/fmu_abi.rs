//! RescueBoat.so through its C ABI, loaded with libloading as an importer loads it: every bad
//! call gets fmi2Error (or NULL from fmi2Instantiate) with a log line saying what was wrong,
//! and the instance is then terminated cleanly as the standard says (fmi2Get*, fmi2Reset,
//! fmi2SetFMUstate and fmi2FreeInstance still work), never crashed.
#![allow(unsafe_code)] // calling a C library is the point of these tests

use rescue_tests::fmu::*;
use std::ffi::{c_char, c_int, c_uint, c_void, CStr};
use std::ptr::{null, null_mut};

fn ready() -> Instance {
    let i = Instance::new();
    i.initialize(None);
    i
}

/// The log holds a line at `status` whose message contains every one of `needles`.
#[track_caller]
fn assert_logged(i: &Instance, status: c_int, needles: &[&str]) {
    let hit = i
        .log
        .lines()
        .iter()
        .any(|l| l.status == status && needles.iter().all(|n| l.message.contains(n)));
    assert!(
        hit,
        "no log line at status {status} containing {needles:?}; log:\n{}",
        i.log.text()
    );
}

/// After an fmi2Error the instance is Terminated: no more steps, still readable, and Reset
/// brings it back to a working instance.
#[track_caller]
fn assert_terminated_then_usable_after_reset(i: &Instance) {
    let t = i.real("x"); // fmi2GetReal is allowed in Terminated when outputs exist
    assert!(t.is_finite());
    assert_eq!(
        i.step(0.0, 0.05),
        ERROR,
        "a terminated instance must refuse to step"
    );
    assert_logged(i, ERROR, &["Illegal call sequence"]);
    assert_eq!(i.reset(), OK, "{}", i.log.text());
    i.initialize(None);
    assert_eq!(i.step(0.0, 0.05), OK, "{}", i.log.text());
}

#[test]
fn exports_exactly_the_34_fmi2_functions() {
    let mut want: Vec<String> = rescue_fmu::FMI2_FUNCTIONS
        .iter()
        .map(|s| s.to_string())
        .collect();
    want.sort();
    let got = exported_symbols(&library_path()).expect("reads the ELF");
    assert_eq!(
        got, want,
        "the binary must export the fmi2 functions and nothing else"
    );
    let a = api(); // every symbol resolves
                   // SAFETY: constant strings from the library.
    unsafe {
        assert_eq!(CStr::from_ptr((a.get_version)()).to_str(), Ok("2.0"));
        assert_eq!(
            CStr::from_ptr((a.get_types_platform)()).to_str(),
            Ok("default")
        );
    }
}

#[test]
fn instantiate_refuses_bad_arguments_with_a_reason() {
    let wrong = Options {
        guid: "{00000000-0000-0000-0000-000000000000}".into(),
        ..Options::default()
    };
    let log = Instance::try_new(&wrong).expect_err("a wrong GUID must give NULL");
    let text = log.text();
    assert!(
        text.contains("wrong GUID") && text.contains("{00000000"),
        "{text}"
    );
    assert!(log
        .lines()
        .iter()
        .all(|l| l.instance == "boat" && l.format == "%s"));

    let me = Options {
        fmu_type: 0,
        ..Options::default()
    };
    let log = Instance::try_new(&me).expect_err("Model Exchange is not offered");
    assert!(log.text().contains("Co-Simulation"), "{}", log.text());

    let unnamed = Options {
        name: String::new(),
        ..Options::default()
    };
    let log = Instance::try_new(&unnamed).expect_err("an empty instance name is refused");
    assert!(
        log.text().contains("missing instance name"),
        "{}",
        log.text()
    );

    let name = c"x";
    let guid = std::ffi::CString::new(model_description().guid.clone()).unwrap();
    let no_logger = CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: null_mut(),
    };
    // SAFETY: valid strings; callbacks NULL or without a logger.
    unsafe {
        let c = (api().instantiate)(
            name.as_ptr(),
            CO_SIMULATION,
            guid.as_ptr(),
            null(),
            null(),
            0,
            0,
        );
        assert!(c.is_null(), "NULL callbacks");
        let c = (api().instantiate)(
            name.as_ptr(),
            CO_SIMULATION,
            guid.as_ptr(),
            null(),
            &no_logger,
            0,
            0,
        );
        assert!(
            c.is_null(),
            "a NULL logger must not be called, so the FMU refuses"
        );
        let log = Log::default();
        let cb = CallbackFunctions {
            logger: Some(capture_logger),
            component_environment: (&log as *const Log).cast_mut().cast::<c_void>(),
            ..no_logger
        };
        let c = (api().instantiate)(name.as_ptr(), CO_SIMULATION, null(), null(), &cb, 0, 0);
        assert!(c.is_null(), "a NULL GUID");
        assert!(log.text().contains("wrong GUID"), "{}", log.text());
    }
}

#[test]
fn a_bad_or_missing_resource_location_fails_initialization_with_the_reason() {
    for (location, needle) in [
        (Some("http://example.invalid/resources"), "not a file URI"),
        (None, "fmuResourceLocation is NULL"),
        (
            Some("file:///nonexistent/dir%20x"),
            "/nonexistent/dir x/scenarios/paper-table2.toml",
        ),
    ] {
        let i = Instance::try_new(&Options {
            resources: location.map(str::to_string),
            ..Options::default()
        })
        .unwrap_or_else(|log| panic!("instantiates without resources: {}", log.text()));
        assert_eq!(i.setup(0.0, None), OK);
        assert_eq!(i.enter_init(), OK);
        assert_eq!(i.exit_init(), ERROR, "no scenario to run");
        assert_logged(&i, ERROR, &["fmi2ExitInitializationMode", needle]);
        // With the scenario given as a path the instance works.
        assert_eq!(i.reset(), OK);
        let path = workspace_root().join("scenarios/paper-table2.toml");
        assert_eq!(
            i.set_string(vr("scenario"), path.to_str().unwrap()),
            OK,
            "{}",
            i.log.text()
        );
        i.initialize(None);
        assert_eq!(i.step(0.0, 0.1), OK, "{}", i.log.text());
    }
}

#[test]
fn a_null_instance_is_an_error_for_every_function() {
    let a = api();
    let c: Component = null_mut();
    let mut st: FmuState = null_mut();
    let mut x = 0.0;
    let mut k = 0;
    let mut p: *const c_char = null();
    let mut size = 0usize;
    // SAFETY: the FMU must check the NULL component before touching anything.
    unsafe {
        let statuses = [
            (a.set_debug_logging)(c, 1, 0, null()),
            (a.setup_experiment)(c, 0, 0.0, 0.0, 0, 0.0),
            (a.enter_initialization_mode)(c),
            (a.exit_initialization_mode)(c),
            (a.terminate)(c),
            (a.reset)(c),
            (a.get_real)(c, null(), 0, null_mut()),
            (a.get_integer)(c, null(), 0, null_mut()),
            (a.get_boolean)(c, null(), 0, null_mut()),
            (a.get_string)(c, null(), 0, null_mut()),
            (a.set_real)(c, null(), 0, null()),
            (a.set_integer)(c, null(), 0, null()),
            (a.set_boolean)(c, null(), 0, null()),
            (a.set_string)(c, null(), 0, null()),
            (a.get_fmu_state)(c, &mut st),
            (a.set_fmu_state)(c, st),
            (a.free_fmu_state)(c, &mut st),
            (a.serialized_fmu_state_size)(c, st, &mut size),
            (a.serialize_fmu_state)(c, st, null_mut(), 0),
            (a.deserialize_fmu_state)(c, null(), 0, &mut st),
            (a.get_directional_derivative)(c, null(), 0, null(), 0, null(), null_mut()),
            (a.set_real_input_derivatives)(c, null(), 0, null(), null()),
            (a.get_real_output_derivatives)(c, null(), 0, null(), null_mut()),
            (a.do_step)(c, 0.0, 0.1, 0),
            (a.cancel_step)(c),
            (a.get_status)(c, 0, &mut k),
            (a.get_real_status)(c, LAST_SUCCESSFUL_TIME, &mut x),
            (a.get_integer_status)(c, 0, &mut k),
            (a.get_boolean_status)(c, TERMINATED, &mut k),
            (a.get_string_status)(c, 0, &mut p),
        ];
        for (n, s) in statuses.iter().enumerate() {
            assert_eq!(*s, ERROR, "call {n} with a NULL instance");
        }
        (a.free_instance)(c); // must be a no-op
    }
}

#[test]
fn null_arrays_are_errors_naming_the_argument() {
    let a = api();
    let x = vr("x");
    type Case = Box<dyn Fn(&Instance) -> c_int>;
    let cases: Vec<(&str, Case, &[&str])> = vec![
        // SAFETY (all cases): a live instance; the NULL arguments are what is tested.
        (
            "GetReal vr",
            Box::new(move |i: &Instance| unsafe {
                (a.get_real)(i.c, null(), 2, [0.0f64; 2].as_mut_ptr())
            }),
            &["vr", "NULL"],
        ),
        (
            "GetReal value",
            Box::new(move |i: &Instance| unsafe { (a.get_real)(i.c, &x, 1, null_mut()) }),
            &["value", "NULL"],
        ),
        (
            "SetReal value",
            Box::new(move |i: &Instance| unsafe { (a.set_real)(i.c, &x, 1, null()) }),
            &["value", "NULL"],
        ),
        (
            "GetString value",
            Box::new(move |i: &Instance| unsafe { (a.get_string)(i.c, &x, 1, null_mut()) }),
            &["value", "NULL"],
        ),
        (
            "SetString element",
            Box::new(move |i: &Instance| unsafe {
                (a.set_string)(i.c, &vr("mode"), 1, [null::<c_char>()].as_ptr())
            }),
            &["value[0]", "NULL"],
        ),
        (
            "GetString into NULL vr",
            Box::new(move |i: &Instance| unsafe {
                (a.get_string)(i.c, null(), 1, [null::<c_char>()].as_mut_ptr())
            }),
            &["vr", "NULL"],
        ),
        (
            "GetFMUstate",
            Box::new(|i: &Instance| unsafe { (a.get_fmu_state)(i.c, null_mut()) }),
            &["FMUstate", "NULL"],
        ),
        (
            "SetFMUstate",
            Box::new(|i: &Instance| unsafe { (a.set_fmu_state)(i.c, null_mut()) }),
            &["FMUstate"],
        ),
        (
            "SerializedFMUstateSize",
            Box::new(move |i: &Instance| unsafe {
                (a.serialized_fmu_state_size)(i.c, null_mut(), &mut 0usize)
            }),
            &["FMUstate"],
        ),
        (
            "SetDebugLogging",
            Box::new(|i: &Instance| unsafe { (a.set_debug_logging)(i.c, 1, 1, null()) }),
            &["categories", "NULL"],
        ),
        (
            "GetRealStatus value",
            Box::new(|i: &Instance| unsafe {
                (a.get_real_status)(i.c, LAST_SUCCESSFUL_TIME, null_mut())
            }),
            &["value", "NULL"],
        ),
    ];
    for (what, call, needles) in cases {
        let i = ready();
        assert_eq!(i.step(0.0, 0.1), OK);
        assert_eq!(call(&i), ERROR, "{what}");
        assert_logged(&i, ERROR, needles);
        assert_terminated_then_usable_after_reset(&i);
    }
    // Zero-length arrays may be NULL.
    let i = ready();
    // SAFETY: nvr = 0, nothing is read or written.
    unsafe {
        assert_eq!((a.get_real)(i.c, null(), 0, null_mut()), OK);
        assert_eq!((a.set_real)(i.c, null(), 0, null()), OK);
        assert_eq!((a.get_string)(i.c, null(), 0, null_mut()), OK);
    }
    assert_eq!(i.step(0.0, 0.1), OK, "{}", i.log.text());
}

#[test]
fn unknown_value_references_and_wrong_types_are_errors() {
    let a = api();
    type Case = Box<dyn Fn(&Instance) -> c_int>;
    let cases: Vec<(Case, Vec<&str>)> = vec![
        (
            Box::new(|i: &Instance| i.get_reals(&[vr("x"), 999]).0),
            vec!["vr[1] = 999", "not a value reference"],
        ),
        (
            Box::new(|i: &Instance| i.get_reals(&[vr("arrived")]).0),
            vec!["arrived", "Boolean", "not a Real"],
        ),
        (
            Box::new(|i: &Instance| i.get_integers(&[vr("psi")]).0),
            vec!["psi", "not a Integer"],
        ),
        (
            Box::new(|i: &Instance| i.get_booleans(&[vr("control_mode")]).0),
            vec!["control_mode", "not a Boolean"],
        ),
        (
            Box::new(|i: &Instance| i.get_string(vr("y")).0),
            vec!["not a String"],
        ),
        (
            Box::new(|i: &Instance| i.set_reals(&[(vr("x"), 1.0)])),
            vec!["x is an output"],
        ),
        (
            Box::new(|i: &Instance| i.set_integers(&[(vr("goal_x"), 1)])),
            vec!["goal_x", "not a Integer"],
        ),
        (
            // SAFETY: live instance, one vr and one value.
            Box::new(move |i: &Instance| unsafe { (a.set_boolean)(i.c, &vr("arrived"), 1, &1) }),
            vec!["arrived is an output"],
        ),
        (
            Box::new(|i: &Instance| i.set_reals(&[(4242, 1.0)])),
            vec!["4242", "not a value reference"],
        ),
    ];
    for (call, needles) in cases {
        let i = ready();
        assert_eq!(call(&i), ERROR, "{needles:?}");
        assert_logged(&i, ERROR, &needles);
        assert_terminated_then_usable_after_reset(&i);
    }
}

#[test]
fn bad_values_are_errors_naming_the_variable() {
    // Before initialization: parameters.
    for (set, needles) in [
        (("control_mode", 7), vec!["control_mode = 7", "expected 0"]),
        (("levels", 0), vec!["levels = 0"]),
    ] {
        let i = Instance::new();
        assert_eq!(i.set_integers(&[(vr(set.0), set.1)]), ERROR);
        assert_logged(&i, ERROR, &needles);
        assert_eq!(i.reset(), OK);
    }
    let i = Instance::new();
    assert_eq!(i.set_string(vr("mode"), "sideways"), ERROR);
    assert_logged(&i, ERROR, &["mode = \"sideways\"", "surface"]);
    assert_eq!(i.reset(), OK);
    assert_eq!(i.set_reals(&[(vr("rho0"), f64::NAN)]), ERROR);
    assert_logged(&i, ERROR, &["rho0", "NaN", "not a finite number"]);
}

#[test]
fn nan_and_infinite_inputs_are_rejected_and_the_instance_terminates_cleanly() {
    for (name, value) in [
        ("goal_x", f64::NAN),
        ("current_y", f64::INFINITY),
        ("disturbance_N", f64::NEG_INFINITY),
    ] {
        let i = ready();
        assert_eq!(i.step(0.0, 0.1), OK);
        let before = i.real("x");
        assert_eq!(
            i.set_reals(&[(vr("current_x"), 0.1), (vr(name), value)]),
            ERROR
        );
        assert_logged(&i, ERROR, &[name, "not a finite number"]);
        // Nothing of the failed call was applied, and the outputs are still readable.
        assert_eq!(i.real("current_x"), 0.0);
        assert_eq!(i.real("x"), before);
        assert_terminated_then_usable_after_reset(&i);
    }
}

#[test]
fn calls_out_of_sequence_are_illegal() {
    let a = api();
    let i = Instance::new();
    assert_eq!(i.step(0.0, 0.1), ERROR);
    assert_logged(
        &i,
        ERROR,
        &["fmi2DoStep", "Illegal call sequence", "Instantiated"],
    );
    assert_eq!(i.reset(), OK);
    assert_eq!(i.exit_init(), ERROR, "exit before enter");
    assert_eq!(i.reset(), OK);
    assert_eq!(
        i.get_reals(&[vr("x")]).0,
        ERROR,
        "no outputs before initialization mode"
    );
    assert_eq!(i.reset(), OK);
    assert_eq!(i.terminate(), ERROR, "terminate before initialization");
    assert_eq!(i.reset(), OK);

    let i = ready();
    assert_eq!(i.setup(0.0, None), ERROR, "setup after initialization");
    assert_logged(&i, ERROR, &["fmi2SetupExperiment", "Illegal call sequence"]);
    assert_eq!(i.reset(), OK);
    i.initialize(None);
    assert_eq!(i.enter_init(), ERROR);
    assert_eq!(i.reset(), OK);
    i.initialize(None);
    assert_eq!(
        i.set_reals(&[(vr("rho0"), 2.0)]),
        ERROR,
        "fixed parameter after init"
    );
    assert_logged(&i, ERROR, &["rho0 is a fixed parameter"]);
    assert_eq!(i.reset(), OK);
    i.initialize(None);
    // SAFETY: live instance; the unsupported calls read no arrays.
    unsafe {
        assert_eq!((a.cancel_step)(i.c), ERROR);
    }
    assert_eq!(i.reset(), OK);
    i.initialize(None);
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            (a.get_directional_derivative)(i.c, null(), 0, null(), 0, null(), null_mut()),
            ERROR
        );
    }
    assert_logged(
        &i,
        ERROR,
        &["not supported", "providesDirectionalDerivative"],
    );
    assert_eq!(i.reset(), OK);
    i.initialize(None);
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            (a.set_real_input_derivatives)(i.c, null(), 0, null(), null()),
            ERROR
        );
    }
    assert_logged(&i, ERROR, &["canInterpolateInputs"]);
    assert_eq!(i.reset(), OK);
    i.initialize(None);
    // SAFETY: as above.
    unsafe {
        assert_eq!(
            (a.get_real_output_derivatives)(i.c, null(), 0, null(), null_mut()),
            ERROR
        );
    }
    assert_logged(&i, ERROR, &["maxOutputDerivativeOrder"]);

    // Terminate, then: no steps, no inputs, outputs readable, Reset works.
    let i = ready();
    assert_eq!(i.step(0.0, 0.1), OK);
    assert_eq!(i.terminate(), OK);
    assert_eq!(i.set_reals(&[(vr("goal_x"), 5.0)]), ERROR);
    assert_terminated_then_usable_after_reset(&i);
}

#[test]
fn status_queries() {
    let a = api();
    let i = ready();
    assert_eq!(i.step(0.0, 0.25), OK);
    let mut t = f64::NAN;
    let mut k: c_int = -1;
    // SAFETY: live instance, valid out pointers.
    unsafe {
        assert_eq!((a.get_real_status)(i.c, LAST_SUCCESSFUL_TIME, &mut t), OK);
        assert_eq!(t, 0.25);
        assert_eq!((a.get_boolean_status)(i.c, TERMINATED, &mut k), OK);
        assert_eq!(k, 0);
        assert_eq!((a.get_status)(i.c, 0, &mut k), OK);
        assert_eq!(k, OK);
        // Nothing is pending.
        assert_eq!((a.get_integer_status)(i.c, 1, &mut k), DISCARD);
        assert_eq!(
            (a.get_status)(i.c, 99, &mut k),
            ERROR,
            "unknown status kind"
        );
    }
    assert_logged(&i, ERROR, &["unknown fmi2StatusKind"]);
}

#[test]
fn do_step_rejects_a_wrong_time_a_bad_step_and_a_step_past_stop_time() {
    let i = ready();
    assert_eq!(i.step(0.0, 0.1), OK);
    assert_eq!(
        i.step(0.1 + 1e-13, 0.1),
        OK,
        "rounding in the master's time is tolerated"
    );
    assert_eq!(i.step(0.0, 0.1), ERROR, "the FMU is at 0.2");
    assert_logged(&i, ERROR, &["currentCommunicationPoint = 0.0", "t = 0.2"]);

    for h in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        let i = ready();
        assert_eq!(i.step(0.0, h), ERROR, "h = {h}");
        assert_logged(&i, ERROR, &["communicationStepSize", "must be > 0"]);
    }

    let i = Instance::new();
    i.initialize(Some(1.0));
    assert_eq!(i.step(0.0, 0.6), OK);
    assert_eq!(i.step(0.6, 0.4), OK, "ending exactly at stopTime is fine");
    assert_eq!(i.step(1.0, 0.1), ERROR);
    assert_logged(&i, ERROR, &["past stopTime = 1"]);

    let i = Instance::new();
    assert_eq!(i.setup(5.0, Some(1.0)), ERROR, "stop before start");
}

#[test]
fn scenario_and_vessel_file_problems_are_clear_errors() {
    let dir = tempfile::tempdir().unwrap();
    let broken = dir.path().join("broken.toml");
    std::fs::write(&broken, "name = \"x\"\nstart = [0.0, 0.0\n").unwrap();
    let weird = dir.path().join("100%s%n%d.toml");
    let cases: Vec<(&str, String, Vec<String>)> = vec![
        (
            "scenario",
            "/nonexistent/dir/s.toml".into(),
            vec!["/nonexistent/dir/s.toml".into(), "not found".into()],
        ),
        (
            "scenario",
            broken.display().to_string(),
            vec![broken.display().to_string()],
        ),
        (
            "scenario",
            "name = 3\n".into(),
            vec!["scenario parameter".into()],
        ),
        (
            "scenario",
            weird.display().to_string(),
            vec!["100%s%n%d.toml".into()],
        ),
        (
            "vessel",
            "/nonexistent/v.toml".into(),
            vec!["vessel".into(), "/nonexistent/v.toml".into()],
        ),
        (
            "vessel",
            "m11 = \"heavy\"\n".into(),
            vec!["vessel parameter".into()],
        ),
    ];
    for (var, value, needles) in cases {
        let i = Instance::new();
        assert_eq!(i.set_string(vr(var), &value), ERROR, "{var} = {value}");
        let needles: Vec<&str> = needles.iter().map(String::as_str).collect();
        assert_logged(&i, ERROR, &needles);
        assert!(i
            .log
            .lines()
            .iter()
            .all(|l| l.format == "%s" && l.instance == "boat"));
        // Terminated cleanly; Reset gives the default scenario back.
        assert_eq!(i.step(0.0, 0.1), ERROR);
        assert_eq!(i.reset(), OK);
        i.initialize(None);
        assert_eq!(i.step(0.0, 0.1), OK, "{}", i.log.text());
        assert_eq!(
            i.get_string(vr(var)),
            (OK, Some(String::new())),
            "Reset restores the default"
        );
    }
}

#[test]
fn a_start_inside_an_obstacle_fails_initialization_naming_the_obstacle() {
    // Obstacle 0 of the paper's scene is a sphere of radius 3.9 m around (20, 20).
    let i = Instance::new();
    assert_eq!(i.set_reals(&[(vr("x0"), 20.0), (vr("y0"), 20.5)]), OK);
    assert_eq!(i.setup(0.0, None), OK);
    assert_eq!(i.enter_init(), OK);
    assert_eq!(i.exit_init(), ERROR);
    assert_logged(&i, ERROR, &["obstacle 0"]);
    assert_eq!(i.reset(), OK);
    assert_eq!(i.real_param("x0"), 0.0, "Reset forgets the override");
}

trait ParamExt {
    fn real_param(&self, name: &str) -> f64;
}

impl ParamExt for Instance {
    /// Parameters are readable from initialization mode on; read them via a state round trip
    /// of a fresh initialization.
    fn real_param(&self, name: &str) -> f64 {
        assert_eq!(self.setup(0.0, None), OK);
        assert_eq!(self.enter_init(), OK);
        let (s, v) = self.get_reals(&[vr(name)]);
        assert_eq!(s, OK, "{}", self.log.text());
        v[0]
    }
}

#[test]
fn fmu_state_bad_calls() {
    let i = ready();
    assert_eq!(i.step(0.0, 0.1), OK);
    let (s, mut st) = i.get_state();
    assert_eq!(s, OK);
    let bytes = i.serialize(&st).expect("serializes");
    let a = api();
    let mut wrong = vec![0u8; bytes.len() + 1];
    // SAFETY: live instance and state; a buffer one byte longer than asked for.
    let s = unsafe {
        (a.serialize_fmu_state)(
            i.c,
            st.raw(),
            wrong.as_mut_ptr().cast::<c_char>(),
            wrong.len(),
        )
    };
    assert_eq!(s, ERROR);
    assert_logged(&i, ERROR, &["size", "fmi2SerializedFMUstateSize"]);
    assert_eq!(
        i.set_state(&st),
        OK,
        "restoring the state revives the instance"
    );
    assert_eq!(i.step(0.1, 0.1), OK, "{}", i.log.text());

    for (bytes, needle) in [
        (b"definitely not a state".to_vec(), "bad magic"),
        (bytes[..bytes.len() / 2].to_vec(), "truncated"),
        (Vec::new(), "truncated"),
    ] {
        let j = ready();
        let (s, st2) = j.deserialize(&bytes);
        assert_eq!(s, ERROR);
        assert!(st2.is_null());
        assert_logged(&j, ERROR, &["fmi2DeSerializeFMUstate", needle]);
    }
    let mut flipped = bytes.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 1;
    let j = ready();
    assert_eq!(j.deserialize(&flipped).0, ERROR);
    assert_logged(&j, ERROR, &["checksum"]);

    assert_eq!(i.free_state(&mut st), OK);
    assert!(st.is_null(), "FreeFMUstate sets the pointer to NULL");
    assert_eq!(i.free_state(&mut st), OK, "freeing NULL is a no-op");
}

const OUTPUTS: [&str; 12] = [
    "x",
    "y",
    "psi",
    "u",
    "v",
    "r",
    "thrust_1",
    "thrust_2",
    "thrust_3",
    "Td_X",
    "Td_N",
    "clearance",
];

fn run(i: &Instance, t0: f64, steps: usize, h: f64) -> Vec<Vec<f64>> {
    let vrs: Vec<c_uint> = OUTPUTS.iter().map(|n| vr(n)).collect();
    let mut rows = Vec::with_capacity(steps);
    for k in 0..steps {
        let t = t0 + k as f64 * h;
        assert_eq!(i.step(t, h), OK, "{}", i.log.text());
        let (s, v) = i.get_reals(&vrs);
        assert_eq!(s, OK);
        rows.push(v);
    }
    rows
}

#[test]
fn fmu_state_round_trips_continue_identically_also_in_a_new_instance() {
    let h = 0.05;
    let i = ready();
    let _ = run(&i, 0.0, 200, h);
    let t = 200.0 * h;
    let (s, mut st) = i.get_state();
    assert_eq!(s, OK);
    let bytes = i.serialize(&st).unwrap();
    let first = run(&i, t, 300, h);

    assert_eq!(i.set_state(&st), OK);
    assert_eq!(run(&i, t, 300, h), first, "Get/SetFMUstate");

    // Deserialized into a fresh instance that never ran: the bytes are self-contained.
    let j = Instance::new();
    let (s, mut st2) = j.deserialize(&bytes);
    assert_eq!(s, OK, "{}", j.log.text());
    assert_eq!(j.set_state(&st2), OK, "{}", j.log.text());
    assert_eq!(run(&j, t, 300, h), first, "Serialize/DeSerialize");
    assert_eq!(j.free_state(&mut st2), OK);
    assert_eq!(i.free_state(&mut st), OK);
}

#[test]
fn two_instances_interleaved_do_not_see_each_other() {
    let h = 0.1;
    let alone_a = {
        let a = ready();
        run(&a, 0.0, 300, h)
    };
    let alone_b = {
        let b = Instance::new();
        assert_eq!(
            b.set_reals(&[(vr("goal_x"), 40.0), (vr("goal_y"), 0.0)]),
            OK
        );
        b.initialize(None);
        run(&b, 0.0, 300, h)
    };
    assert_ne!(
        alone_a, alone_b,
        "the two runs must differ for this test to mean anything"
    );
    let a = ready();
    let b = Instance::new();
    assert_eq!(
        b.set_reals(&[(vr("goal_x"), 40.0), (vr("goal_y"), 0.0)]),
        OK
    );
    b.initialize(None);
    let mut ra = Vec::new();
    let mut rb = Vec::new();
    for k in 0..300 {
        let t = k as f64 * h;
        ra.extend(run(&a, t, 1, h));
        rb.extend(run(&b, t, 1, h));
    }
    assert_eq!(ra, alone_a);
    assert_eq!(rb, alone_b);
}

#[test]
fn log_categories_follow_set_debug_logging() {
    let a = api();
    let i = Instance::new(); // loggingOn = false
    i.initialize(None);
    assert!(
        i.log.lines().iter().all(|l| l.status != OK),
        "no events with logging off:\n{}",
        i.log.text()
    );
    let cats = [c"logEvents".as_ptr()];
    // SAFETY: live instance, one category string.
    assert_eq!(
        unsafe { (a.set_debug_logging)(i.c, 1, 1, cats.as_ptr()) },
        OK
    );
    assert_eq!(i.reset(), OK);
    assert!(
        i.log
            .lines()
            .iter()
            .any(|l| l.status == OK && l.category == "logEvents"),
        "{}",
        i.log.text()
    );
    let bogus = [c"logNothing".as_ptr()];
    // SAFETY: as above.
    assert_eq!(
        unsafe { (a.set_debug_logging)(i.c, 1, 1, bogus.as_ptr()) },
        ERROR
    );
    assert_logged(&i, ERROR, &["logNothing", "not a log category"]);
}

#[test]
fn get_string_values_stay_valid_until_the_next_call() {
    let a = api();
    let i = Instance::new();
    assert_eq!(i.set_string(vr("mode"), "3d"), OK);
    assert_eq!(i.setup(0.0, None), OK);
    assert_eq!(i.enter_init(), OK);
    let vrs = [vr("mode"), vr("scenario")];
    let mut out: [*const c_char; 2] = [null(); 2];
    // SAFETY: live instance, two vrs and two out pointers.
    assert_eq!(
        unsafe { (a.get_string)(i.c, vrs.as_ptr(), 2, out.as_mut_ptr()) },
        OK
    );
    let _ = i.real("x0"); // other calls in between do not invalidate the strings
                          // SAFETY: the FMU keeps them until the next fmi2GetString.
    unsafe {
        assert_eq!(CStr::from_ptr(out[0]).to_str(), Ok("3d"));
        assert_eq!(CStr::from_ptr(out[1]).to_str(), Ok(""));
    }
}

#[test]
fn start_values_in_the_xml_are_the_values_in_use_on_the_default_scenario() {
    let i = Instance::new();
    assert_eq!(i.setup(0.0, None), OK);
    assert_eq!(i.enter_init(), OK);
    let mut checked = 0;
    for v in &model_description().variables {
        let Some(start) = v.start.as_deref() else {
            continue;
        };
        match v.ty.as_str() {
            "Real" => {
                let want: f64 = start.parse().unwrap();
                let got = i.real(&v.name);
                assert!(
                    (got - want).abs() <= 1e-12 * want.abs().max(1.0),
                    "{}: XML start {want}, in use {got}",
                    v.name
                );
            }
            "Integer" => {
                let (s, got) = i.get_integers(&[v.vr]);
                assert_eq!(s, OK);
                assert_eq!(got[0].to_string(), start, "{}", v.name);
            }
            "String" => {
                assert_eq!(
                    i.get_string(v.vr),
                    (OK, Some(start.to_string())),
                    "{}",
                    v.name
                );
            }
            "Boolean" => {
                let (s, got) = i.get_booleans(&[v.vr]);
                assert_eq!(s, OK);
                assert_eq!(got[0].to_string(), start, "{}", v.name);
            }
            other => panic!("unexpected start on a {other}"),
        }
        checked += 1;
    }
    // 29, then the moving harbour's 4 target and 8 × 6 obstacle inputs.
    assert_eq!(checked, 81, "every parameter and input has a start value");
}

/// Sets a force that drives the state out of the numbers and steps from `t` by 0.1 s until a
/// step is not OK: (its status, the time it started at). The outputs stay at that time.
fn step_until_discarded(k: &Instance, mut t: f64) -> (c_int, f64) {
    assert_eq!(
        k.set_reals(&[
            (vr("disturbance_X"), f64::MAX),
            (vr("disturbance_N"), f64::MAX)
        ]),
        OK
    );
    loop {
        let x = k.real("x");
        let s = k.step(t, 0.1);
        if s != OK || t > 10.0 {
            assert!(x.is_finite());
            assert_eq!(k.real("x"), x, "the outputs of the last successful time");
            return (s, t);
        }
        t += 0.1;
    }
}

#[test]
fn a_step_that_cannot_be_done_is_discarded_with_the_last_successful_time() {
    let a = api();
    let i = ready();
    let _ = run(&i, 0.0, 10, 0.1);
    let (_, mut saved) = i.get_state();
    let (status, t_fail) = step_until_discarded(&i, 1.0);
    assert_eq!(status, DISCARD, "{}", i.log.text());
    assert_logged(
        &i,
        DISCARD,
        &[
            "fmi2DoStep",
            "cannot be completed",
            "non-finite",
            &format!("last successful time {t_fail}"),
        ],
    );
    let (mut t, mut k, mut s) = (f64::NAN, -1, -1);
    // SAFETY: live instance, valid out pointers.
    unsafe {
        assert_eq!((a.get_real_status)(i.c, LAST_SUCCESSFUL_TIME, &mut t), OK);
        assert_eq!((a.get_boolean_status)(i.c, TERMINATED, &mut k), OK);
        assert_eq!((a.get_status)(i.c, 0, &mut s), OK);
    }
    assert!((t - t_fail).abs() < 1e-12, "last successful time {t}");
    assert_eq!(k, 1, "the master should terminate");
    assert_eq!(s, DISCARD);
    // The master may go back to a saved state (inputs included) and go on.
    assert_eq!(i.set_state(&saved), OK);
    assert_eq!(i.real("disturbance_X"), 0.0);
    assert_eq!(i.step(1.0, 0.1), OK, "{}", i.log.text());
    assert_eq!(i.free_state(&mut saved), OK);
    // Or it tries to step on from the failed state: illegal.
    let j = ready();
    let (status, t_fail) = step_until_discarded(&j, 0.0);
    assert_eq!(status, DISCARD);
    assert_eq!(j.step(t_fail, 0.1), ERROR);
    assert_logged(&j, ERROR, &["Illegal call sequence", "StepFailed"]);
    assert_eq!(j.terminate(), ERROR, "Terminated already after the error");
    assert_eq!(j.reset(), OK);
}

#[test]
fn controller_only_mode_around_an_external_vessel_model_flies_like_the_boat_inside() {
    use rescue_core::vessel::{rk4_step, VesselParams, VesselState};
    let h = 0.02; // one internal step per communication step
    let steps = 2500; // 50 s
    let boat = ready();
    let reference = run(&boat, 0.0, steps, h);

    let ctl = Instance::new();
    assert_eq!(ctl.set_integers(&[(vr("control_mode"), 1)]), OK);
    ctl.initialize(None);
    let vessel = VesselParams::otter();
    let n = vessel.thrusters.len();
    let mut state = VesselState {
        eta: [ctl.real("x"), ctl.real("y"), ctl.real("psi")],
        nu: [0.0; 3],
    };
    let meas: Vec<c_uint> = ["x_meas", "y_meas", "psi_meas", "u_meas", "v_meas", "r_meas"]
        .iter()
        .map(|m| vr(m))
        .collect();
    let thrust: Vec<c_uint> = ["thrust_1", "thrust_2", "thrust_3"][..n]
        .iter()
        .map(|m| vr(m))
        .collect();
    let mut worst = 0.0f64;
    for (k, reference) in reference.iter().enumerate() {
        let m = [
            state.eta[0],
            state.eta[1],
            state.eta[2],
            state.nu[0],
            state.nu[1],
            state.nu[2],
        ];
        let pairs: Vec<(c_uint, f64)> = meas.iter().copied().zip(m).collect();
        assert_eq!(ctl.set_reals(&pairs), OK);
        assert_eq!(ctl.step(k as f64 * h, h), OK, "{}", ctl.log.text());
        let (s, tau) = ctl.get_reals(&thrust);
        assert_eq!(s, OK);
        // The outside world: the same vessel model, driven by the FMU's fitted thrusts.
        state = rk4_step(
            &vessel,
            &state,
            vessel.thrusters.generalized_force(&tau),
            [0.0, 0.0],
            h,
        );
        worst = worst
            .max((state.eta[0] - reference[0]).abs())
            .max((state.eta[1] - reference[1]).abs());
    }
    assert!(
        worst <= 1e-9,
        "controller-only loop and boat-inside run differ by {worst} m"
    );
    let moved = reference.last().map_or(0.0, |r| r[0].hypot(r[1]));
    assert!(moved > 20.0, "the boat must actually travel ({moved} m)");
}

/// A fresh instance with events logged (for the retargeting and hold lines).
fn logging() -> Instance {
    Instance::try_new(&Options {
        logging_on: true,
        ..Options::default()
    })
    .unwrap_or_else(|log| panic!("instantiate failed: {}", log.text()))
}

fn arrived(i: &Instance) -> bool {
    let (s, b) = i.get_booleans(&[vr("arrived")]);
    assert_eq!(s, OK, "{}", i.log.text());
    b[0]
}

/// The messages containing `needle`.
fn logged(i: &Instance, needle: &str) -> Vec<String> {
    i.log
        .lines()
        .into_iter()
        .filter(|l| l.message.contains(needle))
        .map(|l| l.message)
        .collect()
}

/// Steps by `h` from `t` until `done` or `limit` s; every step must be OK. The time reached.
fn step_while(
    i: &Instance,
    mut t: f64,
    h: f64,
    limit: f64,
    done: impl Fn(&Instance) -> bool,
) -> f64 {
    while t < limit && !done(i) {
        assert_eq!(i.step(t, h), OK, "t = {t}: {}", i.log.text());
        t += h;
    }
    t
}

fn set_goal(i: &Instance, x: f64, y: f64) {
    assert_eq!(i.set_reals(&[(vr("goal_x"), x), (vr("goal_y"), y)]), OK);
}

#[test]
fn a_goal_at_the_start_holds_station_arrived_and_the_boat_sets_off_when_it_moves() {
    // As a master connects one boat's x/y to a follower's goal: during initialization the goal
    // is the first boat's start, which is also the follower's.
    let i = logging();
    assert_eq!(i.setup(0.0, None), OK);
    assert_eq!(i.enter_init(), OK);
    set_goal(&i, 0.0, 0.0);
    assert!(arrived(&i), "arrived in initialization mode");
    assert_eq!(i.exit_init(), OK, "{}", i.log.text());
    assert!(arrived(&i));
    assert_eq!(i.real("distance_to_goal"), 0.0);
    assert_logged(
        &i,
        OK,
        &["the goal is the start (0.000, 0.000) m", "holding station"],
    );
    let h = 0.1;
    let mut t = 0.0;
    for _ in 0..100 {
        assert_eq!(i.step(t, h), OK, "{}", i.log.text());
        t += h;
        assert!(arrived(&i), "t = {t}: holding station at the goal");
        let d = i.real("x").hypot(i.real("y"));
        assert!(d < 1e-6, "t = {t}: the boat moved {d} m off station");
    }
    set_goal(&i, 40.0, 0.0);
    assert_eq!(i.step(t, h), OK, "{}", i.log.text());
    t += h;
    assert!(!arrived(&i), "on its way to (40, 0)");
    t = step_while(&i, t, h, 130.0, |i| arrived(i) && i.real("u").abs() < 0.1);
    assert!(t < 130.0, "never arrived at (40, 0): {}", i.log.text());
    let d = (i.real("x") - 40.0).hypot(i.real("y"));
    assert!(d <= 0.5 + 1e-9, "ended {d} m from (40, 0)");
    assert_eq!(
        logged(&i, "retargeted to goal").len(),
        1,
        "{}",
        i.log.text()
    );
    assert_logged(&i, OK, &["retargeted to goal (40.000, 0.000) m"]);
}

#[test]
fn a_goal_inside_an_obstacle_holds_with_a_warning_and_the_boat_sets_off_once_it_moves_out() {
    // Obstacle 0 of the paper's scene: a sphere of radius 3.9 m around (20, 20).
    let i = logging();
    set_goal(&i, 20.0, 20.0);
    assert_eq!(i.setup(0.0, None), OK);
    assert_eq!(i.enter_init(), OK);
    assert_eq!(i.exit_init(), WARNING, "{}", i.log.text());
    assert_logged(
        &i,
        WARNING,
        &[
            "goal (20.000, 20.000) m lies inside obstacle 0 (sphere)",
            "holds at (0.000, 0.000) m until the goal is moved out",
        ],
    );
    assert!(!arrived(&i));
    assert!((i.real("distance_to_goal") - 800f64.sqrt()).abs() < 1e-12);
    assert_eq!((i.real("goal_x"), i.real("goal_y")), (20.0, 20.0));
    let h = 0.1;
    let mut t = 0.0;
    for _ in 0..50 {
        assert_eq!(i.step(t, h), OK, "{}", i.log.text());
        t += h;
        assert!(!arrived(&i));
        assert!(i.real("x").hypot(i.real("y")) < 1e-6, "holds at the start");
    }
    assert_eq!(
        logged(&i, "lies inside").len(),
        1,
        "one line: {}",
        i.log.text()
    );

    // Out of the obstacle: the boat sets off and gets there.
    set_goal(&i, 40.0, 40.0);
    t = step_while(&i, t, h, 60.0, |i| i.real("x").hypot(i.real("y")) > 10.0);
    assert!(t < 60.0, "did not set off: {}", i.log.text());
    assert!(!arrived(&i));

    // Mid-run into obstacle 0 again: a warning, the boat stops where it is.
    set_goal(&i, 20.5, 19.5);
    let (x, y) = (i.real("x"), i.real("y"));
    assert_eq!(i.step(t, h), WARNING, "{}", i.log.text());
    t += h;
    assert_logged(
        &i,
        WARNING,
        &[
            "goal (20.500, 19.500) m lies inside obstacle 0",
            &format!("holds at ({x:.3}, {y:.3}) m"),
        ],
    );
    t = step_while(&i, t, h, t + 20.0, |_| false);
    let speed = i.real("u").hypot(i.real("v"));
    assert!(speed < 0.05, "still moving at {speed} m/s while holding");
    let drift = (i.real("x") - x).hypot(i.real("y") - y);
    assert!(drift < 3.0, "drifted {drift} m from where it stopped");
    assert!(!arrived(&i));
    let (s, c) = i.get_booleans(&[vr("collided")]);
    assert_eq!((s, c), (OK, vec![false]));

    // Moved out: it arrives.
    set_goal(&i, 40.0, 40.0);
    t = step_while(&i, t, h, t + 120.0, arrived);
    assert!(
        arrived(&i),
        "never arrived at (40, 40) (t = {t}): {}",
        i.log.text()
    );
    assert_eq!(
        logged(&i, "retargeted to goal (40.000, 40.000) m").len(),
        2,
        "{}",
        i.log.text()
    );
}

#[test]
fn retargeting_ignores_sub_millimetre_changes_and_logs_one_line_per_change() {
    let i = logging();
    i.initialize(None);
    let h = 0.1;
    let mut t = 0.0;
    let mut step = |i: &Instance| {
        assert_eq!(i.step(t, h), OK, "{}", i.log.text());
        t += h;
    };
    // The scenario's goal (40, 40) as an interpolating master delivers it: off by an ulp or so.
    for k in 0..50 {
        let e = f64::from(k % 3) * 4e-15;
        set_goal(&i, 40.0 + e, 40.0 - e);
        step(&i);
    }
    assert!(logged(&i, "retargeted").is_empty(), "{}", i.log.text());
    // One change of goal, set one coordinate at a time, then the same noise around it.
    assert_eq!(i.set_reals(&[(vr("goal_x"), 40.0)]), OK);
    assert_eq!(i.set_reals(&[(vr("goal_y"), 0.0)]), OK);
    step(&i);
    for k in 0..50 {
        set_goal(
            &i,
            40.0 - f64::from(k % 2) * 7e-15,
            f64::from(k % 3) * 1e-16,
        );
        step(&i);
    }
    let lines = logged(&i, "retargeted");
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert!(
        lines[0].ends_with("s: retargeted to goal (40.000, 0.000) m"),
        "{lines:?}"
    );
    // A ramp of 1 cm per step: one line per step.
    for k in 1..=20 {
        set_goal(&i, 40.0, 0.01 * f64::from(k));
        step(&i);
    }
    assert_eq!(logged(&i, "retargeted").len(), 21);
    // A creep of 0.4 mm per step: taken each time it adds up to 1 mm.
    for k in 1..=10 {
        set_goal(&i, 40.0, 0.2 + 4e-4 * f64::from(k));
        step(&i);
    }
    let lines = logged(&i, "retargeted");
    assert_eq!(lines.len(), 24, "{lines:#?}");
    assert!(lines[23].contains("(40.000, 0.204) m"), "{lines:#?}");
    // The input reads back as set; the simulation heads for the goal last taken.
    assert_eq!(i.real("goal_y"), 0.2 + 4e-3);
    let d = i.real("distance_to_goal");
    let taken = (i.real("x") - 40.0).hypot(i.real("y") - 0.2036);
    assert!(
        (d - taken).abs() < 1e-9,
        "distance {d} to the goal taken {taken}"
    );
}
