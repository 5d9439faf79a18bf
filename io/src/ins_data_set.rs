//! An INS data set ([`orient_ins::data_set::InsDataSet`]) as KF-GINS files: `imu.txt`,
//! `gnss.txt`, `truth.nav` and `config.yaml` (a configuration for `orient ins` naming the two
//! data files by relative path).

use std::path::Path;

use orient_ins::data_set::InsDataSet;
use orient_ins::progress::{ignore_progress, ProgressFn, StepCounter};

use crate::kfgins::{write_config, write_gnss, write_imu, write_nav};
use crate::kfgins_filter::config_for;
use crate::IoError;

/// Writes `data` into the folder `out` (which must exist): `imu.txt` (the increments after the
/// first, which only holds the start time), `gnss.txt`, `truth.nav` (GPS week 0) and
/// `config.yaml` (the data set's filter settings and initial state).
pub fn write_ins_data_set(out: &Path, data: &InsDataSet) -> Result<(), IoError> {
    write_ins_data_set_with_progress(out, data, &mut ignore_progress)
}

/// [`write_ins_data_set`], reporting the task `"writing"` to `progress`: 0 to 4 files written.
pub fn write_ins_data_set_with_progress(
    out: &Path,
    data: &InsDataSet,
    progress: &mut ProgressFn<'_>,
) -> Result<(), IoError> {
    let mut report = StepCounter::new("writing", 4, "files", progress);
    report.step();
    let imu = data.imu.get(1..).unwrap_or_default();
    write_imu(&out.join("imu.txt"), imu)?;
    report.step();
    write_gnss(&out.join("gnss.txt"), &data.gnss)?;
    report.step();
    write_nav(&out.join("truth.nav"), 0, &data.truth)?;
    report.step();
    let config = config_for(
        "imu.txt",
        "gnss.txt",
        data.imu_rate_hz,
        &data.options,
        &data.initial,
    );
    write_config(&out.join("config.yaml"), &config)?;
    report.step();
    Ok(())
}
