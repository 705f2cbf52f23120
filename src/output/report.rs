//! JSON reports of threshold computations (the shapes scripts rely on, see README).

use crate::model::Tube;
use crate::stability::{Bracket, Faces, ModeFailure, ModeThreshold, Sign, ThresholdScan};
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
    /// The bound |alpha| was searched to.
    pub alpha_max: f64,
    /// The bound was automatic (no alpha_max given): see the README, "Extremes".
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub alpha_max_automatic: bool,
    /// The relative accuracy asked of every alpha.
    pub accuracy: f64,
    /// The critical (m, alpha): smallest |alpha| over `modes`; null if none below alpha_max.
    pub critical: Option<ModeThreshold>,
    /// alpha for every m (null where no threshold below alpha_max).
    pub modes: Vec<ModeThreshold>,
    /// Wavenumbers that could not be computed, with the reason.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<ModeFailure>,
    /// How the critical m is established (`status`: interior, infinite, range_edge, fixed, open).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bracket: Option<Bracket>,
    /// The m -> infinity limit of the thresholds (Biot's surface instability on the wrinkling
    /// face), signed; null if that face's hoop stress is not compressive.
    pub biot_alpha: Option<f64>,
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
            alpha_max_automatic: false,
            accuracy,
            critical: scan.critical,
            modes: scan.modes.clone(),
            errors: scan.errors.clone(),
            bracket: scan.bracket.clone(),
            biot_alpha: None,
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
            match (t.alpha, self.errors.iter().find(|e| e.m == t.m)) {
                (Some(a), _) => s += &format!("  {:4}   {:+.10}{}\n", t.m, a, mark),
                (None, Some(e)) => s += &format!("  {:4}   failed: {}\n", t.m, e.error),
                (None, None) => s += &format!("  {:4}   none below |alpha| = {}\n", t.m, fmt_num(self.alpha_max)),
            }
        }
        match (self.critical, &self.bracket) {
            (_, Some(Bracket::Infinite { alpha, largest_m })) => {
                s += &format!("critical: m -> infinity (Biot's surface instability), alpha -> {alpha:+.10} (thresholds computed to m = {largest_m})\n");
            }
            (Some(c), _) => {
                s += &format!("critical: m = {}, alpha = {:+.10}\n", c.m, c.alpha.unwrap_or_default());
                if !self.errors.is_empty() {
                    s += &format!("note: {} wavenumber(s) failed; the critical m is the smallest threshold among the others\n", self.errors.len());
                }
            }
            (None, _) if !self.errors.is_empty() => s += "critical: unknown (no wavenumber could be computed)\n",
            (None, _) => s += &format!("critical: no threshold below |alpha| = {}\n", fmt_num(self.alpha_max)),
        }
        if let Some(b) = &self.bracket {
            if !matches!(b, Bracket::Fixed | Bracket::Infinite { .. }) {
                s += &format!("note: {}\n", b.describe());
            }
        }
        if self.modes.iter().any(|t| t.alpha.is_none() && !t.failed) {
            s += &format!(
                "note: \"none\" means stable up to |alpha| = {}{}\n",
                fmt_num(self.alpha_max),
                if self.alpha_max_automatic {
                    " (the automatic bound: 1000 x Biot's amplitude at the most compressed radius, at least 1e4, at most 1e8); low modes of thin walls have thresholds that grow like 1/(Ro/Ri - 1)^2, clamped ones may have none: give --alpha-max to search further"
                } else {
                    ": give a larger --alpha-max to search further"
                }
            );
        }
        s
    }
}

/// Shortest round-trip form of a number for text output.
pub fn fmt_num(x: f64) -> String {
    format!("{x}")
}
