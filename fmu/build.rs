//! Links the cdylib so that the FMU binary exports the `fmi2*` functions only (`exports.map`
//! on Linux; on Windows rustc's own export list holds exactly the crate's `#[no_mangle]`
//! functions, which are the fmi2 ones) and carries no symbol table or debug information.

fn main() {
    let dir = std::env::var("CARGO_MANIFEST_DIR").expect("cargo sets CARGO_MANIFEST_DIR");
    let target_os = std::env::var("CARGO_CFG_TARGET_OS").unwrap_or_default();
    println!("cargo:rerun-if-changed=exports.map");
    // The absolute path below is in the output: a checkout elsewhere must run this again.
    println!("cargo:rerun-if-env-changed=CARGO_MANIFEST_DIR");
    if target_os == "linux" {
        println!("cargo:rustc-cdylib-link-arg=-Wl,--version-script={dir}/exports.map");
    }
    if matches!(target_os.as_str(), "linux" | "windows") {
        println!("cargo:rustc-cdylib-link-arg=-Wl,--strip-all");
    }
}
