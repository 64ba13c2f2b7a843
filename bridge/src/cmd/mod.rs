//! The `rescue` subcommands.

pub mod bridge;
pub mod demo;
pub mod plan;
pub mod reproduce;
pub mod simulate;
pub mod simulate_moving;
pub mod sitl;

/// Exit status for bad input (message on stderr, nothing written).
pub const EXIT_BAD_INPUT: u8 = 2;

/// The end of a command that wrote `files` into `dir`: says so on `out`, and exits 0 when the
/// run did what it was asked (`done`: the plan or the boat reached the goal untouched), 1 when
/// it did not (the files are written either way).
fn wrote(
    out: &mut impl std::io::Write,
    dir: &std::path::Path,
    files: &str,
    done: bool,
) -> ExitCode {
    let _ = writeln!(out, "wrote {}/{files}", dir.display());
    if done {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

use std::process::ExitCode;

use crate::link::signing::SigningKey;

/// The MAVLink 2 signing options shared by `rescue sitl` and `rescue bridge`.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct SigningArgs {
    /// Sign every MAVLink frame and accept only correctly signed ones: FILE holds the 32-byte
    /// secret as 64 hexadecimal characters on one line. Unsigned frames (RADIO_STATUS
    /// excepted), wrong signatures and replays are dropped and counted.
    #[arg(long, value_name = "FILE", conflicts_with = "signing_passphrase")]
    pub signing_key: Option<std::path::PathBuf>,
    /// As --signing-key, with the secret SHA-256(TEXT) (MAVProxy's `signing setup TEXT`).
    #[arg(long, value_name = "TEXT")]
    pub signing_passphrase: Option<String>,
}

impl SigningArgs {
    /// The key, if signing was asked for; an unreadable or malformed key file is an error
    /// naming the file and what is wrong.
    pub fn key(&self) -> Result<Option<SigningKey>, String> {
        if let Some(path) = &self.signing_key {
            return SigningKey::from_file(path)
                .map(Some)
                .map_err(|e| format!("--signing-key: {e}"));
        }
        Ok(self
            .signing_passphrase
            .as_deref()
            .map(SigningKey::from_passphrase))
    }
}
