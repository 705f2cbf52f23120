//! JSON reports of threshold computations (the shapes scripts rely on, see README).

use crate::model::Tube;
use crate::stability::{Faces, ModeFailure, ModeThreshold, Sign, ThresholdScan};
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
    /// Wavenumbers that could not be computed, with the reason.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub errors: Vec<ModeFailure>,
}

impl ThresholdReport {
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        potential: String,
        tube: &Tube,
        sign: Sign,
        faces: Faces,
        face: &str,
        method: &str,
        alpha_max: f64,
        accuracy: f64,
        scan: &ThresholdScan,
    ) -> Self {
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
            errors: scan.errors.clone(),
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
            let mark = if Some(*t) == self.critical {
                "  <- critical"
            } else {
                ""
            };
            match (t.alpha, self.errors.iter().find(|e| e.m == t.m)) {
                (Some(a), _) => s += &format!("  {:4}   {}{}\n", t.m, fmt_alpha(a), mark),
                (None, Some(_)) => s += &format!("  {:4}   failed (the reason is below)\n", t.m),
                (None, None) => {
                    s += &format!(
                        "  {:4}   none below |alpha| = {}\n",
                        t.m,
                        fmt_num(self.alpha_max)
                    )
                }
            }
        }
        s += &self.critical_line();
        s.push('\n');
        for n in self.failure_lines().into_iter().chain(self.notes()) {
            s += &n;
            s.push('\n');
        }
        s
    }

    /// `critical: m = .., alpha = ..`, or why there is none (failed / none below alpha_max).
    pub fn critical_line(&self) -> String {
        match self.critical {
            Some(c) => format!(
                "critical: m = {}, alpha = {}",
                c.m,
                fmt_alpha(c.alpha.unwrap_or_default())
            ),
            None if !self.errors.is_empty() => {
                let stable = self.modes.len() - self.errors.len();
                if stable == 0 {
                    "critical: unknown (no wavenumber could be computed)".to_string()
                } else {
                    format!("critical: unknown (the computed wavenumbers have no threshold below |alpha| = {}, the others failed)", fmt_num(self.alpha_max))
                }
            }
            None => format!(
                "critical: no threshold below |alpha| = {}",
                fmt_num(self.alpha_max)
            ),
        }
    }

    /// What a reader of the critical (m, alpha) must know: failed wavenumbers (each with its
    /// reason, in every command's output) and a critical m at the edge of the scan.
    pub fn notes(&self) -> Vec<String> {
        let mut notes = Vec::new();
        if !self.errors.is_empty() {
            let ms: Vec<String> = self.errors.iter().map(|e| e.m.to_string()).collect();
            let rest = if self.critical.is_some() {
                "; the critical m is the smallest threshold among the others"
            } else {
                ""
            };
            notes.push(format!(
                "note: {} wavenumber(s) failed (m = {}){rest}",
                self.errors.len(),
                ms.join(", ")
            ));
        }
        if let Some(c) = self.critical {
            if self.modes.len() > 1 && self.modes.last().map(|t| t.m) == Some(c.m) {
                notes.push("note: the critical m is the largest scanned; a larger --m-max may find a lower threshold".into());
            }
        }
        notes
    }

    /// The failed wavenumbers, one line each: `m = 2: failed: <reason>`.
    pub fn failure_lines(&self) -> Vec<String> {
        self.errors
            .iter()
            .map(|e| format!("m = {}: failed: {}", e.m, e.error))
            .collect()
    }
}

/// alpha (or any result) to 11 significant digits, signed: fixed notation for 1e-4 <= |x| < 1e7,
/// scientific outside, so that small thresholds keep their digits (`+2.8273812345e-5`).
pub fn fmt_alpha(x: f64) -> String {
    fmt_sig(x, 11, true)
}

/// `x` to `digits` significant digits (`sign`: always print + or -): fixed notation for
/// 1e-4 <= |x| < 1e7, scientific outside; `0` for zero; `nan`/`inf` as Rust prints them.
pub fn fmt_sig(x: f64, digits: usize, sign: bool) -> String {
    let digits = digits.max(1);
    if !x.is_finite() || x == 0.0 {
        return if sign && x == 0.0 {
            "+0".into()
        } else {
            format!("{x}")
        };
    }
    let e = x.abs().log10().floor() as i32;
    let body = if (-4..7).contains(&e) {
        // Rounding can carry into the next power of ten (9.99999 -> 10.0000): one digit fewer.
        let decimals = (digits as i32 - 1 - e).max(0) as usize;
        let t = format!("{:.*}", decimals, x.abs());
        let carried = t.parse::<f64>().is_ok_and(|v| v >= 10f64.powi(e + 1));
        if carried && decimals > 0 {
            format!("{:.*}", decimals - 1, x.abs())
        } else {
            t
        }
    } else {
        format!("{:.*e}", digits - 1, x.abs())
    };
    let s = if x < 0.0 {
        "-"
    } else if sign {
        "+"
    } else {
        ""
    };
    format!("{s}{body}")
}

/// Shortest round-trip form of an input number for text output (`2`, `0.5`, `1e300`).
pub use crate::model::fmt_num;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn significant_digits_keep_small_and_large_numbers_readable() {
        assert_eq!(fmt_alpha(2.5133628987123), "+2.5133628987");
        assert_eq!(fmt_alpha(-4.0214480534), "-4.0214480534");
        assert_eq!(fmt_alpha(2.82738123456e-5), "+2.8273812346e-5");
        assert_eq!(fmt_alpha(0.000123456789012), "+0.00012345678901");
        assert_eq!(fmt_alpha(1234.5678901234), "+1234.5678901");
        assert_eq!(fmt_alpha(3.0e12), "+3.0000000000e12");
        assert_eq!(fmt_sig(9.9999999, 3, false), "10.0");
        assert_eq!(fmt_sig(-1.5e-9, 3, false), "-1.50e-9");
        assert_eq!(fmt_sig(0.0026149999, 6, true), "+0.00261500");
        assert_eq!(fmt_sig(0.00999999999, 3, false), "0.0100");
        assert_eq!(fmt_num(1e300), "1e300");
        assert_eq!(fmt_num(2.0), "2");
        assert_eq!(fmt_num(0.5), "0.5");
        assert_eq!(fmt_num(3e-7), "3e-7");
    }
}
