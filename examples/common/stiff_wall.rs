//! What the stiff-wall diagnostic examples (issue 10) share: the exponential-potential problem
//! their arguments name. Each includes it as `#[path = "common/stiff_wall.rs"] mod stiff_wall;`
//! (a folder without `main.rs` is not an example of its own).
use restube::model::{Potential, Tube};
use restube::stability::{Faces, Sign, StabilityProblem};

/// "free" or "clamped"; `default` for anything else or nothing.
pub fn faces(word: Option<&str>, default: Faces) -> Faces {
    match word {
        Some("free") => Faces::Free,
        Some("clamped") => Faces::Clamped,
        _ => default,
    }
}

/// The exponential potential's problem of mode `m` at Ro/Ri = `ratio`.
pub fn exponential(ratio: f64, m: u32, faces: Faces, sign: Sign) -> StabilityProblem {
    StabilityProblem::new(
        Potential::Exponential,
        Tube::with_ratio(ratio).expect("Ro/Ri > 1"),
        sign,
        faces,
        m,
    )
    .expect("a valid problem")
}

/// The command line, and the wall its first three words name: `RATIO M free|clamped`, each
/// taken from `default` where missing or unreadable.
pub fn wall_args(default: (f64, u32, Faces)) -> (Vec<String>, f64, u32, Faces) {
    let args: Vec<String> = std::env::args().collect();
    let ratio = args
        .get(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(default.0);
    let m = args
        .get(2)
        .and_then(|s| s.parse().ok())
        .unwrap_or(default.1);
    let faces = faces(args.get(3).map(String::as_str), default.2);
    (args, ratio, m, faces)
}
