//! The bifurcation diagram and energy ratio of several `restube buckle` runs in one figure, e.g.
//! the perfect branch beside imperfect paths (the paper's figures 7–8):
//!
//! ```text
//! cargo run --release --example branches -- OUT_DIR NAME TITLE RUN_DIR[=LABEL] ...
//! ```
//! Each RUN_DIR holds a run file (`buckle.h5`); writes `OUT_DIR/NAME_bifurcation.{png,svg}` and
//! `OUT_DIR/NAME_energy_ratio.{png,svg}`.
use restube::continuation::run::{branch_figures, Branch};
use std::path::Path;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 4 {
        eprintln!("usage: branches OUT_DIR NAME TITLE RUN_DIR[=LABEL] ...");
        std::process::exit(2);
    }
    let runs: Vec<Branch> = args[3..]
        .iter()
        .map(|a| {
            let (dir, label) = a.split_once('=').unwrap_or((a, a));
            Branch::read(Path::new(dir), label).unwrap_or_else(|e| {
                eprintln!("error: {dir}: {e}");
                std::process::exit(1)
            })
        })
        .collect();
    let out = Path::new(&args[0]);
    std::fs::create_dir_all(out).expect("output directory");
    match branch_figures(&runs, out, &args[1], &args[2]) {
        Ok(files) => files.iter().for_each(|f| println!("wrote {}", f.display())),
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1)
        }
    }
}
