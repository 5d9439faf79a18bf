//! What the report of an adjustment flags: check-point differences and the highly correlated
//! IO parameters. The report itself is rendered by `orient_io::adjustment_report` from the
//! adjustment's result document.

use orient_ba::models::camera::io;
use orient_ba::models::network::AdjustmentResult;

/// Correlations of interior-orientation parameters above this magnitude are flagged.
pub const HIGH_CORRELATION: f64 = 0.95;

/// One check point: reference and estimate (map units).
#[derive(Debug, Clone, PartialEq)]
pub struct CheckPointLine {
    pub id: u64,
    /// Estimated − reference, per axis.
    pub delta: [f64; 3],
}

/// Pairs of estimated IO parameters of camera `k` whose correlation exceeds
/// [`HIGH_CORRELATION`]: `(name, name, correlation)`.
pub fn high_io_correlations(
    result: &AdjustmentResult,
    k: usize,
) -> Vec<(&'static str, &'static str, f64)> {
    let free = &result.estimated_io[k];
    let corr = &result.camera_correlation[k];
    let mut out = Vec::new();
    for a in 0..free.len() {
        for b in a + 1..free.len() {
            let r = corr[(a, b)];
            if r.abs() > HIGH_CORRELATION {
                out.push((io::NAMES[free[a]], io::NAMES[free[b]], r));
            }
        }
    }
    out
}
