//! `--gnss-outage START:END`, the option `orient simulate` and `orient ins` share (seconds from
//! the start of the data; `orient_ins::sensors::GnssSpec::outages`,
//! `orient_ins::processing::ProcessingOptions::gnss_outages`).

/// `--gnss-outage START:END` (s, START < END).
pub fn outage(text: &str) -> Result<(f64, f64), String> {
    let parsed = text
        .split_once(':')
        .and_then(|(a, b)| Some((a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?)));
    match parsed {
        Some((a, b)) if a.is_finite() && b.is_finite() && a < b => Ok((a, b)),
        _ => Err(format!(
            "must be START:END in seconds with START < END, got `{text}`"
        )),
    }
}
