//! Helpers shared by the `rescue` CLI tests.
#![allow(dead_code)] // each test crate uses its own subset

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `rescue` binary built for this test run.
pub fn rescue() -> Command {
    Command::new(env!("CARGO_BIN_EXE_rescue"))
}

/// A file of the repository's `scenarios/`.
pub fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scenarios")
        .join(name)
}

/// Runs `rescue <command> scenarios/<name> --out <out>` and asserts exit 0, printing the
/// command's output otherwise.
pub fn run_ok(command: &str, name: &str, out: &Path) {
    let o = rescue()
        .arg(command)
        .arg(scenario(name))
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "rescue {command} {name}: {}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Runs `cmd` as a user who gave it bad input: asserts exit 2 (bad input), that stderr holds
/// every one of `needles` (what is wrong: the file, the key, the value), and that nothing was
/// written at `out`; returns stderr.
pub fn refused(cmd: &mut Command, needles: &[&str], out: Option<&Path>) -> String {
    let o = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{cmd:?}: {err}");
    for n in needles {
        assert!(err.contains(n), "{cmd:?}: no {n:?} in: {err}");
    }
    if let Some(out) = out {
        assert!(!out.exists(), "{cmd:?}: wrote {}", out.display());
    }
    err
}

/// The `summary.json` that `rescue simulate` wrote into `out`.
pub fn summary(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
}
