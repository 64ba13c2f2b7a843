//! # RescueBoat FMU
//!
//! The rescue core ([`rescue_core::sim::Simulation`]: artificial-fluid planner, 3-DOF vessel,
//! QP thrust allocation, constant-thrust fitting) exported as an FMI 2.0 Co-Simulation FMU,
//! `RescueBoat.fmu`. Its interface is `modelDescription/modelDescription.xml`; the frame is the
//! local NED frame (x north, y east, heading ψ from north towards east), units SI.
//!
//! The crate builds a `cdylib` (the FMU binary, exporting exactly the 34 `fmi2*` functions)
//! and an `rlib` (for tests and the `package-fmu` tool).
//!
//! # Layout
//! - [`variables`]: the table of model variables, held against modelDescription.xml.
//! - [`description`]: reads modelDescription.xml and reports any drift from the table.
//! - [`fmi`]: statuses, states and which call is allowed in which state.
//! - [`instance`]: the safe [`Instance`]: the state machine around the simulation.
//! - [`model`]: from parameters and files (scenario, vessel) to a simulation.
//! - [`logger`]: log categories and switches in front of the host's logger.
//! - [`uri`]: decoding `fmuResourceLocation`.
//! - [`snapshot`]: FMU states as self-contained bytes.
//! - `ffi`: the exported C functions, the panic boundary and every `unsafe` block.
#![deny(unsafe_code)]
#![warn(missing_docs)]

pub mod description;
pub mod fmi;
pub mod instance;
pub mod logger;
pub mod model;
pub mod snapshot;
pub mod uri;
pub mod variables;

mod ffi;

pub use instance::Instance;

/// The FMU's GUID, as in modelDescription.xml; fmi2Instantiate refuses any other.
pub const GUID: &str = "{b8f0a4a8-afac-448e-aeea-3e02de77c300}";

/// `modelIdentifier`: the binaries are `binaries/linux64/RescueBoat.so` and
/// `binaries/win64/RescueBoat.dll`.
pub const MODEL_IDENTIFIER: &str = "RescueBoat";

/// The names of the 34 functions an FMI 2.0 Co-Simulation binary exports.
pub const FMI2_FUNCTIONS: [&str; 34] = [
    "fmi2GetTypesPlatform",
    "fmi2GetVersion",
    "fmi2SetDebugLogging",
    "fmi2Instantiate",
    "fmi2FreeInstance",
    "fmi2SetupExperiment",
    "fmi2EnterInitializationMode",
    "fmi2ExitInitializationMode",
    "fmi2Terminate",
    "fmi2Reset",
    "fmi2GetReal",
    "fmi2GetInteger",
    "fmi2GetBoolean",
    "fmi2GetString",
    "fmi2SetReal",
    "fmi2SetInteger",
    "fmi2SetBoolean",
    "fmi2SetString",
    "fmi2GetFMUstate",
    "fmi2SetFMUstate",
    "fmi2FreeFMUstate",
    "fmi2SerializedFMUstateSize",
    "fmi2SerializeFMUstate",
    "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative",
    "fmi2SetRealInputDerivatives",
    "fmi2GetRealOutputDerivatives",
    "fmi2DoStep",
    "fmi2CancelStep",
    "fmi2GetStatus",
    "fmi2GetRealStatus",
    "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus",
    "fmi2GetStringStatus",
];
