//! Prints the cluttered harbour scene of a seed as scenario TOML, to try it with `rescue plan`
//! or `rescue simulate`: `cargo run --release -p rescue-core --example harbour_scene -- SEED`.

use rescue_core::harbour::{harbour_scene, HarbourConfig};

fn main() {
    let seed = match std::env::args().nth(1).map(|s| s.parse::<u64>()) {
        None => 0,
        Some(Ok(seed)) => seed,
        Some(Err(e)) => {
            eprintln!("harbour_scene: SEED must be a non-negative integer: {e}");
            std::process::exit(2);
        }
    };
    print!(
        "{}",
        harbour_scene(seed, &HarbourConfig::default()).to_toml_string()
    );
}
