//! Redraws the paper's figs. 7–9 and the FE validation table of a `restube run` scene with a
//! `[buckle]` table from its output directory, without running anything again (e.g. after
//! changing a figure's style):
//!
//! ```text
//! cargo run --release --example post_buckling_figures -- docs/figures/fig7_9
//! ```
//! Reads the run files `DIR/buckle/*/buckle.h5` and `DIR/thresholds.json` (the free tube's
//! critical alpha of each (potential, sign)); writes into DIR.
use restube::continuation::paper_figures::{paper_figures, SceneRun};
use restube::continuation::run::Branch;
use restube::output::branch_file::Value;
use std::path::Path;

fn fail(message: String) -> ! {
    eprintln!("error: {message}");
    std::process::exit(1)
}

fn main() {
    let dir = std::env::args()
        .nth(1)
        .unwrap_or_else(|| fail("usage: post_buckling_figures DIR".into()));
    let dir = Path::new(&dir);
    let path = dir.join("thresholds.json");
    let text =
        std::fs::read_to_string(&path).unwrap_or_else(|e| fail(format!("{}: {e}", path.display())));
    let reports: Vec<serde_json::Value> =
        serde_json::from_str(&text).unwrap_or_else(|e| fail(format!("{}: {e}", path.display())));
    // Each run directory says which (potential, sign) it holds (the run file's attributes).
    let mut runs = Vec::new();
    let subdirs = std::fs::read_dir(dir.join("buckle"))
        .unwrap_or_else(|e| fail(format!("{}/buckle: {e}", dir.display())));
    for entry in subdirs.flatten() {
        let run_dir = entry.path();
        if !run_dir.join("buckle.h5").is_file() {
            continue;
        }
        let b = Branch::read(&run_dir, "")
            .unwrap_or_else(|e| fail(format!("{}: {e}", run_dir.display())));
        let text = |name: &str| match b.attribute(name) {
            Some(Value::Text(t)) => t.clone(),
            _ => fail(format!("{}: no {name} attribute", run_dir.display())),
        };
        let (potential, sign) = (text("potential"), text("sign"));
        let report = reports
            .iter()
            .find(|r| r["potential"] == potential.as_str() && r["sign"] == sign.as_str());
        runs.push(SceneRun {
            dir: run_dir,
            riccati_free: report.and_then(|r| r["critical"]["alpha"].as_f64()),
            tensile: sign == "tensile",
            potential,
        });
    }
    // The scene's order: thresholds.json lists the (potential, sign) as the scene does.
    let rank = |r: &SceneRun| {
        reports
            .iter()
            .position(|t| {
                t["potential"] == r.potential.as_str() && (t["sign"] == "tensile") == r.tensile
            })
            .unwrap_or(usize::MAX)
    };
    runs.sort_by_key(rank);
    match paper_figures(&runs, dir) {
        Ok((text, files)) => {
            print!("{text}");
            files.iter().for_each(|f| println!("wrote {}", f.display()));
        }
        Err(e) => fail(e.to_string()),
    }
}
