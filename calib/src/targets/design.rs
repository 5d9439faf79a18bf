//! The target designs `orient calibrate --target DESIGN` knows, parsed from their names:
//! `ring-coded` (orient's ring-coded targets on a range file), `pm-sheet` (the
//! PhotoModeler-style sheet of [`super::pm_sheet`], its dots' coordinates in a range file) and
//! `chessboard:COLSxROWS[:SQUARE]` (inner corners per row × per column, OpenCV's pattern size;
//! the square's side in range units, 1 when not given: the calibration is then in squares).

use std::str::FromStr;

use super::chessboard::Chessboard;
use crate::error::{CalibError, DesignProblem};

/// A target design (module doc).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum TargetDesign {
    RingCoded,
    PmSheet,
    Chessboard(Chessboard),
}

impl FromStr for TargetDesign {
    type Err = CalibError;

    fn from_str(s: &str) -> Result<Self, CalibError> {
        let err = |problem| CalibError::TargetDesign {
            design: s.to_string(),
            problem,
        };
        let mut parts = s.split(':');
        match parts.next().unwrap_or("") {
            "ring-coded" if parts.next().is_none() => Ok(TargetDesign::RingCoded),
            "pm-sheet" if parts.next().is_none() => Ok(TargetDesign::PmSheet),
            "chessboard" => {
                let size = parts.next().ok_or(err(DesignProblem::MissingSize))?;
                let (c, r) = size
                    .split_once(['x', 'X'])
                    .ok_or(err(DesignProblem::BadSize))?;
                let (cols, rows) = match (c.parse::<usize>(), r.parse::<usize>()) {
                    (Ok(c), Ok(r)) if c >= 3 && r >= 3 => (c, r),
                    _ => return Err(err(DesignProblem::BadSize)),
                };
                let square = match parts.next() {
                    None => 1.0,
                    Some(q) => match q.parse::<f64>() {
                        Ok(v) if v.is_finite() && v > 0.0 => v,
                        _ => return Err(err(DesignProblem::BadSquare)),
                    },
                };
                if parts.next().is_some() {
                    return Err(err(DesignProblem::TrailingFields));
                }
                Ok(TargetDesign::Chessboard(Chessboard { cols, rows, square }))
            }
            _ => Err(err(DesignProblem::Unknown)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn designs_parse_and_bad_ones_are_named() {
        assert_eq!(
            "chessboard:9x6:25".parse::<TargetDesign>().unwrap(),
            TargetDesign::Chessboard(Chessboard {
                cols: 9,
                rows: 6,
                square: 25.0
            })
        );
        assert_eq!(
            "ring-coded".parse::<TargetDesign>().unwrap(),
            TargetDesign::RingCoded
        );
        for (bad, needle) in [
            ("chessboard", "COLSxROWS"),
            ("chessboard:9by6", "at least 3"),
            ("chessboard:9x6:-1", "square"),
            ("chessboard:9x6:1:2", "too many"),
            ("dots", "unknown"),
        ] {
            let e = bad.parse::<TargetDesign>().unwrap_err().to_string();
            assert!(e.contains(bad) && e.contains(needle), "{bad}: {e}");
        }
    }
}
