//! JSON reports of threshold computations (the shapes scripts rely on, see README).

use crate::model::Tube;
use crate::stability::{Faces, ModeThreshold, Sign, ThresholdScan};
use serde::Serialize;

/// `restube threshold --format json`: one object per (potential, sign).
#[derive(Debug, Clone, Serialize)]
pub struct ThresholdReport {
    pub potential: String,
    pub ratio: f64,
    pub r_inner: f64,
    pub r_outer: f64,
    pub mu: f64,
    pub sign: Sign,
    pub faces: Faces,
    /// The face that wrinkles ("inner" / "outer").
    pub wrinkling_face: String,
    pub method: String,
    pub alpha_max: f64,
    /// The relative accuracy asked of every alpha.
    pub accuracy: f64,
    /// The critical (m, alpha): smallest |alpha| over `modes`; null if none below alpha_max.
    pub critical: Option<ModeThreshold>,
    /// alpha for every m (null where no threshold below alpha_max).
    pub modes: Vec<ModeThreshold>,
}

impl ThresholdReport {
    #[allow(clippy::too_many_arguments)]
    pub fn new(potential: String, tube: &Tube, sign: Sign, faces: Faces, face: &str, method: &str, alpha_max: f64, accuracy: f64, scan: &ThresholdScan) -> Self {
        ThresholdReport {
            potential,
            ratio: tube.ratio(),
            r_inner: tube.r_inner,
            r_outer: tube.r_outer,
            mu: tube.mu,
            sign,
            faces,
            wrinkling_face: face.to_string(),
            method: method.to_string(),
            alpha_max,
            accuracy,
            critical: scan.critical,
            modes: scan.modes.clone(),
        }
    }

    /// A readable table.
    pub fn to_text(&self) -> String {
        let mut s = format!(
            "potential {}, Ro/Ri = {} (Ri = {}, Ro = {}, mu = {}), {} (alpha {}), {} faces, wrinkles on the {} face\n",
            self.potential,
            fmt_num(self.ratio),
            fmt_num(self.r_inner),
            fmt_num(self.r_outer),
            fmt_num(self.mu),
            self.sign.name(),
            if self.sign == Sign::Tensile { "> 0" } else { "< 0" },
            self.faces.name(),
            self.wrinkling_face
        );
        s += "     m   alpha_c\n";
        for t in &self.modes {
            let mark = if Some(*t) == self.critical { "  <- critical" } else { "" };
            match t.alpha {
                Some(a) => s += &format!("  {:4}   {:+.10}{}\n", t.m, a, mark),
                None => s += &format!("  {:4}   none below |alpha| = {}\n", t.m, fmt_num(self.alpha_max)),
            }
        }
        match self.critical {
            Some(c) => {
                s += &format!("critical: m = {}, alpha = {:+.10}\n", c.m, c.alpha.unwrap_or_default());
                if self.modes.len() > 1 && self.modes.last().map(|t| t.m) == Some(c.m) {
                    s += "note: the critical m is the largest scanned; a larger --m-max may find a lower threshold\n";
                }
            }
            None => s += &format!("critical: no threshold below |alpha| = {}\n", fmt_num(self.alpha_max)),
        }
        s
    }
}

/// Shortest round-trip form of a number for text output.
pub fn fmt_num(x: f64) -> String {
    format!("{x}")
}
