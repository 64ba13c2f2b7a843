//! Writes `target/fmu/RescueBoat.fmu`: modelDescription.xml, the binaries this machine can
//! build of this package's cdylib, `resources/` (the scenarios and vessels of the repository,
//! the default `scenarios/paper-table2.toml` and `vessels/otter.toml` among them) and
//! `documentation/index.html`.
//!
//! - `binaries/linux64/RescueBoat.so`: built with cargo-zigbuild for
//!   `x86_64-unknown-linux-gnu.2.17`, so it needs glibc 2.17 (manylinux2014) at most; where
//!   cargo-zigbuild cannot be found (on PATH or in `target/zig-venv/bin`) it is built against
//!   this machine's glibc instead, and the summary says so.
//! - `binaries/win64/RescueBoat.dll`: built for `x86_64-pc-windows-gnu` with mingw-w64's
//!   linker; skipped, with the reason, when that Rust target or `x86_64-w64-mingw32-gcc` is
//!   missing.
//!
//! Both are stripped and export the 34 fmi2 functions only (see `build.rs`). Run it with
//! `cargo run --release -p rescue-fmu --bin package-fmu [-- --strict]`; `--strict` fails
//! (exit 2) instead of skipping or falling back. It refuses to package an FMU whose
//! modelDescription.xml disagrees with the crate's variable table. The archive is written to a
//! temporary file and renamed, so a failed run leaves no half-written FMU.

use rescue_fmu::description::{self, ModelDescription};
use rescue_fmu::model::{DEFAULT_SCENARIO, DEFAULT_VESSEL};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use zip::write::SimpleFileOptions;
use zip::CompressionMethod;

/// The workspace root, where modelDescription/, scenarios/ and vessels/ live.
fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn variables_table(md: &ModelDescription) -> String {
    let mut html = String::from(
        "<table>\n<tr><th>name</th><th>causality</th><th>type</th><th>unit</th><th>start</th><th>description</th></tr>\n",
    );
    for v in &md.variables {
        html.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape(&v.name),
            escape(&v.causality),
            escape(&v.ty),
            escape(v.unit.as_deref().unwrap_or("")),
            escape(v.start.as_deref().unwrap_or("")),
            escape(v.description.as_deref().unwrap_or("")),
        ));
    }
    html.push_str("</table>\n");
    html
}

/// The `*.toml` files directly in `dir`, sorted.
fn tomls(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let entries =
        std::fs::read_dir(dir).map_err(|e| format!("cannot list {}: {e}", dir.display()))?;
    let mut out: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "toml") && p.is_file())
        .collect();
    out.sort();
    Ok(out)
}

/// One platform's binary in the archive.
struct Binary {
    /// `binaries/<platform>/RescueBoat.<ext>`.
    zip_path: String,
    /// The built library.
    file: PathBuf,
    /// How it was built, for the summary.
    how: String,
}

/// What `package-fmu` was asked for.
struct Args {
    /// Fail unless every platform was built portably (the test command's mode).
    strict: bool,
}

fn parse_args() -> Result<Args, String> {
    let mut args = Args { strict: false };
    for a in std::env::args().skip(1) {
        match a.as_str() {
            "--strict" => args.strict = true,
            "-h" | "--help" => {
                println!(
                    "package-fmu [--strict]: writes target/fmu/RescueBoat.fmu with the binaries this \
                     machine can build (linux64 against glibc 2.17 with cargo-zigbuild, else this \
                     machine's glibc; win64 with the x86_64-pc-windows-gnu target and mingw-w64) and \
                     says what it skipped. --strict: fail instead of skipping."
                );
                std::process::exit(0);
            }
            other => return Err(format!("unknown argument {other:?} (expected --strict)")),
        }
    }
    Ok(args)
}

fn run() -> Result<PathBuf, String> {
    let args = parse_args()?;
    let root = workspace_root();
    let exe = std::env::current_exe().map_err(|e| format!("cannot locate this program: {e}"))?;
    let profile_dir = exe
        .parent()
        .ok_or("this program has no directory")?
        .to_path_buf();
    let target_dir = profile_dir
        .parent()
        .ok_or("no target directory")?
        .to_path_buf();
    let builder = Builder::new(&root, &profile_dir, &target_dir);
    let mut binaries = Vec::new();
    let mut skipped = Vec::new();
    for platform in [Platform::Linux64, Platform::Win64] {
        match builder.build(platform)? {
            Built::Portable(b) => binaries.push(b),
            Built::Fallback(b, why) => {
                skipped.push(format!("portable {} ({why})", platform.name()));
                binaries.push(b);
            }
            Built::Skipped(why) => skipped.push(format!("{} ({why})", platform.name())),
        }
    }
    if args.strict && !skipped.is_empty() {
        return Err(format!(
            "--strict, and not every platform was built portably:\n  {}",
            skipped.join("\n  ")
        ));
    }

    let xml_path = root.join("modelDescription/modelDescription.xml");
    let xml = std::fs::read_to_string(&xml_path)
        .map_err(|e| format!("cannot read {}: {e}", xml_path.display()))?;
    let md = description::parse(&xml).map_err(|e| format!("{}: {e}", xml_path.display()))?;
    let problems = description::check(&md);
    if !problems.is_empty() {
        return Err(format!(
            "{} disagrees with the variable table:\n  {}",
            xml_path.display(),
            problems.join("\n  ")
        ));
    }

    let mut resources: Vec<(String, PathBuf)> = Vec::new();
    for (folder, default) in [("scenarios", DEFAULT_SCENARIO), ("vessels", DEFAULT_VESSEL)] {
        let wanted = root.join(default);
        if !wanted.is_file() {
            return Err(format!(
                "the default resource {} does not exist",
                wanted.display()
            ));
        }
        for file in tomls(&root.join(folder))? {
            let name = file
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default();
            resources.push((format!("resources/{folder}/{name}"), file));
        }
    }

    let template_path = root.join("fmu/documentation/index.html");
    let template = std::fs::read_to_string(&template_path)
        .map_err(|e| format!("cannot read {}: {e}", template_path.display()))?;
    let doc = template.replace("<!-- VARIABLES -->", &variables_table(&md));

    let out_dir = target_dir.join("fmu");
    std::fs::create_dir_all(&out_dir)
        .map_err(|e| format!("cannot create {}: {e}", out_dir.display()))?;
    let out = out_dir.join(format!("{}.fmu", rescue_fmu::MODEL_IDENTIFIER));
    let partial = out_dir.join(format!(
        ".{}.fmu.partial-{}",
        rescue_fmu::MODEL_IDENTIFIER,
        std::process::id()
    ));
    let written = write_zip(&partial, &xml, &binaries, &resources, &doc);
    if let Err(e) = written {
        let _ = std::fs::remove_file(&partial);
        return Err(e);
    }
    std::fs::rename(&partial, &out)
        .map_err(|e| format!("cannot move the FMU into {}: {e}", out.display()))?;
    for b in &binaries {
        let size = std::fs::metadata(&b.file).map_or(0, |m| m.len());
        println!("{}: {:.2} MB, {}", b.zip_path, size as f64 / 1e6, b.how);
    }
    for s in &skipped {
        println!("skipped {s}");
    }
    Ok(out)
}

/// The platforms of the archive.
#[derive(Clone, Copy)]
enum Platform {
    Linux64,
    Win64,
}

impl Platform {
    fn name(self) -> &'static str {
        match self {
            Platform::Linux64 => "linux64",
            Platform::Win64 => "win64",
        }
    }
}

/// The result of building one platform.
enum Built {
    /// Built as shipped.
    Portable(Binary),
    /// Built, but not as it should ship (why).
    Fallback(Binary, String),
    /// Not built (why).
    Skipped(String),
}

/// The Rust target whose binaries need only glibc 2.17 (manylinux2014), via cargo-zigbuild.
const LINUX_TARGET: &str = "x86_64-unknown-linux-gnu";
const GLIBC_BASELINE: &str = "2.17";
const WINDOWS_TARGET: &str = "x86_64-pc-windows-gnu";
const MINGW_GCC: &str = "x86_64-w64-mingw32-gcc";

/// Runs cargo builds of the FMU library for each platform.
struct Builder {
    root: PathBuf,
    profile_dir: PathBuf,
    target_dir: PathBuf,
    cargo: String,
    /// PATH for the builds: `target/zig-venv/bin` (where the test command installs
    /// cargo-zigbuild and zig from PyPI) in front of the caller's.
    path: std::ffi::OsString,
}

/// Whether `program args` runs and exits 0.
fn runs(program: &str, args: &[&str], path: &std::ffi::OsStr) -> bool {
    std::process::Command::new(program)
        .args(args)
        .env("PATH", path)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

impl Builder {
    fn new(root: &Path, profile_dir: &Path, target_dir: &Path) -> Self {
        let mut dirs = vec![target_dir.join("zig-venv/bin")];
        if let Some(p) = std::env::var_os("PATH") {
            dirs.extend(std::env::split_paths(&p));
        }
        Self {
            root: root.to_path_buf(),
            profile_dir: profile_dir.to_path_buf(),
            target_dir: target_dir.to_path_buf(),
            cargo: std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()),
            path: std::env::join_paths(dirs).unwrap_or_default(),
        }
    }

    fn release(&self) -> bool {
        self.profile_dir.file_name().is_some_and(|n| n == "release")
    }

    /// `cargo <sub> -p rescue-fmu --lib [--target T]` in this program's profile.
    fn cargo(&self, program: &str, sub: &str, target: Option<&str>) -> Result<(), String> {
        let mut cmd = std::process::Command::new(program);
        cmd.current_dir(&self.root)
            .args([sub, "--quiet", "--locked", "-p", "rescue-fmu", "--lib"])
            .env("CARGO_TARGET_DIR", &self.target_dir)
            .env("PATH", &self.path);
        if let Some(t) = target {
            cmd.args(["--target", t]);
        }
        if self.release() {
            cmd.arg("--release");
        }
        let status = cmd
            .status()
            .map_err(|e| format!("cannot run {program}: {e}"))?;
        if !status.success() {
            return Err(format!(
                "{program} {sub} -p rescue-fmu --lib{} failed ({status})",
                target.map_or(String::new(), |t| format!(" --target {t}"))
            ));
        }
        Ok(())
    }

    fn built(
        &self,
        dir: &Path,
        file: &str,
        zip_path: String,
        how: String,
    ) -> Result<Binary, String> {
        let file = dir.join(file);
        if !file.is_file() {
            return Err(format!("{} was not built", file.display()));
        }
        Ok(Binary {
            zip_path,
            file,
            how,
        })
    }

    fn profile(&self) -> &std::ffi::OsStr {
        self.profile_dir.file_name().unwrap_or_default()
    }

    fn build(&self, platform: Platform) -> Result<Built, String> {
        let id = rescue_fmu::MODEL_IDENTIFIER;
        match platform {
            Platform::Linux64 => {
                let zip_path = format!("binaries/linux64/{id}.so");
                let zigbuild = runs("cargo-zigbuild", &["--version"], &self.path);
                // Where cargo-zigbuild looks for zig: on PATH, else the ziglang Python package.
                let zig = runs("zig", &["version"], &self.path)
                    || runs("python3", &["-m", "ziglang", "version"], &self.path);
                if zigbuild && zig {
                    let target = format!("{LINUX_TARGET}.{GLIBC_BASELINE}");
                    self.cargo("cargo-zigbuild", "zigbuild", Some(&target))?;
                    let dir = self.target_dir.join(LINUX_TARGET).join(self.profile());
                    let how =
                        format!("{LINUX_TARGET}, glibc {GLIBC_BASELINE} baseline (cargo-zigbuild)");
                    return Ok(Built::Portable(self.built(
                        &dir,
                        "librescue_fmu.so",
                        zip_path,
                        how,
                    )?));
                }
                self.cargo(&self.cargo, "build", None)?;
                let b = self.built(
                    &self.profile_dir,
                    "librescue_fmu.so",
                    zip_path,
                    "this machine's glibc".into(),
                )?;
                let missing = if zigbuild { "zig" } else { "cargo-zigbuild" };
                Ok(Built::Fallback(
                    b,
                    format!(
                        "{missing} not found (pip install cargo-zigbuild ziglang into target/zig-venv): \
                         built against this machine's glibc, not the {GLIBC_BASELINE} baseline"
                    ),
                ))
            }
            Platform::Win64 => {
                let sysroot = std::process::Command::new("rustc")
                    .args(["--print", "sysroot"])
                    .output()
                    .ok()
                    .map(|o| PathBuf::from(String::from_utf8_lossy(&o.stdout).trim()));
                let has_std =
                    sysroot.is_some_and(|s| s.join("lib/rustlib").join(WINDOWS_TARGET).is_dir());
                if !has_std {
                    return Ok(Built::Skipped(format!(
                        "the Rust target {WINDOWS_TARGET} is not installed (rustup target add {WINDOWS_TARGET})"
                    )));
                }
                if !runs(MINGW_GCC, &["--version"], &self.path) {
                    return Ok(Built::Skipped(format!(
                        "{MINGW_GCC} not found (apt-get install gcc-mingw-w64-x86-64)"
                    )));
                }
                self.cargo(&self.cargo, "build", Some(WINDOWS_TARGET))?;
                let dir = self.target_dir.join(WINDOWS_TARGET).join(self.profile());
                let how = format!("{WINDOWS_TARGET} (mingw-w64)");
                Ok(Built::Portable(self.built(
                    &dir,
                    "rescue_fmu.dll",
                    format!("binaries/win64/{id}.dll"),
                    how,
                )?))
            }
        }
    }
}

fn write_zip(
    path: &Path,
    xml: &str,
    binaries: &[Binary],
    resources: &[(String, PathBuf)],
    doc: &str,
) -> Result<(), String> {
    let file = std::fs::File::create(path)
        .map_err(|e| format!("cannot create {}: {e}", path.display()))?;
    let mut zip = zip::ZipWriter::new(file);
    let opts = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .unix_permissions(0o644);
    let ze = |e: zip::result::ZipError| format!("zip: {e}");
    let io = |e: std::io::Error| format!("zip: {e}");
    zip.start_file("modelDescription.xml", opts).map_err(ze)?;
    zip.write_all(xml.as_bytes()).map_err(io)?;
    for b in binaries {
        let bytes =
            std::fs::read(&b.file).map_err(|e| format!("cannot read {}: {e}", b.file.display()))?;
        zip.start_file(b.zip_path.as_str(), opts.unix_permissions(0o755))
            .map_err(ze)?;
        zip.write_all(&bytes).map_err(io)?;
    }
    for (name, file) in resources {
        let bytes =
            std::fs::read(file).map_err(|e| format!("cannot read {}: {e}", file.display()))?;
        zip.start_file(name.as_str(), opts).map_err(ze)?;
        zip.write_all(&bytes).map_err(io)?;
    }
    zip.start_file("documentation/index.html", opts)
        .map_err(ze)?;
    zip.write_all(doc.as_bytes()).map_err(io)?;
    zip.finish().map_err(ze)?;
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(out) => {
            println!("wrote {}", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("package-fmu: {e}");
            ExitCode::from(2)
        }
    }
}
