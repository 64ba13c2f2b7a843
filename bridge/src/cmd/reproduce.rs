//! `rescue reproduce`: the paper's evaluation (Table 1, Figures 2-12) as `report.md` and SVGs.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

use crate::reproduce::{self, Options};

/// Arguments of `rescue reproduce`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory (replaced as a whole when the run succeeds).
    #[arg(long, default_value = "out/reproduce")]
    pub out: PathBuf,
    /// Seeds (random scenes) per obstacle count in Table 1 [default: 10, or 2 with --quick].
    #[arg(long)]
    pub seeds: Option<u64>,
    /// A smaller, faster run (fewer seeds, repeats, ants and iterations), for tests.
    #[arg(long)]
    pub quick: bool,
    /// Side of a Table 1 obstacle cell, m.
    #[arg(long, default_value_t = 1.0)]
    pub cell: f64,
    /// A* grid spacing for Table 1, m [default: the obstacle cell].
    #[arg(long)]
    pub astar_cell: Option<f64>,
    /// Finer A* grid spacing for a second Table 1 run, m (0 to skip).
    #[arg(long, default_value_t = 0.25)]
    pub fine_cell: f64,
    /// Minimum permitted distance D0 in the Table 1 scenes (both planners), m.
    #[arg(long, default_value_t = 0.25)]
    pub d0: f64,
    /// Our planner's integration step Δt in the Table 1 scenes, s (the shortest step, `C Δt`;
    /// longer ones follow the clearance). 1 s: 1 m, the obstacle cell.
    #[arg(long, default_value_t = 1.0)]
    pub step: f64,
    /// Our planner's culling radius in the Table 1 scenes, m (0: exact, no culling). 1 m (4·D0)
    /// gives the same paths as 2 m and as no culling on the Table 1 scenes, at half the cost.
    #[arg(long, default_value_t = 1.0)]
    pub cull: f64,
}

/// Runs `rescue reproduce`.
pub fn run(args: Args) -> ExitCode {
    let opts = Options {
        out: args.out,
        seeds: args.seeds.unwrap_or(if args.quick { 2 } else { 10 }),
        quick: args.quick,
        cell: args.cell,
        astar_cell: args.astar_cell.unwrap_or(args.cell),
        fine_cell: (args.fine_cell != 0.0).then_some(args.fine_cell),
        d0: args.d0,
        step: args.step,
        cull: (args.cull != 0.0).then_some(args.cull),
        progress: std::io::stderr().is_terminal(),
    };
    match reproduce::run(&opts) {
        Ok(report) => {
            println!("{}", report.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("rescue reproduce: {e}");
            ExitCode::from(match e {
                reproduce::ReproduceError::Options(_) => super::EXIT_BAD_INPUT,
                _ => 1,
            })
        }
    }
}
