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
