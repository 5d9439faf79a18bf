//! KF-GINS / i2Nav text formats (<https://github.com/i2Nav-WHU/KF-GINS>): the IMU increment
//! file, the GNSS position file, the navigation result file, and the YAML configuration.
//!
//! All text files are whitespace separated, one record per line; blank lines and lines whose
//! first non-blank character is `#` are skipped. Columns beyond the documented ones are ignored
//! (KF-GINS itself reads only the first seven IMU columns, `imudatalen`).
//!
//! * **IMU** ([`read_imu`]): `sow  Δθx Δθy Δθz [rad]  Δvx Δvy Δvz [m/s]`, body frame
//!   forward-right-down (orient's `body`). Times are GPS seconds of week and must increase
//!   strictly; the `dt` of a record is its time minus the previous record's time, and the first
//!   record takes the second interval (`t1 − t0`), so a file needs at least two records.
//!   **Gaps** (dropped samples) are not errors: [`find_imu_gaps`] reports every interval longer
//!   than 1.5 nominal intervals (`imudatarate`). The repair is documented, not applied: the
//!   increment that ends a gap keeps its long `dt = t_k − t_{k−1}` and the mechanization
//!   integrates it as one step (it handles uneven intervals): gravity, Coriolis and Earth-rate
//!   terms are integrated over the whole `dt`, while the `Δθ`, `Δv` of the dropped samples are
//!   lost (not interpolated). Intervals shorter than nominal are accepted as they are.
//! * **GNSS** ([`read_gnss`]): `sow  lat [deg]  lon [deg]  h [m]  σN σE σD [m]` → [`GnssFix`];
//!   times strictly increasing, σ > 0. A record of 13 columns adds the antenna velocity
//!   `vN vE vD [m/s]  σvN σvE σvD [m/s]` ([`read_gnss_with_velocity`] → [`GnssVelocity`], used
//!   as velocity updates by `orient ins`).
//! * **Navigation result** ([`write_nav`], [`read_nav`]): `week sow lat lon [deg] h [m]
//!   vN vE vD [m/s] roll pitch yaw [deg]` (the layout of KF-GINS's `KF_GINS_Navresult.nav` and of
//!   the demo's `truth.nav`). Attitude is the roll-pitch-heading sequence of seed eq. 3
//!   (`orient_ins::roll_pitch_heading_from_rot_nav_from_body`), written with yaw in (−180°, 180°];
//!   the reader accepts any finite angle (e.g. 185.7°).
//! * **Configuration** ([`read_config`]): the KF-GINS YAML file read as is into
//!   [`KfGinsConfig`], units as in the file and named in the field names. The YAML is parsed by
//!   a small reader in this module (no YAML crate, so that every error keeps its line) that
//!   handles the layouts KF-GINS's own YAML reader accepts for its keys — `key: scalar`,
//!   `key: [a, b, c]` (also spread over several lines), block sequences (`key:` followed by
//!   `- a` lines), one level of nested `key:` blocks, `#` comments, quoted strings — and
//!   reports anything else (anchors, flow maps, deeper nesting, tabs in indentation, duplicate
//!   keys) as an error with its line, so every error names file, line and field. A key that is
//!   not one of KF-GINS's ([`CONFIG_KEYS`], [`IMU_NOISE_KEYS`]) is an error naming its line and
//!   the nearest known key (`did you mean `initbgstd`?`), never silently ignored. Values are checked:
//!   `imudatalen` ≥ 7, `imudatarate` > 0, `imunoise.corrtime` > 0, every standard deviation
//!   and noise value ≥ 0, `endtime` either `-1` or > `starttime`, `initpos` latitude in
//!   [−90°, 90°].
//! * [`write_config`] writes a [`KfGinsConfig`] that [`read_config`] reads back equal.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use orient_ins::gate::Reacquire;
use orient_ins::{
    roll_pitch_heading_from_rot_nav_from_body, rot_nav_from_body_from_roll_pitch_heading, Geodetic,
    GpsTime, ImuIncrement, NavState,
};

use crate::text::{
    is_blank_or_comment, number, numbered_lines, parse_error, positive, read_text, show,
};
use crate::IoError;

/// One GNSS velocity of the antenna (the navigation core's type).
pub use orient_ins::integration::GnssVelocity;
/// One GNSS position fix (the navigation core's type).
pub use orient_ins::sensors::GnssFix;

/// One record of a KF-GINS navigation result file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NavEpoch {
    /// GPS week (KF-GINS writes 0 when it does not know it).
    pub week: u32,
    /// The state; `state.time` is the second of week.
    pub state: NavState,
}

fn name(path: &Path) -> String {
    path.display().to_string()
}

/// The data lines of `text`: number and fields, at least `min` fields each.
fn records<'a>(
    text: &'a str,
    file: &str,
    columns: &[&str],
) -> Result<Vec<(usize, Vec<&'a str>)>, IoError> {
    let mut out = Vec::new();
    for (line, content) in numbered_lines(text) {
        if is_blank_or_comment(content) {
            continue;
        }
        let fields: Vec<&str> = content.split_whitespace().collect();
        if fields.len() < columns.len() {
            return Err(parse_error(
                file,
                line,
                columns[fields.len()],
                format!(
                    "missing: the record has {} of {} columns",
                    fields.len(),
                    columns.len()
                ),
            ));
        }
        out.push((line, fields));
    }
    Ok(out)
}

fn check_increasing(
    file: &str,
    line: usize,
    prev: Option<GpsTime>,
    time: GpsTime,
) -> Result<(), IoError> {
    match prev {
        Some(p) if time <= p => Err(parse_error(
            file,
            line,
            "time",
            format!("time {time} s does not increase (previous record: {p} s)"),
        )),
        _ => Ok(()),
    }
}

const IMU_COLUMNS: [&str; 7] = [
    "time", "dtheta_x", "dtheta_y", "dtheta_z", "dvel_x", "dvel_y", "dvel_z",
];

/// Reads a KF-GINS IMU file (see the module documentation).
pub fn read_imu(path: &Path) -> Result<Vec<ImuIncrement>, IoError> {
    parse_imu(&read_text(path)?, &name(path))
}

/// Parses the text of a KF-GINS IMU file; `file` names it in errors.
pub fn parse_imu(text: &str, file: &str) -> Result<Vec<ImuIncrement>, IoError> {
    let recs = records(text, file, &IMU_COLUMNS)?;
    let mut out: Vec<ImuIncrement> = Vec::with_capacity(recs.len());
    for (line, fields) in &recs {
        let mut v = [0.0; 7];
        for (k, value) in v.iter_mut().enumerate() {
            *value = number(file, *line, IMU_COLUMNS[k], fields[k])?;
        }
        let prev = out.last().map(|r| r.time);
        let time = GpsTime(v[0]);
        check_increasing(file, *line, prev, time)?;
        out.push(ImuIncrement {
            time,
            dt: prev.map_or(0.0, |p| time - p),
            dtheta: Vector3::new(v[1], v[2], v[3]),
            dvel: Vector3::new(v[4], v[5], v[6]),
        });
    }
    match out.len() {
        0 | 1 => {
            let line = numbered_lines(text).count().max(1);
            Err(parse_error(
                file,
                line,
                "time",
                format!(
                    "an IMU file needs at least two records to define the sampling interval, found {}",
                    out.len()
                ),
            ))
        }
        _ => {
            out[0].dt = out[1].dt;
            Ok(out)
        }
    }
}

/// An IMU interval longer than 1.5 nominal intervals (see [`find_imu_gaps`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuGap {
    /// 0-based index of the increment that ends the gap (its `dt` spans the gap).
    pub record: usize,
    /// Time of the previous increment (GPS s).
    pub start: GpsTime,
    /// Time of increment `record` (GPS s).
    pub end: GpsTime,
    /// Samples missing at the nominal rate: `round((end − start)·rate) − 1` (≥ 1).
    pub missing_samples: usize,
}

/// The gaps of an IMU record: every pair of consecutive increments with
/// `t_k − t_{k−1} > 1.5 / nominal_rate_hz`, in order. Empty if `nominal_rate_hz` is not finite
/// and > 0. What the mechanization does with a gap is in the module documentation.
pub fn find_imu_gaps(increments: &[ImuIncrement], nominal_rate_hz: f64) -> Vec<ImuGap> {
    if !(nominal_rate_hz.is_finite() && nominal_rate_hz > 0.0) {
        return Vec::new();
    }
    let limit = 1.5 / nominal_rate_hz;
    increments
        .windows(2)
        .enumerate()
        .filter_map(|(k, w)| {
            let interval = w[1].time - w[0].time;
            (interval > limit).then(|| ImuGap {
                record: k + 1,
                start: w[0].time,
                end: w[1].time,
                // interval·rate > 1.5, so the rounded count is ≥ 2; saturating cast.
                missing_samples: ((interval * nominal_rate_hz).round() as usize)
                    .saturating_sub(1)
                    .max(1),
            })
        })
        .collect()
}

const GNSS_COLUMNS: [&str; 7] = [
    "time",
    "lat_deg",
    "lon_deg",
    "height_m",
    "sigma_n_m",
    "sigma_e_m",
    "sigma_d_m",
];

/// The velocity columns of a 13-column KF-GINS GNSS file (after the 7 position columns):
/// antenna velocity north, east, down and its σ (m/s).
const GNSS_VELOCITY_COLUMNS: [&str; 6] = [
    "vel_n_m_per_s",
    "vel_e_m_per_s",
    "vel_d_m_per_s",
    "sigma_vel_n_m_per_s",
    "sigma_vel_e_m_per_s",
    "sigma_vel_d_m_per_s",
];

/// Reads a KF-GINS GNSS position file (see the module documentation).
pub fn read_gnss(path: &Path) -> Result<Vec<GnssFix>, IoError> {
    parse_gnss(&read_text(path)?, &name(path))
}

/// Parses the text of a KF-GINS GNSS file; `file` names it in errors.
pub fn parse_gnss(text: &str, file: &str) -> Result<Vec<GnssFix>, IoError> {
    Ok(parse_gnss_records(text, file)?.0)
}

/// Reads a KF-GINS GNSS file with its velocities: a record of 13 columns adds the antenna
/// velocity N, E, D and its σ (m/s) after the 7 position columns (KF-GINS's GNSS velocity
/// format); a record of 7 has a position only; 8 to 12 columns are an error.
pub fn read_gnss_with_velocity(path: &Path) -> Result<(Vec<GnssFix>, Vec<GnssVelocity>), IoError> {
    parse_gnss_records(&read_text(path)?, &name(path))
}

/// [`read_gnss_with_velocity`] on a text; `file` names it in errors.
pub fn parse_gnss_records(
    text: &str,
    file: &str,
) -> Result<(Vec<GnssFix>, Vec<GnssVelocity>), IoError> {
    let recs = records(text, file, &GNSS_COLUMNS)?;
    let mut out: Vec<GnssFix> = Vec::with_capacity(recs.len());
    let mut velocities = Vec::new();
    for (line, fields) in &recs {
        let line = *line;
        let time = GpsTime(number(file, line, "time", fields[0])?);
        let lat = latitude(file, line, "lat_deg", fields[1])?;
        let lon = number(file, line, "lon_deg", fields[2])?;
        let height = number(file, line, "height_m", fields[3])?;
        let mut sigma_ned = [0.0; 3];
        for (k, s) in sigma_ned.iter_mut().enumerate() {
            *s = positive(file, line, GNSS_COLUMNS[4 + k], fields[4 + k])?;
        }
        check_increasing(file, line, out.last().map(|f| f.time), time)?;
        out.push(GnssFix {
            time,
            position: Geodetic::from_degrees(lat, lon, height),
            sigma_ned,
        });
        match fields.len() {
            7 => {}
            n if n < 13 => {
                return Err(parse_error(
                    file,
                    line,
                    GNSS_VELOCITY_COLUMNS[n - 7],
                    format!(
                        "missing: the record has {n} columns, 7 (position) or 13 (with velocity)"
                    ),
                ))
            }
            _ => {
                let v = |k: usize| number(file, line, GNSS_VELOCITY_COLUMNS[k], fields[7 + k]);
                let sigma =
                    |k: usize| positive(file, line, GNSS_VELOCITY_COLUMNS[3 + k], fields[10 + k]);
                velocities.push(GnssVelocity {
                    time,
                    vel_in_ned: Vector3::new(v(0)?, v(1)?, v(2)?),
                    sigma_ned: [sigma(0)?, sigma(1)?, sigma(2)?],
                });
            }
        }
    }
    Ok((out, velocities))
}

fn latitude(file: &str, line: usize, field: &str, token: &str) -> Result<f64, IoError> {
    let lat = number(file, line, field, token)?;
    if (-90.0..=90.0).contains(&lat) {
        Ok(lat)
    } else {
        Err(parse_error(
            file,
            line,
            field,
            format!("latitude `{}` is outside [-90, 90] degrees", show(token)),
        ))
    }
}

const NAV_COLUMNS: [&str; 11] = [
    "week",
    "time",
    "lat_deg",
    "lon_deg",
    "height_m",
    "vel_n",
    "vel_e",
    "vel_d",
    "roll_deg",
    "pitch_deg",
    "yaw_deg",
];

/// Writes rows of finite numbers, one line each with 17 significant digits (atomically); a
/// non-finite value is refused naming `row[i].column`.
fn write_table(
    path: &Path,
    columns: &[&str],
    rows: impl Iterator<Item = Vec<f64>>,
) -> Result<(), IoError> {
    let file = name(path);
    let mut text = String::new();
    for (i, values) in rows.enumerate() {
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(IoError::Invalid {
                file,
                field: format!("row[{i}].{}", columns.get(k).unwrap_or(&"?")),
                message: format!("not a finite number: {}", values[k]),
            });
        }
        for (k, v) in values.iter().enumerate() {
            if k > 0 {
                text.push(' ');
            }
            let _ = write!(text, "{v:.16e}");
        }
        text.push('\n');
    }
    crate::write_atomically(path, text.as_bytes())
}

/// Writes a KF-GINS IMU file: `sow Δθx Δθy Δθz (rad) Δvx Δvy Δvz (m/s)` per increment.
pub fn write_imu(path: &Path, increments: &[ImuIncrement]) -> Result<(), IoError> {
    let columns = [
        "sow", "dtheta_x", "dtheta_y", "dtheta_z", "dvel_x", "dvel_y", "dvel_z",
    ];
    write_table(
        path,
        &columns,
        increments.iter().map(|i| {
            vec![
                i.time.0, i.dtheta.x, i.dtheta.y, i.dtheta.z, i.dvel.x, i.dvel.y, i.dvel.z,
            ]
        }),
    )
}

/// Writes a KF-GINS GNSS file: `sow lat lon (deg) h (m) σN σE σD (m)` per fix.
pub fn write_gnss(path: &Path, fixes: &[GnssFix]) -> Result<(), IoError> {
    let columns = [
        "sow", "lat_deg", "lon_deg", "height", "sigma_n", "sigma_e", "sigma_d",
    ];
    write_table(
        path,
        &columns,
        fixes.iter().map(|f| {
            vec![
                f.time.seconds(),
                f.position.lat.to_degrees(),
                f.position.lon.to_degrees(),
                f.position.height,
                f.sigma_ned[0],
                f.sigma_ned[1],
                f.sigma_ned[2],
            ]
        }),
    )
}

/// Writes a KF-GINS navigation result file (atomically), one line per state, values with 17
/// significant digits. `week` is written in the first column of every line.
pub fn write_nav(path: &Path, week: u32, states: &[NavState]) -> Result<(), IoError> {
    let file = name(path);
    let mut text = String::new();
    for (i, s) in states.iter().enumerate() {
        let r = s.rot_nav_from_body.to_rotation_matrix();
        let (roll, pitch, yaw) = roll_pitch_heading_from_rot_nav_from_body(r.matrix());
        let values = [
            s.time.seconds(),
            s.position.lat.to_degrees(),
            s.position.lon.to_degrees(),
            s.position.height,
            s.vel_in_ned.x,
            s.vel_in_ned.y,
            s.vel_in_ned.z,
            roll.to_degrees(),
            pitch.to_degrees(),
            yaw.to_degrees(),
        ];
        if let Some(k) = values.iter().position(|v| !v.is_finite()) {
            return Err(IoError::Invalid {
                file,
                field: format!("state[{i}].{}", NAV_COLUMNS[k + 1]),
                message: format!("not a finite number: {}", values[k]),
            });
        }
        let _ = write!(text, "{week}");
        for v in values {
            let _ = write!(text, " {v:.16e}");
        }
        text.push('\n');
    }
    crate::write_atomically(path, text.as_bytes())
}

/// Reads a KF-GINS navigation result file (or the demo's `truth.nav`). The week may be written
/// as an integer or as a number with an integral value (`0.000`).
pub fn read_nav(path: &Path) -> Result<Vec<NavEpoch>, IoError> {
    parse_nav(&read_text(path)?, &name(path))
}

/// Parses the text of a KF-GINS navigation result file; `file` names it in errors.
pub fn parse_nav(text: &str, file: &str) -> Result<Vec<NavEpoch>, IoError> {
    let recs = records(text, file, &NAV_COLUMNS)?;
    let mut out = Vec::with_capacity(recs.len());
    for (line, fields) in &recs {
        let line = *line;
        let week_value = number(file, line, "week", fields[0])?;
        if week_value.fract() != 0.0 || !(0.0..=f64::from(u32::MAX)).contains(&week_value) {
            return Err(parse_error(
                file,
                line,
                "week",
                format!(
                    "expected a non-negative whole week number, found `{}`",
                    show(fields[0])
                ),
            ));
        }
        let mut v = [0.0; 10];
        for (k, value) in v.iter_mut().enumerate() {
            *value = if k == 1 {
                latitude(file, line, NAV_COLUMNS[2], fields[2])?
            } else {
                number(file, line, NAV_COLUMNS[k + 1], fields[k + 1])?
            };
        }
        let rot = rot_nav_from_body_from_roll_pitch_heading(
            v[7].to_radians(),
            v[8].to_radians(),
            v[9].to_radians(),
        );
        out.push(NavEpoch {
            // Checked above: whole and within u32.
            week: week_value as u32,
            state: NavState {
                time: GpsTime(v[0]),
                position: Geodetic::from_degrees(v[1], v[2], v[3]),
                vel_in_ned: Vector3::new(v[4], v[5], v[6]),
                rot_nav_from_body: UnitQuaternion::from_rotation_matrix(
                    &Rotation3::from_matrix_unchecked(rot),
                ),
            },
        });
    }
    Ok(out)
}

// ---------------------------------------------------------------------------------------------
// Configuration
// ---------------------------------------------------------------------------------------------

/// The IMU noise model of a KF-GINS configuration (`imunoise:` block), units as in the file.
#[derive(Debug, Clone, PartialEq)]
pub struct KfGinsImuNoise {
    /// `arw`: angular random walk per axis (deg/√h).
    pub arw_deg_per_sqrt_h: [f64; 3],
    /// `vrw`: velocity random walk per axis (m/s/√h).
    pub vrw_m_per_s_per_sqrt_h: [f64; 3],
    /// `gbstd`: gyro bias standard deviation (deg/h).
    pub gyro_bias_std_deg_per_h: [f64; 3],
    /// `abstd`: accelerometer bias standard deviation (mGal).
    pub accel_bias_std_mgal: [f64; 3],
    /// `gsstd`: gyro scale-factor standard deviation (ppm).
    pub gyro_scale_std_ppm: [f64; 3],
    /// `asstd`: accelerometer scale-factor standard deviation (ppm).
    pub accel_scale_std_ppm: [f64; 3],
    /// `corrtime`: correlation time of the first-order Gauss–Markov bias and scale errors (h).
    pub corr_time_h: f64,
}

/// The top-level keys of a configuration: every key KF-GINS's `kf_gins.cpp` reads (all of them
/// are read into [`KfGinsConfig`]) and orient's `gate…` keys. Any other key is an error.
pub const CONFIG_KEYS: &[&str] = &[
    "imupath",
    "gnsspath",
    "outputpath",
    "imudatalen",
    "imudatarate",
    "starttime",
    "endtime",
    "initpos",
    "initvel",
    "initatt",
    "initgyrbias",
    "initaccbias",
    "initgyrscale",
    "initaccscale",
    "initposstd",
    "initvelstd",
    "initattstd",
    "initbgstd",
    "initbastd",
    "initsgstd",
    "initsastd",
    "imunoise",
    "antlever",
    // orient's own (the χ² gate, docs/conventions.md §KF-GINS).
    "gateprobability",
    "gatemaxrefusals",
    "gatemaxrefusedtime",
    "gatereaction",
    // orient's: non-holonomic constraints (docs/conventions.md §KF-GINS).
    "nhcstd",
];

/// The keys of the `imunoise:` block.
pub const IMU_NOISE_KEYS: &[&str] = &["arw", "vrw", "gbstd", "abstd", "gsstd", "asstd", "corrtime"];

/// Levenshtein distance (insertions, deletions, substitutions of characters).
fn edit_distance(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diagonal = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let next = (row[j + 1] + 1)
                .min(row[j] + 1)
                .min(diagonal + usize::from(ca != *cb));
            diagonal = row[j + 1];
            row[j + 1] = next;
        }
    }
    row[b.len()]
}

/// The error for the first key of `entries` (under `prefix`) that is not in `known`: its line,
/// its path and the nearest known key when that is at most a third of the key's length (at
/// least 2) edits away.
fn check_keys(file: &str, prefix: &str, entries: &[Entry], known: &[&str]) -> Result<(), IoError> {
    let Some(e) = entries.iter().find(|e| !known.contains(&e.key.as_str())) else {
        return Ok(());
    };
    let path = |k: &str| {
        if prefix.is_empty() {
            k.to_owned()
        } else {
            format!("{prefix}.{k}")
        }
    };
    let key = e.key.to_lowercase();
    let nearest = known
        .iter()
        .map(|k| (edit_distance(&key, k), *k))
        .min()
        .filter(|(d, _)| *d <= (key.chars().count() / 3).max(2));
    let message = match nearest {
        Some((_, k)) => format!("unknown key (did you mean `{}`?)", path(k)),
        None => format!(
            "unknown key (the keys {} are: {})",
            if prefix.is_empty() {
                "of a KF-GINS configuration".to_owned()
            } else {
                format!("of `{prefix}:`")
            },
            known.join(", ")
        ),
    };
    Err(parse_error(file, e.line, path(&e.key), message))
}

/// A KF-GINS YAML configuration read as is (units as in the file, named in the field names;
/// axes of IMU quantities forward-right-down). The YAML key of each field is given in its
/// documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct KfGinsConfig {
    /// `imupath`.
    pub imu_path: String,
    /// `gnsspath`.
    pub gnss_path: String,
    /// `outputpath` (optional).
    pub output_path: Option<String>,
    /// `imudatalen`: number of IMU columns (default 7).
    pub imu_data_columns: u64,
    /// `imudatarate` (Hz).
    pub imu_data_rate_hz: f64,
    /// `starttime`: GPS seconds of week (s).
    pub start_time_s: GpsTime,
    /// `endtime` (GPS seconds of week); `None` when the file says `-1` (process to the end of
    /// the IMU file).
    pub end_time_s: Option<GpsTime>,
    /// `initpos`: latitude (deg), longitude (deg), ellipsoidal height (m).
    pub init_lat_lon_deg_height_m: [f64; 3],
    /// `initvel`: north, east, down (m/s).
    pub init_vel_ned_m_per_s: [f64; 3],
    /// `initatt`: roll, pitch, yaw (deg), ZYX sequence (= seed eq. 3).
    pub init_roll_pitch_yaw_deg: [f64; 3],
    /// `initgyrbias` (deg/h); zeros if absent.
    pub init_gyro_bias_deg_per_h: [f64; 3],
    /// `initaccbias` (mGal); zeros if absent.
    pub init_accel_bias_mgal: [f64; 3],
    /// `initgyrscale` (ppm); zeros if absent.
    pub init_gyro_scale_ppm: [f64; 3],
    /// `initaccscale` (ppm); zeros if absent.
    pub init_accel_scale_ppm: [f64; 3],
    /// `initposstd`: north, east, down (m).
    pub init_pos_std_ned_m: [f64; 3],
    /// `initvelstd`: north, east, down (m/s).
    pub init_vel_std_ned_m_per_s: [f64; 3],
    /// `initattstd`: roll, pitch, yaw (deg).
    pub init_att_std_roll_pitch_yaw_deg: [f64; 3],
    /// `initbgstd` (deg/h); `None` if absent (KF-GINS then uses `imunoise.gbstd`).
    pub init_gyro_bias_std_deg_per_h: Option<[f64; 3]>,
    /// `initbastd` (mGal); `None` if absent (then `imunoise.abstd`).
    pub init_accel_bias_std_mgal: Option<[f64; 3]>,
    /// `initsgstd` (ppm); `None` if absent (then `imunoise.gsstd`).
    pub init_gyro_scale_std_ppm: Option<[f64; 3]>,
    /// `initsastd` (ppm); `None` if absent (then `imunoise.asstd`).
    pub init_accel_scale_std_ppm: Option<[f64; 3]>,
    /// `imunoise`.
    pub imu_noise: KfGinsImuNoise,
    /// `antlever`: GNSS antenna lever arm, forward, right, down in the IMU frame (m).
    pub antenna_lever_arm_in_body_m: [f64; 3],
    /// The χ² gate ([`orient_ins::gate::GateOptions`]; orient's keys, not KF-GINS's):
    /// `gateprobability` in (0, 1), `gatemaxrefusals` ≥ 1, `gatemaxrefusedtime` (s) > 0,
    /// `gatereaction` `off` | `inflate` | `reset`; `None` where absent (the defaults).
    pub gate_probability: Option<f64>,
    pub gate_max_refusals: Option<u64>,
    pub gate_max_refused_time_s: Option<f64>,
    pub gate_reaction: Option<Reacquire>,
    /// `nhcstd` (m/s, > 0; orient's key): non-holonomic constraints on, with this σ of the
    /// lateral and vertical body velocity ([`orient_ins::nhc`]); `None` where absent (off
    /// unless `orient ins --nhc`).
    pub nhc_std_m_per_s: Option<f64>,
}

#[derive(Debug)]
enum Value {
    Scalar(String),
    List(Vec<String>),
    Map(Vec<Entry>),
}

#[derive(Debug)]
struct Entry {
    key: String,
    line: usize,
    value: Value,
}

/// Removes a `#` comment (at the start or after a blank, outside quotes).
fn strip_comment(line: &str) -> &str {
    let mut quote = None;
    let mut prev_blank = true;
    for (i, c) in line.char_indices() {
        match quote {
            Some(q) if c == q => quote = None,
            Some(_) => {}
            None if c == '"' || c == '\'' => quote = Some(c),
            None if c == '#' && prev_blank => return &line[..i],
            None => {}
        }
        prev_blank = c == ' ' || c == '\t';
    }
    line
}

fn unquote(file: &str, line: usize, key: &str, text: &str) -> Result<String, IoError> {
    let t = text.trim();
    for q in ['"', '\''] {
        if let Some(rest) = t.strip_prefix(q) {
            return match rest.strip_suffix(q) {
                Some(inner) if !rest.is_empty() => Ok(inner.to_owned()),
                _ => Err(parse_error(
                    file,
                    line,
                    key,
                    format!("unterminated {q} quote"),
                )),
            };
        }
    }
    Ok(t.to_owned())
}

fn parse_value(file: &str, line: usize, key: &str, text: &str) -> Result<Value, IoError> {
    let t = text.trim();
    if let Some(rest) = t.strip_prefix('[') {
        let inner = rest
            .strip_suffix(']')
            .ok_or_else(|| parse_error(file, line, key, "a `[` list must close with `]`"))?;
        if inner.trim().is_empty() {
            return Ok(Value::List(Vec::new()));
        }
        let items = inner
            .split(',')
            .map(|item| unquote(file, line, key, item))
            .collect::<Result<Vec<_>, _>>()?;
        return Ok(Value::List(items));
    }
    if t.starts_with(['{', '&', '*', '|', '>', '!']) || t == "-" || t.starts_with("- ") {
        return Err(parse_error(
            file,
            line,
            key,
            format!("unsupported YAML construct `{}`", show(t)),
        ));
    }
    Ok(Value::Scalar(unquote(file, line, key, t)?))
}

/// Parses the KF-GINS YAML subset into top-level entries.
fn parse_yaml(text: &str, file: &str) -> Result<Vec<Entry>, IoError> {
    let mut top: Vec<Entry> = Vec::new();
    // Whether the last top-level entry is an open block (`key:` with nothing after it).
    let mut open_block = false;
    // The last entry was `key:` with nothing after it and may take `- item` lines: whether it
    // is nested (the last child of the last top-level entry) or top-level, and whether it has
    // taken one.
    let mut sequence: Option<bool> = None;
    let mut items_seen = false;
    let mut lines = numbered_lines(text).peekable();
    while let Some((line, raw_line)) = lines.next() {
        let content = strip_comment(raw_line).trim_end();
        if content.trim().is_empty() {
            continue;
        }
        let indent_text = &content[..content.len() - content.trim_start().len()];
        if indent_text.contains('\t') {
            return Err(parse_error(
                file,
                line,
                "indentation",
                "tabs are not allowed in YAML indentation",
            ));
        }
        let body = content.trim_start();
        if body == "---" || body == "..." {
            continue;
        }
        if body == "-" || body.starts_with("- ") {
            let Some(nested) = sequence else {
                return Err(parse_error(
                    file,
                    line,
                    show(body),
                    "a `- item` line must follow a `key:` that has nothing after it",
                ));
            };
            let path = match (nested, top.last()) {
                (true, Some(parent)) => format!("{}.{}", parent.key, entry_key(&top, true)),
                _ => entry_key(&top, false),
            };
            let Value::Scalar(item) = parse_value(file, line, &path, body[1..].trim())? else {
                return Err(parse_error(
                    file,
                    line,
                    path,
                    "a sequence item must be a scalar",
                ));
            };
            if let Some(entry) = last_entry_mut(&mut top, nested) {
                match &mut entry.value {
                    Value::List(items) => items.push(item),
                    value => *value = Value::List(vec![item]),
                }
            }
            if !nested {
                open_block = false;
            }
            items_seen = true;
            continue;
        }
        if sequence == Some(true) && !items_seen {
            return Err(deeper_nesting(file, &top));
        }
        sequence = None;
        items_seen = false;
        let Some((key_text, value_text)) = body
            .split_once(':')
            .filter(|(_, v)| v.is_empty() || v.starts_with(' '))
        else {
            return Err(parse_error(
                file,
                line,
                show(body),
                "expected `key: value` (block sequences `- item` and other YAML constructs are not supported)",
            ));
        };
        let key = unquote(file, line, key_text, key_text)?;
        let nested = !indent_text.is_empty();
        let path = if nested {
            match top.last() {
                Some(parent) if open_block => format!("{}.{key}", parent.key),
                _ => {
                    return Err(parse_error(
                        file,
                        line,
                        key,
                        "indented key without a parent block key (`name:` on its own line)",
                    ))
                }
            }
        } else {
            key.clone()
        };
        let mut value_text = value_text.trim().to_owned();
        // A `[` list spread over several lines: joined up to the line with its `]` (a line
        // with a `key:` ends the search, and the list is reported as not closed).
        if value_text.starts_with('[') && !value_text.contains(']') {
            while let Some(&(_, next)) = lines.peek() {
                let next = strip_comment(next).trim();
                if next.contains(':') {
                    break;
                }
                lines.next();
                value_text.push(' ');
                value_text.push_str(next);
                if next.contains(']') {
                    break;
                }
            }
        }
        let value = if value_text.is_empty() {
            sequence = Some(nested);
            Value::Map(Vec::new())
        } else {
            parse_value(file, line, &path, &value_text)?
        };
        let entry = Entry { key, line, value };
        let siblings: &mut Vec<Entry> = if nested {
            match top.last_mut().map(|p| &mut p.value) {
                Some(Value::Map(children)) => children,
                _ => {
                    return Err(parse_error(
                        file,
                        line,
                        path,
                        "indented key without a parent block key",
                    ))
                }
            }
        } else {
            &mut top
        };
        if let Some(first) = siblings.iter().find(|e| e.key == entry.key) {
            return Err(parse_error(
                file,
                line,
                path,
                format!("duplicate key (first on line {})", first.line),
            ));
        }
        open_block = !nested && matches!(entry.value, Value::Map(_)) || (nested && open_block);
        siblings.push(entry);
    }
    if sequence == Some(true) && !items_seen {
        return Err(deeper_nesting(file, &top));
    }
    Ok(top)
}

/// The last top-level entry, or (`nested`) its last child.
fn last_entry_mut(top: &mut [Entry], nested: bool) -> Option<&mut Entry> {
    let last = top.last_mut()?;
    if !nested {
        return Some(last);
    }
    match &mut last.value {
        Value::Map(children) => children.last_mut(),
        _ => None,
    }
}

/// A nested `key:` with nothing after it that took no `- item` line: a block two levels deep.
fn deeper_nesting(file: &str, top: &[Entry]) -> IoError {
    let parent = top.last().map_or("", |p| p.key.as_str());
    let line = match top.last().map(|p| &p.value) {
        Some(Value::Map(children)) => children.last().map_or(0, |c| c.line),
        _ => 0,
    };
    parse_error(
        file,
        line,
        format!("{parent}.{}", entry_key(top, true)),
        "nesting deeper than one level is not supported",
    )
}

/// The key of the last top-level entry, or (`nested`) of its last child.
fn entry_key(top: &[Entry], nested: bool) -> String {
    let Some(last) = top.last() else {
        return String::new();
    };
    if !nested {
        return last.key.clone();
    }
    match &last.value {
        Value::Map(children) => children.last().map_or(String::new(), |c| c.key.clone()),
        _ => String::new(),
    }
}

/// Typed access to the entries of one YAML mapping.
struct Fields<'a> {
    file: &'a str,
    prefix: &'a str,
    entries: &'a [Entry],
    /// Line reported for a missing key.
    missing_line: usize,
}

impl<'a> Fields<'a> {
    fn new(file: &'a str, prefix: &'a str, entries: &'a [Entry], missing_line: usize) -> Self {
        Self {
            file,
            prefix,
            entries,
            missing_line,
        }
    }

    fn path(&self, key: &str) -> String {
        if self.prefix.is_empty() {
            key.to_owned()
        } else {
            format!("{}.{key}", self.prefix)
        }
    }

    fn get(&mut self, key: &str) -> Option<&'a Entry> {
        self.entries.iter().find(|e| e.key == key)
    }

    fn require(&mut self, key: &str) -> Result<&'a Entry, IoError> {
        let line = self.missing_line;
        let path = self.path(key);
        self.get(key)
            .ok_or_else(|| parse_error(self.file, line, path, "missing required key"))
    }

    fn scalar_of(&self, key: &str, e: &'a Entry) -> Result<&'a str, IoError> {
        match &e.value {
            Value::Scalar(s) => Ok(s),
            _ => Err(parse_error(
                self.file,
                e.line,
                self.path(key),
                "expected a single value",
            )),
        }
    }

    fn string(&mut self, key: &str) -> Result<String, IoError> {
        let e = self.require(key)?;
        self.scalar_of(key, e).map(str::to_owned)
    }

    fn opt_string(&mut self, key: &str) -> Result<Option<String>, IoError> {
        match self.get(key) {
            Some(e) => self.scalar_of(key, e).map(|s| Some(s.to_owned())),
            None => Ok(None),
        }
    }

    fn number_of(&self, key: &str, e: &'a Entry) -> Result<f64, IoError> {
        let s = self.scalar_of(key, e)?;
        number(self.file, e.line, &self.path(key), s)
    }

    fn number(&mut self, key: &str) -> Result<f64, IoError> {
        let e = self.require(key)?;
        self.number_of(key, e)
    }

    fn vec3_of(&self, key: &str, e: &'a Entry) -> Result<[f64; 3], IoError> {
        let path = self.path(key);
        let Value::List(items) = &e.value else {
            return Err(parse_error(
                self.file,
                e.line,
                path,
                "expected a list `[a, b, c]`",
            ));
        };
        if items.len() != 3 {
            return Err(parse_error(
                self.file,
                e.line,
                path,
                format!("expected 3 values, found {}", items.len()),
            ));
        }
        let mut v = [0.0; 3];
        for (k, item) in items.iter().enumerate() {
            v[k] = number(self.file, e.line, &format!("{path}[{k}]"), item)?;
        }
        Ok(v)
    }

    fn vec3(&mut self, key: &str) -> Result<[f64; 3], IoError> {
        let e = self.require(key)?;
        self.vec3_of(key, e)
    }

    fn opt_vec3(&mut self, key: &str) -> Result<Option<[f64; 3]>, IoError> {
        match self.get(key) {
            Some(e) => self.vec3_of(key, e).map(Some),
            None => Ok(None),
        }
    }

    /// A required number that must be > 0 (a rate, a correlation time).
    fn positive_number(&mut self, key: &str) -> Result<f64, IoError> {
        let e = self.require(key)?;
        let v = self.number_of(key, e)?;
        if v > 0.0 {
            Ok(v)
        } else {
            Err(parse_error(
                self.file,
                e.line,
                self.path(key),
                format!("must be > 0, found {v}"),
            ))
        }
    }

    /// An optional number that must satisfy `ok` (`what` says how in the error).
    fn opt_number_in(
        &mut self,
        key: &str,
        what: &str,
        ok: impl Fn(f64) -> bool,
    ) -> Result<Option<f64>, IoError> {
        let Some(e) = self.get(key) else {
            return Ok(None);
        };
        let v = self.number_of(key, e)?;
        if ok(v) {
            Ok(Some(v))
        } else {
            Err(parse_error(
                self.file,
                e.line,
                self.path(key),
                format!("must be {what}, found {v}"),
            ))
        }
    }

    /// A list of three standard deviations (or noise densities), each ≥ 0.
    fn std_vec3_of(&self, key: &str, e: &'a Entry) -> Result<[f64; 3], IoError> {
        let v = self.vec3_of(key, e)?;
        if let Some(k) = v.iter().position(|&x| x < 0.0) {
            return Err(parse_error(
                self.file,
                e.line,
                format!("{}[{k}]", self.path(key)),
                format!("a standard deviation must be >= 0, found {}", v[k]),
            ));
        }
        Ok(v)
    }

    fn std_vec3(&mut self, key: &str) -> Result<[f64; 3], IoError> {
        let e = self.require(key)?;
        self.std_vec3_of(key, e)
    }

    fn opt_std_vec3(&mut self, key: &str) -> Result<Option<[f64; 3]>, IoError> {
        match self.get(key) {
            Some(e) => self.std_vec3_of(key, e).map(Some),
            None => Ok(None),
        }
    }
}

/// Reads a KF-GINS YAML configuration (see the module documentation).
pub fn read_config(path: &Path) -> Result<KfGinsConfig, IoError> {
    parse_config(&read_text(path)?, &name(path))
}

/// Parses the text of a KF-GINS YAML configuration; `file` names it in errors. A missing key
/// is reported at the last line of the file (or of its block).
pub fn parse_config(text: &str, file: &str) -> Result<KfGinsConfig, IoError> {
    let top = parse_yaml(text, file)?;
    check_keys(file, "", &top, CONFIG_KEYS)?;
    if let Some(Value::Map(noise)) = top.iter().find(|e| e.key == "imunoise").map(|e| &e.value) {
        check_keys(file, "imunoise", noise, IMU_NOISE_KEYS)?;
    }
    let last_line = numbered_lines(text).count().max(1);
    let mut f = Fields::new(file, "", &top, last_line);

    let noise_entry = f.require("imunoise")?;
    let Value::Map(noise_entries) = &noise_entry.value else {
        return Err(parse_error(
            file,
            noise_entry.line,
            "imunoise",
            "expected a block of keys (`imunoise:` followed by indented `arw: [...]`, …)",
        ));
    };
    let noise_line = noise_entries.last().map_or(noise_entry.line, |e| e.line);
    let mut n = Fields::new(file, "imunoise", noise_entries, noise_line);
    let imu_noise = KfGinsImuNoise {
        arw_deg_per_sqrt_h: n.std_vec3("arw")?,
        vrw_m_per_s_per_sqrt_h: n.std_vec3("vrw")?,
        gyro_bias_std_deg_per_h: n.std_vec3("gbstd")?,
        accel_bias_std_mgal: n.std_vec3("abstd")?,
        gyro_scale_std_ppm: n.std_vec3("gsstd")?,
        accel_scale_std_ppm: n.std_vec3("asstd")?,
        corr_time_h: n.positive_number("corrtime")?,
    };

    let imu_data_columns = match f.get("imudatalen") {
        Some(e) => {
            let s = f.scalar_of("imudatalen", e)?;
            let columns = crate::text::unsigned(file, e.line, "imudatalen", s)?;
            if columns < 7 {
                return Err(parse_error(
                    file,
                    e.line,
                    "imudatalen",
                    format!("an IMU record has at least 7 columns (sow, 3 dtheta, 3 dvel), found {columns}"),
                ));
            }
            columns
        }
        None => 7,
    };
    let start_time_s = GpsTime(f.number("starttime")?);
    let end_time_s = match f.get("endtime") {
        Some(e) => {
            let t = f.number_of("endtime", e)?;
            if t == -1.0 {
                None
            } else if GpsTime(t) > start_time_s {
                Some(GpsTime(t))
            } else {
                return Err(parse_error(
                    file,
                    e.line,
                    "endtime",
                    format!("must be -1 (to the end of the IMU file) or > starttime ({start_time_s} s), found {t}"),
                ));
            }
        }
        None => None,
    };
    let config = KfGinsConfig {
        imu_path: f.string("imupath")?,
        gnss_path: f.string("gnsspath")?,
        output_path: f.opt_string("outputpath")?,
        imu_data_columns,
        imu_data_rate_hz: f.positive_number("imudatarate")?,
        start_time_s,
        end_time_s,
        init_lat_lon_deg_height_m: f.vec3("initpos")?,
        init_vel_ned_m_per_s: f.vec3("initvel")?,
        init_roll_pitch_yaw_deg: f.vec3("initatt")?,
        init_gyro_bias_deg_per_h: f.opt_vec3("initgyrbias")?.unwrap_or_default(),
        init_accel_bias_mgal: f.opt_vec3("initaccbias")?.unwrap_or_default(),
        init_gyro_scale_ppm: f.opt_vec3("initgyrscale")?.unwrap_or_default(),
        init_accel_scale_ppm: f.opt_vec3("initaccscale")?.unwrap_or_default(),
        init_pos_std_ned_m: f.std_vec3("initposstd")?,
        init_vel_std_ned_m_per_s: f.std_vec3("initvelstd")?,
        init_att_std_roll_pitch_yaw_deg: f.std_vec3("initattstd")?,
        init_gyro_bias_std_deg_per_h: f.opt_std_vec3("initbgstd")?,
        init_accel_bias_std_mgal: f.opt_std_vec3("initbastd")?,
        init_gyro_scale_std_ppm: f.opt_std_vec3("initsgstd")?,
        init_accel_scale_std_ppm: f.opt_std_vec3("initsastd")?,
        imu_noise,
        antenna_lever_arm_in_body_m: f.vec3("antlever")?,
        gate_probability: f
            .opt_number_in("gateprobability", "in (0, 1)", |v| v > 0.0 && v < 1.0)?,
        gate_max_refusals: match f.get("gatemaxrefusals") {
            Some(e) => {
                let n = crate::text::unsigned(
                    file,
                    e.line,
                    "gatemaxrefusals",
                    f.scalar_of("gatemaxrefusals", e)?,
                )?;
                if n == 0 {
                    return Err(parse_error(file, e.line, "gatemaxrefusals", "must be ≥ 1"));
                }
                Some(n)
            }
            None => None,
        },
        gate_max_refused_time_s: f.opt_number_in("gatemaxrefusedtime", "> 0 s", |v| v > 0.0)?,
        gate_reaction: match f.get("gatereaction") {
            Some(e) => {
                let name = f.scalar_of("gatereaction", e)?;
                Some(Reacquire::from_name(name).ok_or_else(|| {
                    parse_error(
                        file,
                        e.line,
                        "gatereaction",
                        format!("expected `off`, `inflate` or `reset`, found `{name}`"),
                    )
                })?)
            }
            None => None,
        },
        nhc_std_m_per_s: f.opt_number_in("nhcstd", "> 0 m/s", |v| v > 0.0)?,
    };
    if let Some(e) = f.get("initpos") {
        if !(-90.0..=90.0).contains(&config.init_lat_lon_deg_height_m[0]) {
            return Err(parse_error(
                file,
                e.line,
                "initpos[0]",
                "latitude is outside [-90, 90] degrees",
            ));
        }
    }
    Ok(config)
}

/// The YAML text of a string value: quoted with `"` (or `'` if it contains `"`); `None` if it
/// cannot be written so that [`parse_config`] reads it back (control characters, both quotes).
fn yaml_string(value: &str) -> Option<String> {
    if value.chars().any(char::is_control) {
        return None;
    }
    ['"', '\'']
        .into_iter()
        .find(|&q| !value.contains(q))
        .map(|q| format!("{q}{value}{q}"))
}

/// `[a, b, c]` with each number in Rust's shortest round-trip form (`{:?}`).
fn yaml_vec3(v: &[f64; 3]) -> String {
    format!("[{:?}, {:?}, {:?}]", v[0], v[1], v[2])
}

/// Writes `config` as a KF-GINS YAML file (atomically) with the keys KF-GINS uses; numbers in
/// shortest round-trip form, `endtime: -1` for `None`, optional keys (`outputpath`,
/// `initbgstd`, `initbastd`, `initsgstd`, `initsastd`) only when set. The text is parsed back before writing: anything [`parse_config`] would reject or
/// read differently (a non-finite number, a negative standard deviation, `end_time_s ==
/// Some(-1.0)`, a path with a control character or with both quote characters) is refused as
/// [`IoError::Invalid`] naming the key, and nothing is written.
pub fn write_config(path: &Path, config: &KfGinsConfig) -> Result<(), IoError> {
    let file = name(path);
    let invalid = |field: &str, message: String| IoError::Invalid {
        file: file.clone(),
        field: field.to_owned(),
        message,
    };
    let string = |key: &str, value: &str| {
        yaml_string(value).ok_or_else(|| {
            invalid(
                key,
                format!(
                    "`{}` cannot be written as a YAML string (control character, or both quote characters)",
                    show(value)
                ),
            )
        })
    };
    if config.end_time_s == Some(GpsTime(-1.0)) {
        return Err(invalid(
            "endtime",
            "-1 in the file means no end time; use `None`".to_owned(),
        ));
    }

    let mut text = String::from("# KF-GINS configuration\n");
    let _ = writeln!(text, "imupath: {}", string("imupath", &config.imu_path)?);
    let _ = writeln!(text, "gnsspath: {}", string("gnsspath", &config.gnss_path)?);
    if let Some(out) = &config.output_path {
        let _ = writeln!(text, "outputpath: {}", string("outputpath", out)?);
    }
    let _ = writeln!(text, "imudatalen: {}", config.imu_data_columns);
    let _ = writeln!(text, "imudatarate: {:?}", config.imu_data_rate_hz);
    let _ = writeln!(text, "starttime: {:?}", config.start_time_s.seconds());
    match config.end_time_s {
        Some(t) => {
            let _ = writeln!(text, "endtime: {:?}", t.seconds());
        }
        None => text.push_str("endtime: -1\n"),
    }
    let vectors: [(&str, Option<&[f64; 3]>); 14] = [
        ("initpos", Some(&config.init_lat_lon_deg_height_m)),
        ("initvel", Some(&config.init_vel_ned_m_per_s)),
        ("initatt", Some(&config.init_roll_pitch_yaw_deg)),
        ("initgyrbias", Some(&config.init_gyro_bias_deg_per_h)),
        ("initaccbias", Some(&config.init_accel_bias_mgal)),
        ("initgyrscale", Some(&config.init_gyro_scale_ppm)),
        ("initaccscale", Some(&config.init_accel_scale_ppm)),
        ("initposstd", Some(&config.init_pos_std_ned_m)),
        ("initvelstd", Some(&config.init_vel_std_ned_m_per_s)),
        ("initattstd", Some(&config.init_att_std_roll_pitch_yaw_deg)),
        ("initbgstd", config.init_gyro_bias_std_deg_per_h.as_ref()),
        ("initbastd", config.init_accel_bias_std_mgal.as_ref()),
        ("initsgstd", config.init_gyro_scale_std_ppm.as_ref()),
        ("initsastd", config.init_accel_scale_std_ppm.as_ref()),
    ];
    for (key, value) in vectors {
        if let Some(v) = value {
            let _ = writeln!(text, "{key}: {}", yaml_vec3(v));
        }
    }
    if let Some(p) = config.gate_probability {
        let _ = writeln!(text, "gateprobability: {p:?}");
    }
    if let Some(n) = config.gate_max_refusals {
        let _ = writeln!(text, "gatemaxrefusals: {n}");
    }
    if let Some(t) = config.gate_max_refused_time_s {
        let _ = writeln!(text, "gatemaxrefusedtime: {t:?}");
    }
    if let Some(r) = config.gate_reaction {
        let _ = writeln!(text, "gatereaction: {}", r.name());
    }
    if let Some(s) = config.nhc_std_m_per_s {
        let _ = writeln!(text, "nhcstd: {s:?}");
    }
    let noise = &config.imu_noise;
    text.push_str("imunoise:\n");
    for (key, v) in [
        ("arw", &noise.arw_deg_per_sqrt_h),
        ("vrw", &noise.vrw_m_per_s_per_sqrt_h),
        ("gbstd", &noise.gyro_bias_std_deg_per_h),
        ("abstd", &noise.accel_bias_std_mgal),
        ("gsstd", &noise.gyro_scale_std_ppm),
        ("asstd", &noise.accel_scale_std_ppm),
    ] {
        let _ = writeln!(text, "  {key}: {}", yaml_vec3(v));
    }
    let _ = writeln!(text, "  corrtime: {:?}", noise.corr_time_h);
    let _ = writeln!(
        text,
        "antlever: {}",
        yaml_vec3(&config.antenna_lever_arm_in_body_m)
    );

    let back = parse_config(&text, &file).map_err(|e| match e {
        IoError::Parse { field, message, .. } => invalid(&field, message),
        other => other,
    })?;
    if back != *config {
        return Err(invalid(
            "config",
            "the written text would not read back equal".to_owned(),
        ));
    }
    crate::write_atomically(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{shared_file, temp_files};

    fn parse_err(e: IoError) -> (String, usize, String, String) {
        match e {
            IoError::Parse {
                file,
                line,
                field,
                message,
            } => (file, line, field, message),
            other => panic!("expected a parse error, got {other:?}"),
        }
    }

    const IMU: &str = "# sow dtheta dvel\n\
        100.000 1e-5 -2e-5 3e-5 0.001 0.002 -0.049\n\
        \n\
        100.005 1.5e-5 -2e-5 3e-5 0.001 0.002 -0.049 99\n\
        100.010 2e-5 -2e-5 3e-5 0.001 0.002 -0.049\n";

    #[test]
    fn imu_file_reads_with_intervals() {
        let dir = temp_files("kfgins-imu", &[("imu.txt", IMU)]);
        let imu = read_imu(&dir.join("imu.txt")).unwrap();
        assert_eq!(imu.len(), 3);
        assert_eq!(imu[0].time, GpsTime(100.0));
        assert_eq!(imu[0].dt, 100.005 - 100.0);
        assert_eq!(imu[1].dt, 100.005 - 100.0);
        assert_eq!(imu[2].dt, 100.010 - 100.005);
        assert_eq!(imu[1].dtheta, Vector3::new(1.5e-5, -2e-5, 3e-5));
        assert_eq!(imu[2].dvel, Vector3::new(0.001, 0.002, -0.049));
    }

    #[test]
    fn imu_errors_name_line_and_field() {
        let bad_number = IMU.replace("1.5e-5", "x");
        let (file, line, field, message) =
            parse_err(parse_imu(&bad_number, "imu.txt").unwrap_err());
        assert_eq!(
            (file.as_str(), line, field.as_str()),
            ("imu.txt", 4, "dtheta_x")
        );
        assert!(message.contains("`x`"), "{message}");

        let back_in_time = IMU.replace("100.010", "100.005");
        let e = parse_imu(&back_in_time, "imu.txt").unwrap_err();
        assert!(
            e.to_string().starts_with("imu.txt:5: field `time`: "),
            "{e}"
        );

        let short = IMU.replace(" -0.049\n\n", "\n\n");
        let e = parse_imu(&short, "imu.txt").unwrap_err();
        assert_eq!(
            e.to_string(),
            "imu.txt:2: field `dvel_z`: missing: the record has 6 of 7 columns"
        );

        let nan = IMU.replace("0.002 -0.049 99", "NaN -0.049");
        let (_, line, field, _) = parse_err(parse_imu(&nan, "imu.txt").unwrap_err());
        assert_eq!((line, field.as_str()), (4, "dvel_y"));

        let one = "100.0 0 0 0 0 0 0\n";
        let (_, line, field, message) = parse_err(parse_imu(one, "imu.txt").unwrap_err());
        assert_eq!((line, field.as_str()), (1, "time"));
        assert!(message.contains("at least two"), "{message}");
        assert!(parse_imu("", "imu.txt").is_err());

        let missing = read_imu(Path::new("/nonexistent/imu.txt")).unwrap_err();
        assert!(matches!(missing, IoError::Open { .. }), "{missing:?}");
    }

    const GNSS: &str =
        "456250.000    30.4447858054   114.4718661162     21.095    0.010    0.009    0.019 \n\
        456251.000    30.4447857891   114.4718661133     21.091    0.010    0.009    0.019 \n";

    #[test]
    fn gnss_file_reads_and_checks() {
        let fixes = parse_gnss(GNSS, "g.txt").unwrap();
        assert_eq!(fixes.len(), 2);
        assert_eq!(fixes[1].time, GpsTime(456251.0));
        assert_eq!(fixes[0].position.lat, 30.4447858054f64.to_radians());
        assert_eq!(fixes[0].position.lon, 114.4718661162f64.to_radians());
        assert_eq!(fixes[0].position.height, 21.095);
        assert_eq!(fixes[0].sigma_ned, [0.010, 0.009, 0.019]);

        let e = parse_gnss(&GNSS.replace("0.019 \n456251", "0 \n456251"), "g.txt").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("g.txt:1: field `sigma_d_m`: must be > 0"),
            "{e}"
        );
        let e = parse_gnss(&GNSS.replace("30.4447857891", "91"), "g.txt").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("g.txt:2: field `lat_deg`: latitude"),
            "{e}"
        );
        let e = parse_gnss(&GNSS.replace("456251.000", "456250.000"), "g.txt").unwrap_err();
        assert!(e.to_string().starts_with("g.txt:2: field `time`: "), "{e}");
        // 13 columns: with the antenna velocity and its σ; 8 to 12: an error naming the column.
        let with_velocity = GNSS.replace(" 0.019 \n", " 0.019 0.5 -1.25 0.01 0.02 0.02 0.05\n");
        let (fixes, velocities) = parse_gnss_records(&with_velocity, "g.txt").unwrap();
        assert_eq!((fixes.len(), velocities.len()), (2, 2));
        assert_eq!(velocities[1].time, GpsTime(456251.0));
        assert_eq!(velocities[0].vel_in_ned, Vector3::new(0.5, -1.25, 0.01));
        assert_eq!(velocities[0].sigma_ned, [0.02, 0.02, 0.05]);
        let e = parse_gnss_records(&GNSS.replace(" 0.019 \n", " 0.019 0.5 -1.25\n"), "g.txt")
            .unwrap_err();
        assert!(
            e.to_string()
                .starts_with("g.txt:1: field `vel_d_m_per_s`: missing"),
            "{e}"
        );
        let e = parse_gnss_records(
            &with_velocity.replacen("0.02 0.05", "0.02 -0.05", 1),
            "g.txt",
        )
        .unwrap_err();
        assert!(
            e.to_string()
                .starts_with("g.txt:1: field `sigma_vel_d_m_per_s`: must be > 0"),
            "{e}"
        );
        let e = parse_gnss("1 2 3\n", "g.txt").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("g.txt:1: field `height_m`: missing"),
            "{e}"
        );
        let e = parse_gnss(&GNSS.replace("21.091", "inf"), "g.txt").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("g.txt:2: field `height_m`: not a finite"),
            "{e}"
        );
    }

    #[test]
    fn nav_file_round_trips() {
        let states: Vec<NavState> = (0..4)
            .map(|i| {
                let i = f64::from(i);
                let rot = rot_nav_from_body_from_roll_pitch_heading(
                    0.01 * i,
                    -0.03 + 0.02 * i,
                    -3.0 + 1.7 * i,
                );
                NavState {
                    time: GpsTime(456300.004412029 + 0.005 * i),
                    position: Geodetic::from_degrees(30.44 + 1e-6 * i, 114.47, 20.9 + i),
                    vel_in_ned: Vector3::new(0.1 * i, -0.2, 0.003),
                    rot_nav_from_body: UnitQuaternion::from_rotation_matrix(
                        &Rotation3::from_matrix_unchecked(rot),
                    ),
                }
            })
            .collect();
        let dir = temp_files("kfgins-nav", &[]);
        let path = dir.join("out.nav");
        write_nav(&path, 2200, &states).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        assert_eq!(text.lines().count(), 4);
        assert_eq!(text.lines().next().unwrap().split_whitespace().count(), 11);
        let back = read_nav(&path).unwrap();
        assert_eq!(back.len(), 4);
        for (a, b) in states.iter().zip(&back) {
            assert_eq!(b.week, 2200);
            assert_eq!(a.time, b.state.time);
            assert!((a.position.lat - b.state.position.lat).abs() < 1e-15);
            assert!((a.position.lon - b.state.position.lon).abs() < 1e-15);
            assert_eq!(a.position.height, b.state.position.height);
            assert_eq!(a.vel_in_ned, b.state.vel_in_ned);
            assert!(a.rot_nav_from_body.angle_to(&b.state.rot_nav_from_body) < 1e-14);
        }
        // truth.nav style: week 0 written as a float, yaw beyond 180°.
        let truth =
            "0.000 456300.004412 30.4447873701 114.4718632047 20.899 0 0 0 0.854 -2.03 185.7\n";
        let back = parse_nav(truth, "truth.nav").unwrap();
        let (_, _, yaw) = roll_pitch_heading_from_rot_nav_from_body(
            back[0]
                .state
                .rot_nav_from_body
                .to_rotation_matrix()
                .matrix(),
        );
        assert!((yaw.to_degrees() - (185.7 - 360.0)).abs() < 1e-9);

        let e = parse_nav(&truth.replace("0.000 ", "1.5 "), "t.nav").unwrap_err();
        assert!(e.to_string().starts_with("t.nav:1: field `week`: "), "{e}");
        let e = parse_nav(&truth.replace(" 185.7", " yaw"), "t.nav").unwrap_err();
        assert!(
            e.to_string().starts_with("t.nav:1: field `yaw_deg`: "),
            "{e}"
        );
        let e = parse_nav(&truth.replace(" 185.7", ""), "t.nav").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("t.nav:1: field `yaw_deg`: missing"),
            "{e}"
        );

        let mut bad = states[0];
        bad.vel_in_ned.y = f64::NAN;
        let e = write_nav(&dir.join("bad.nav"), 0, &[bad]).unwrap_err();
        assert!(e.to_string().contains("state[0].vel_e"), "{e}");
        assert!(!dir.join("bad.nav").exists());
    }

    const CONFIG: &str = r#"# comment
imupath: "./dataset/Leador-A15.txt"   # trailing comment
gnsspath: './dataset/GNSS #1.txt'
imudatarate: 200
starttime: 456300
endtime: -1
initpos: [ 30.4447873701, 114.4718632047, 20.899 ]
initvel: [ 0.0, 0.0, 0.0 ]
initatt: [ 0.85421502, -2.03480295, 185.70235133 ]
initposstd: [ 0.005, 0.004, 0.008 ]
initvelstd: [ 0.003, 0.004, 0.004 ]
initattstd: [ 0.003, 0.003, 0.023 ]
initbgstd: [ 1, 1, 1 ]
imunoise:
  arw: [0.003, 0.003, 0.003]
  vrw: [0.03, 0.03, 0.03]
  gbstd: [0.027, 0.027, 0.027]
  abstd: [15.0, 15.0, 15.0]
  gsstd: [300.0, 300.0, 300.0]
  asstd: [300.0, 300.0, 300.0]
  corrtime: 4.0
  # end of the noise block
antlever:  [ 0.136, -0.301, -0.184 ]
# last line
"#;

    /// Block sequences (top level and nested, with comments between items) and `[` lists
    /// over several lines read the same values as the one-line lists.
    #[test]
    fn block_sequences_and_multi_line_lists_read_like_flow_lists() {
        let flow = parse_config(CONFIG, "k.yaml").unwrap();
        let spread = CONFIG
            .replacen(
                "initpos: [ 30.4447873701, 114.4718632047, 20.899 ]",
                "initpos:\n  - 30.4447873701   # latitude\n\n  - 114.4718632047\n  - 20.899",
                1,
            )
            .replacen(
                "initatt: [ 0.85421502, -2.03480295, 185.70235133 ]",
                "initatt: [ 0.85421502,\n           -2.03480295,  # pitch\n           185.70235133 ]",
                1,
            )
            .replacen(
                "  vrw: [0.03, 0.03, 0.03]",
                "  vrw:\n    - 0.03\n    - 0.03\n    - 0.03",
                1,
            )
            .replacen(
                "antlever:  [ 0.136, -0.301, -0.184 ]",
                "antlever:\n- 0.136\n- -0.301\n- -0.184",
                1,
            );
        assert_ne!(spread, CONFIG);
        let spread = parse_config(&spread, "k.yaml").unwrap();
        assert_eq!(spread, flow);
    }

    #[test]
    fn config_reads_with_defaults() {
        let c = parse_config(CONFIG, "k.yaml").unwrap();
        assert_eq!(c.imu_path, "./dataset/Leador-A15.txt");
        assert_eq!(c.gnss_path, "./dataset/GNSS #1.txt");
        assert_eq!(c.output_path, None);
        assert_eq!(c.imu_data_columns, 7);
        assert_eq!(c.imu_data_rate_hz, 200.0);
        assert_eq!(c.start_time_s, GpsTime(456300.0));
        assert_eq!(c.end_time_s, None);
        assert_eq!(
            c.init_roll_pitch_yaw_deg,
            [0.85421502, -2.03480295, 185.70235133]
        );
        assert_eq!(c.init_gyro_bias_deg_per_h, [0.0; 3]);
        assert_eq!(c.init_gyro_bias_std_deg_per_h, Some([1.0; 3]));
        assert_eq!(c.init_accel_bias_std_mgal, None);
        assert_eq!(c.imu_noise.corr_time_h, 4.0);
        assert_eq!(c.imu_noise.accel_bias_std_mgal, [15.0; 3]);
        assert_eq!(c.antenna_lever_arm_in_body_m, [0.136, -0.301, -0.184]);
        let c = parse_config(
            &CONFIG.replace("endtime: -1", "endtime: 457000.5"),
            "k.yaml",
        )
        .unwrap();
        assert_eq!(c.end_time_s, Some(GpsTime(457000.5)));
    }

    /// Each `(from, to, expected)`: `CONFIG` with `from` replaced by `to` fails with a message
    /// that starts with `expected`.
    fn assert_config_errors(cases: &[(&str, &str, &str)]) {
        for (from, to, expected) in cases {
            assert!(CONFIG.contains(from), "{from}");
            let e = parse_config(&CONFIG.replacen(from, to, 1), "k.yaml").unwrap_err();
            assert!(
                e.to_string().starts_with(expected),
                "{e}\n  expected: {expected}"
            );
        }
    }

    /// Issue 15 item 5: a key that is not KF-GINS's is an error naming file, line and the
    /// nearest known key (top level and in `imunoise:`); a key far from every known one lists
    /// them. The configurations shipped in the shared data and written by `write_config` read.
    #[test]
    fn unknown_keys_are_errors_with_the_nearest_known_key() {
        let cases = [
            (
                "initbgstd: [ 1, 1, 1 ]",
                "initbgstdd: [ 1, 1, 1 ]",
                "k.yaml:13: field `initbgstdd`: unknown key (did you mean `initbgstd`?)",
            ),
            (
                "  gbstd: [0.027, 0.027, 0.027]",
                "  gbstdd: [0.027, 0.027, 0.027]",
                "k.yaml:17: field `imunoise.gbstdd`: unknown key (did you mean `imunoise.gbstd`?)",
            ),
            (
                "initposstd: [ 0.005, 0.004, 0.008 ]",
                "initpostd: [ 0.005, 0.004, 0.008 ]",
                "k.yaml:10: field `initpostd`: unknown key (did you mean `initposstd`?)",
            ),
            (
                "# last line",
                "gnssoutage: true",
                "k.yaml:24: field `gnssoutage`: unknown key (the keys of a KF-GINS configuration are: imupath, gnsspath,",
            ),
            (
                "  # end of the noise block",
                "  extra: yes",
                "k.yaml:22: field `imunoise.extra`: unknown key (the keys of `imunoise:` are: arw, vrw,",
            ),
        ];
        assert_config_errors(&cases);
        assert_eq!(edit_distance("initbgstdd", "initbgstd"), 1);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("", "abc"), 3);
    }

    /// orient's gate keys are read, validated with their line, and written back.
    #[test]
    fn gate_keys_read_and_are_checked() {
        let text = CONFIG.replacen(
            "# last line",
            "gateprobability: 0.99\ngatemaxrefusals: 4\ngatemaxrefusedtime: 2.5\ngatereaction: reset",
            1,
        );
        let c = parse_config(&text, "k.yaml").unwrap();
        assert_eq!(c.gate_probability, Some(0.99));
        assert_eq!(c.gate_max_refusals, Some(4));
        assert_eq!(c.gate_max_refused_time_s, Some(2.5));
        assert_eq!(c.gate_reaction, Some(Reacquire::Reset));
        let dir = temp_files("kfgins-gate-keys", &[]);
        assert_config_round_trips(&c, &dir);
        let (options, _) = crate::kfgins_filter::filter_setup(&c, GpsTime(456300.0));
        assert_eq!(options.gate.max_refusals, 4);
        assert_eq!(options.gate.reaction, Reacquire::Reset);
        let last = "# last line";
        assert_config_errors(&[
            (last, "gateprobability: 1", "k.yaml:24: field `gateprobability`: must be in (0, 1), found 1"),
            (last, "gatemaxrefusals: 0", "k.yaml:24: field `gatemaxrefusals`: must be ≥ 1"),
            (last, "gatemaxrefusedtime: -1", "k.yaml:24: field `gatemaxrefusedtime`: must be > 0 s"),
            (last, "gatereaction: restart", "k.yaml:24: field `gatereaction`: expected `off`, `inflate` or `reset`, found `restart`"),
        ]);
    }

    #[test]
    fn config_errors_name_line_and_field() {
        let cases: [(&str, &str, &str); 11] = [
            (
                "initvel: [ 0.0, 0.0, 0.0 ]",
                "initvel: [ 0.0, 0.0 ]",
                "k.yaml:8: field `initvel`: expected 3 values, found 2",
            ),
            (
                "  vrw: [0.03, 0.03, 0.03]",
                "  vrw: [0.03, abc, 0.03]",
                "k.yaml:16: field `imunoise.vrw[1]`: expected a number, found `abc`",
            ),
            (
                "imudatarate: 200",
                "imudatarate: fast",
                "k.yaml:4: field `imudatarate`: expected a number, found `fast`",
            ),
            (
                "starttime: 456300\n",
                "",
                "k.yaml:23: field `starttime`: missing required key",
            ),
            (
                "  corrtime: 4.0\n",
                "",
                "k.yaml:20: field `imunoise.corrtime`: missing required key",
            ),
            (
                "# last line",
                "gnssoutage: true\n  - 1",
                "k.yaml:25: field `- 1`: a `- item` line must follow a `key:`",
            ),
            (
                "# last line",
                "gnssoutage: &flag true",
                "k.yaml:24: field `gnssoutage`: unsupported YAML construct `&flag true`",
            ),
            (
                "  corrtime: 4.0",
                "  corrtime:\n    deeper: 4.0",
                "k.yaml:21: field `imunoise.corrtime`: nesting deeper than one level",
            ),
            (
                "# last line",
                "starttime: 1",
                "k.yaml:24: field `starttime`: duplicate key (first on line 5)",
            ),
            (
                "initposstd: [ 0.005, 0.004, 0.008 ]",
                "initposstd: [ 0.005, 0.004,",
                "k.yaml:10: field `initposstd`: a `[` list must close",
            ),
            (
                "  arw: [0.003, 0.003, 0.003]",
                "\tarw: [0.003, 0.003, 0.003]",
                "k.yaml:15: field `indentation`: tabs",
            ),
        ];
        assert_config_errors(&cases);
        let e =
            parse_config(&CONFIG.replace("imunoise:\n", "imunoise: 3\n"), "k.yaml").unwrap_err();
        assert!(
            e.to_string()
                .starts_with("k.yaml:15: field `arw`: indented key without a parent"),
            "{e}"
        );
        let e = parse_config(
            &CONFIG.replace("  # end of the noise block", "  extra:"),
            "k.yaml",
        )
        .unwrap_err();
        assert!(
            e.to_string()
                .starts_with("k.yaml:22: field `imunoise.extra`: nesting deeper"),
            "{e}"
        );
        let e = parse_config(
            &CONFIG.replace("\"./dataset/Leador-A15.txt\"", "\"./dataset"),
            "k.yaml",
        )
        .unwrap_err();
        assert!(
            e.to_string()
                .starts_with("k.yaml:2: field `imupath`: unterminated"),
            "{e}"
        );
    }

    #[test]
    fn real_kf_gins_gnss_file() {
        let Some(path) = shared_file("kf-gins/GNSS-RTK.txt") else {
            return;
        };
        let fixes = read_gnss(&path).unwrap();
        assert_eq!(fixes.len(), 3413);
        assert_eq!(fixes[0].time, GpsTime(456250.0));
        assert_eq!(fixes[3412].time, GpsTime(459662.0));
        assert!(fixes.windows(2).all(|w| w[1].time - w[0].time == 1.0));
        let mut sigma_n: Vec<f64> = fixes.iter().map(|f| f.sigma_ned[0]).collect();
        sigma_n.sort_by(f64::total_cmp);
        assert_eq!(sigma_n[sigma_n.len() / 2], 0.010);
        assert!((fixes[0].position.lat.to_degrees() - 30.4447858054).abs() < 1e-12);
    }

    #[test]
    fn real_kf_gins_config() {
        let Some(path) = shared_file("kf-gins/kf-gins.yaml") else {
            return;
        };
        let c = read_config(&path).unwrap();
        assert_eq!(c.imu_path, "./dataset/Leador-A15.txt");
        assert_eq!(c.gnss_path, "./dataset/GNSS-RTK.txt");
        assert_eq!(c.output_path.as_deref(), Some("./dataset"));
        assert_eq!(c.imu_data_columns, 7);
        assert_eq!(c.imu_data_rate_hz, 200.0);
        assert_eq!(c.start_time_s, GpsTime(456300.0));
        assert_eq!(c.end_time_s, None);
        assert_eq!(
            c.init_lat_lon_deg_height_m,
            [30.4447873701, 114.4718632047, 20.899]
        );
        assert_eq!(
            c.init_roll_pitch_yaw_deg,
            [0.85421502, -2.03480295, 185.70235133]
        );
        assert_eq!(c.init_att_std_roll_pitch_yaw_deg, [0.003, 0.003, 0.023]);
        assert_eq!(c.init_gyro_bias_std_deg_per_h, None);
        assert_eq!(c.imu_noise.arw_deg_per_sqrt_h, [0.003; 3]);
        assert_eq!(c.imu_noise.vrw_m_per_s_per_sqrt_h, [0.03; 3]);
        assert_eq!(c.imu_noise.gyro_bias_std_deg_per_h, [0.027; 3]);
        assert_eq!(c.imu_noise.accel_bias_std_mgal, [15.0; 3]);
        assert_eq!(c.imu_noise.gyro_scale_std_ppm, [300.0; 3]);
        assert_eq!(c.imu_noise.corr_time_h, 4.0);
        assert_eq!(c.antenna_lever_arm_in_body_m, [0.136, -0.301, -0.184]);
    }

    #[test]
    fn imu_and_gnss_writers_round_trip() {
        let dir = std::env::temp_dir().join(format!("orient-kfgins-write-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let incs: Vec<ImuIncrement> = (1..5)
            .map(|k| ImuIncrement {
                time: GpsTime(100.0 + k as f64 * 0.005),
                dt: 0.005,
                dtheta: nalgebra::Vector3::new(1e-5 * k as f64, -2e-6, 3e-7),
                dvel: nalgebra::Vector3::new(0.01, -0.02, -0.049),
            })
            .collect();
        write_imu(&dir.join("imu.txt"), &incs).unwrap();
        let back = read_imu(&dir.join("imu.txt")).unwrap();
        for (a, b) in incs.iter().zip(&back) {
            assert_eq!((a.time, a.dtheta, a.dvel), (b.time, b.dtheta, b.dvel));
        }
        let fixes = vec![
            GnssFix {
                time: GpsTime(100.0),
                position: Geodetic::from_degrees(30.5, 114.2, 21.0),
                sigma_ned: [0.02, 0.02, 0.03],
            },
            GnssFix {
                time: GpsTime(101.0),
                position: Geodetic::from_degrees(30.5001, 114.2, 21.5),
                sigma_ned: [0.02, 0.02, 0.03],
            },
        ];
        write_gnss(&dir.join("gnss.txt"), &fixes).unwrap();
        let back = read_gnss(&dir.join("gnss.txt")).unwrap();
        assert!((back[1].position.lat - fixes[1].position.lat).abs() < 1e-15);
        let mut bad = incs.clone();
        bad[2].dvel.y = f64::NAN;
        let err = write_imu(&dir.join("bad.txt"), &bad)
            .unwrap_err()
            .to_string();
        assert!(err.contains("row[2].dvel_y"), "{err}");
        assert!(!dir.join("bad.txt").exists(), "nothing half-written");
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Three IMU records at 200 Hz, each line `sow Δθ Δv` with distinct values.
    const IMU3: &str = "100.000 1e-5 2e-5 3e-5 0.001 0.002 -0.049\n\
        100.005 1e-5 2e-5 3e-5 0.001 0.002 -0.049\n\
        100.010 1e-5 2e-5 3e-5 0.001 0.002 -0.049\n";

    /// `text` with field `k` of line `line` (1-based) replaced by `token`.
    fn with_field(text: &str, line: usize, k: usize, token: &str) -> String {
        text.lines()
            .enumerate()
            .map(|(i, l)| {
                let mut f: Vec<&str> = l.split_whitespace().collect();
                if i + 1 == line {
                    f[k] = token;
                }
                f.join(" ") + "\n"
            })
            .collect()
    }

    /// `text` with line `line` (1-based) cut to its first `n` fields.
    fn truncated(text: &str, line: usize, n: usize) -> String {
        text.lines()
            .enumerate()
            .map(|(i, l)| {
                let f: Vec<&str> = l.split_whitespace().collect();
                let keep = if i + 1 == line { n } else { f.len() };
                f[..keep].join(" ") + "\n"
            })
            .collect()
    }

    #[test]
    fn imu_time_going_backwards_is_an_error() {
        let e = parse_imu(&with_field(IMU3, 3, 0, "100.004"), "imu.txt").unwrap_err();
        assert_eq!(
            e.to_string(),
            "imu.txt:3: field `time`: time 100.004 s does not increase (previous record: 100.005 s)"
        );
    }

    #[test]
    fn gnss_time_going_backwards_is_an_error() {
        let e = parse_gnss(&GNSS.replace("456251.000", "456249.5"), "g.txt").unwrap_err();
        assert_eq!(
            e.to_string(),
            "g.txt:2: field `time`: time 456249.5 s does not increase (previous record: 456250 s)"
        );
    }

    #[test]
    fn imu_duplicate_epoch_is_an_error() {
        let e = parse_imu(&with_field(IMU3, 2, 0, "100.000"), "imu.txt").unwrap_err();
        assert_eq!(
            e.to_string(),
            "imu.txt:2: field `time`: time 100 s does not increase (previous record: 100 s)"
        );
    }

    #[test]
    fn gnss_duplicate_epoch_is_an_error() {
        let e = parse_gnss(&GNSS.replace("456251.000", "456250"), "g.txt").unwrap_err();
        assert_eq!(
            e.to_string(),
            "g.txt:2: field `time`: time 456250 s does not increase (previous record: 456250 s)"
        );
    }

    #[test]
    fn imu_gaps_are_reported_and_bridged_by_one_long_interval() {
        // Sample indices at 200 Hz; intervals 1, 1, 3 (gap), 1, 2 (gap), 1, 1.4, 1.6 (gap), 0.3.
        let rate = 200.0;
        let index = [0.0, 1.0, 2.0, 5.0, 6.0, 8.0, 9.0, 10.4, 12.0, 12.3];
        let incs: Vec<ImuIncrement> = index
            .iter()
            .map(|&i| ImuIncrement::zero(GpsTime(1000.0 + i / rate)))
            .collect();
        let gaps = find_imu_gaps(&incs, rate);
        let summary: Vec<(usize, usize)> =
            gaps.iter().map(|g| (g.record, g.missing_samples)).collect();
        assert_eq!(summary, [(3, 2), (5, 1), (8, 1)]);
        assert_eq!((gaps[0].start, gaps[0].end), (incs[2].time, incs[3].time));
        assert!(find_imu_gaps(&incs, 0.0).is_empty());
        assert!(find_imu_gaps(&incs, f64::NAN).is_empty());
        assert!(find_imu_gaps(&incs[..1], rate).is_empty());

        // The reader accepts the gap; the increment after it carries the whole interval.
        let text = with_field(IMU3, 3, 0, "100.020");
        let imu = parse_imu(&text, "imu.txt").unwrap();
        assert!((imu[2].dt - 0.015).abs() < 1e-12);
        let gaps = find_imu_gaps(&imu, rate);
        assert_eq!(gaps.len(), 1);
        assert_eq!((gaps[0].record, gaps[0].missing_samples), (2, 2));
    }

    #[test]
    fn gnss_sigma_not_positive_is_an_error() {
        for (k, field) in ["sigma_n_m", "sigma_e_m", "sigma_d_m"]
            .into_iter()
            .enumerate()
        {
            for token in ["0", "-0.01", "-0"] {
                let text = with_field(GNSS, 2, 4 + k, token);
                let e = parse_gnss(&text, "g.txt").unwrap_err();
                assert_eq!(
                    e.to_string(),
                    format!("g.txt:2: field `{field}`: must be > 0, found `{token}`")
                );
            }
        }
    }

    #[test]
    fn non_finite_numbers_are_errors_in_every_column() {
        for token in ["NaN", "nan", "inf", "-inf", "infinity"] {
            for (k, field) in IMU_COLUMNS.iter().enumerate() {
                let e = parse_imu(&with_field(IMU3, 2, k, token), "imu.txt").unwrap_err();
                assert_eq!(
                    e.to_string(),
                    format!("imu.txt:2: field `{field}`: not a finite number: `{token}`")
                );
            }
            for (k, field) in GNSS_COLUMNS.iter().enumerate() {
                let e = parse_gnss(&with_field(GNSS, 2, k, token), "g.txt").unwrap_err();
                assert_eq!(
                    e.to_string(),
                    format!("g.txt:2: field `{field}`: not a finite number: `{token}`")
                );
            }
            let nav = "0 456300 30.44 114.47 20.9 0 0 0 0.8 -2.0 185.7\n";
            for (k, field) in NAV_COLUMNS.iter().enumerate() {
                let e = parse_nav(&with_field(nav, 1, k, token), "t.nav").unwrap_err();
                assert_eq!(
                    e.to_string(),
                    format!("t.nav:1: field `{field}`: not a finite number: `{token}`")
                );
            }
            for (from, to, expected) in [
                (
                    "imudatarate: 200",
                    "imudatarate: T",
                    "k.yaml:4: field `imudatarate`",
                ),
                (
                    "initpos: [ 30.4447873701",
                    "initpos: [ T",
                    "k.yaml:7: field `initpos[0]`",
                ),
                (
                    "  corrtime: 4.0",
                    "  corrtime: T",
                    "k.yaml:21: field `imunoise.corrtime`",
                ),
            ] {
                let text = CONFIG.replacen(from, &to.replace('T', token), 1);
                let e = parse_config(&text, "k.yaml").unwrap_err();
                assert_eq!(
                    e.to_string(),
                    format!("{expected}: not a finite number: `{token}`")
                );
            }
        }
    }

    #[test]
    fn too_few_columns_name_the_missing_field() {
        for (n, field) in IMU_COLUMNS.iter().enumerate().skip(1) {
            let e = parse_imu(&truncated(IMU3, 2, n), "imu.txt").unwrap_err();
            assert_eq!(
                e.to_string(),
                format!("imu.txt:2: field `{field}`: missing: the record has {n} of 7 columns")
            );
        }
        for (n, field) in GNSS_COLUMNS.iter().enumerate().skip(1) {
            let e = parse_gnss(&truncated(GNSS, 2, n), "g.txt").unwrap_err();
            assert_eq!(
                e.to_string(),
                format!("g.txt:2: field `{field}`: missing: the record has {n} of 7 columns")
            );
        }
        let nav = "0 456300 30.44 114.47 20.9 0 0 0 0.8 -2.0 185.7\n";
        for (n, field) in NAV_COLUMNS.iter().enumerate().skip(1) {
            let e = parse_nav(&truncated(nav, 1, n), "t.nav").unwrap_err();
            assert_eq!(
                e.to_string(),
                format!("t.nav:1: field `{field}`: missing: the record has {n} of 11 columns")
            );
        }
    }

    #[test]
    fn config_key_of_wrong_type_or_unit_names_file_line_and_key() {
        let cases: &[(&str, &str, &str)] = &[
            (
                "imudatarate: 200",
                "imudatarate: fast",
                "k.yaml:4: field `imudatarate`: expected a number, found `fast`",
            ),
            (
                "imudatarate: 200",
                "imudatarate: [200]",
                "k.yaml:4: field `imudatarate`: expected a single value",
            ),
            (
                "imudatarate: 200",
                "imudatarate: 0",
                "k.yaml:4: field `imudatarate`: must be > 0, found 0",
            ),
            (
                "imudatarate: 200",
                "imudatarate: -200",
                "k.yaml:4: field `imudatarate`: must be > 0, found -200",
            ),
            (
                "imudatarate: 200",
                "imudatalen: 6\nimudatarate: 200",
                "k.yaml:4: field `imudatalen`: an IMU record has at least 7 columns",
            ),
            (
                "imudatarate: 200",
                "imudatalen: 7.5\nimudatarate: 200",
                "k.yaml:4: field `imudatalen`: expected a non-negative integer, found `7.5`",
            ),
            (
                "starttime: 456300",
                "starttime: \"abc\"",
                "k.yaml:5: field `starttime`: expected a number, found `abc`",
            ),
            (
                "endtime: -1",
                "endtime: 456000",
                "k.yaml:6: field `endtime`: must be -1 (to the end of the IMU file) or > starttime",
            ),
            (
                "endtime: -1",
                "endtime: -2",
                "k.yaml:6: field `endtime`: must be -1",
            ),
            (
                "initpos: [ 30.4447873701, 114.4718632047, 20.899 ]",
                "initpos: [1, 2]",
                "k.yaml:7: field `initpos`: expected 3 values, found 2",
            ),
            (
                "initpos: [ 30.4447873701, 114.4718632047, 20.899 ]",
                "initpos: [1, 2, 3, 4]",
                "k.yaml:7: field `initpos`: expected 3 values, found 4",
            ),
            (
                "initpos: [ 30.4447873701",
                "initpos: [ 91",
                "k.yaml:7: field `initpos[0]`: latitude is outside",
            ),
            (
                "initpos: [ 30.4447873701",
                "initpos: [ 30deg",
                "k.yaml:7: field `initpos[0]`: expected a number, found `30deg`",
            ),
            (
                "initposstd: [ 0.005",
                "initposstd: [ -0.005",
                "k.yaml:10: field `initposstd[0]`: a standard deviation must be >= 0, found -0.005",
            ),
            (
                "initattstd: [ 0.003, 0.003, 0.023 ]",
                "initattstd: 0.003",
                "k.yaml:12: field `initattstd`: expected a list `[a, b, c]`",
            ),
            (
                "initbgstd: [ 1, 1, 1 ]",
                "initbgstd: 1",
                "k.yaml:13: field `initbgstd`: expected a list `[a, b, c]`",
            ),
            (
                "initbgstd: [ 1, 1, 1 ]",
                "initbgstd: [ 1, -1, 1 ]",
                "k.yaml:13: field `initbgstd[1]`: a standard deviation must be >= 0",
            ),
            (
                "imupath: \"./dataset/Leador-A15.txt\"",
                "imupath: [a, b]",
                "k.yaml:2: field `imupath`: expected a single value",
            ),
            (
                "  gbstd: [0.027, 0.027, 0.027]",
                "  gbstd: [0.027, -0.027, 0.027]",
                "k.yaml:17: field `imunoise.gbstd[1]`: a standard deviation must be >= 0",
            ),
            (
                "  abstd: [15.0, 15.0, 15.0]",
                "  abstd: 15.0",
                "k.yaml:18: field `imunoise.abstd`: expected a list `[a, b, c]`",
            ),
            (
                "  corrtime: 4.0",
                "  corrtime: 0",
                "k.yaml:21: field `imunoise.corrtime`: must be > 0, found 0",
            ),
            (
                "  corrtime: 4.0",
                "  corrtime: [4, 4, 4]",
                "k.yaml:21: field `imunoise.corrtime`: expected a single value",
            ),
            (
                "antlever:  [ 0.136, -0.301, -0.184 ]",
                "antlever: 0.136",
                "k.yaml:23: field `antlever`: expected a list `[a, b, c]`",
            ),
        ];
        for (from, to, expected) in cases {
            assert!(CONFIG.contains(from), "{from}");
            let e = parse_config(&CONFIG.replacen(from, to, 1), "k.yaml").unwrap_err();
            assert!(matches!(e, IoError::Parse { .. }), "{e:?}");
            assert!(
                e.to_string().starts_with(expected),
                "{e}\n  expected: {expected}"
            );
        }
    }

    #[test]
    fn writers_never_write_non_finite_numbers() {
        let dir = temp_files("kfgins-non-finite", &[]);
        let inc = |t: f64| ImuIncrement {
            time: GpsTime(t),
            dt: 0.005,
            dtheta: Vector3::new(1e-5, 0.0, 0.0),
            dvel: Vector3::new(0.0, 0.0, -0.049),
        };
        let mut incs = vec![inc(1.0), inc(1.005)];
        incs[1].dtheta.z = f64::INFINITY;
        let e = write_imu(&dir.join("imu.txt"), &incs).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("field `row[1].dtheta_z`: not a finite number: inf"),
            "{e}"
        );

        let mut fix = GnssFix {
            time: GpsTime(1.0),
            position: Geodetic::from_degrees(30.0, 114.0, 20.0),
            sigma_ned: [0.01; 3],
        };
        fix.position.height = f64::NAN;
        let e = write_gnss(&dir.join("gnss.txt"), &[fix]).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("field `row[0].height`: not a finite number: NaN"),
            "{e}"
        );

        let mut state = NavState {
            time: GpsTime(1.0),
            position: Geodetic::from_degrees(30.0, 114.0, 20.0),
            vel_in_ned: Vector3::zeros(),
            rot_nav_from_body: UnitQuaternion::identity(),
        };
        state.time = GpsTime(f64::NEG_INFINITY);
        let e = write_nav(&dir.join("out.nav"), 0, &[state]).unwrap_err();
        assert!(
            e.to_string()
                .ends_with("field `state[0].time`: not a finite number: -inf"),
            "{e}"
        );

        let mut c = parse_config(CONFIG, "k.yaml").unwrap();
        c.imu_noise.arw_deg_per_sqrt_h[1] = f64::NAN;
        let e = write_config(&dir.join("k.yaml"), &c).unwrap_err();
        assert!(matches!(e, IoError::Invalid { .. }), "{e:?}");
        assert!(
            e.to_string()
                .contains("field `imunoise.arw[1]`: not a finite number"),
            "{e}"
        );

        for f in ["imu.txt", "gnss.txt", "out.nav", "k.yaml"] {
            assert!(!dir.join(f).exists(), "{f} was written");
        }
        assert_eq!(
            std::fs::read_dir(&dir).unwrap().count(),
            0,
            "no temporary files left"
        );
    }

    fn assert_config_round_trips(c: &KfGinsConfig, dir: &Path) {
        let path = dir.join("written.yaml");
        write_config(&path, c).unwrap();
        let back = read_config(&path).unwrap();
        assert_eq!(&back, c);
    }

    #[test]
    fn config_round_trips_through_write_config() {
        let dir = temp_files("kfgins-config-write", &[]);
        // The inline sample (optional `initbgstd` kept).
        let c = parse_config(CONFIG, "k.yaml").unwrap();
        assert_config_round_trips(&c, &dir);
        // Every optional key set, awkward numbers and paths.
        let mut c = c;
        c.output_path = Some("out dir/# not a comment".to_owned());
        c.imu_path = "C:\\data\\imu \"A15\".txt".to_owned();
        c.gnss_path = String::new();
        c.imu_data_columns = 8;
        c.imu_data_rate_hz = 0.1 + 0.2;
        c.end_time_s = Some(GpsTime(459_000.123_456_789));
        c.init_lat_lon_deg_height_m = [-89.999_999_999_999_99, -179.5, -0.0];
        c.init_accel_bias_mgal = [1e-300, -1e300, 5e-324];
        c.init_accel_bias_std_mgal = Some([50.0, 0.0, 1e16]);
        c.init_gyro_scale_std_ppm = Some([300.0; 3]);
        c.init_accel_scale_std_ppm = Some([1.0 / 3.0; 3]);
        c.imu_noise.corr_time_h = 2.0f64.sqrt();
        assert_config_round_trips(&c, &dir);
        let text = std::fs::read_to_string(dir.join("written.yaml")).unwrap();
        assert!(
            text.contains("imupath: 'C:\\data\\imu \"A15\".txt'"),
            "{text}"
        );
        assert!(text.contains("endtime: 459000.123456789\n"), "{text}");
        // The shared KF-GINS sample.
        if let Some(path) = shared_file("kf-gins/kf-gins.yaml") {
            let c = read_config(&path).unwrap();
            assert_config_round_trips(&c, &dir);
            let text = std::fs::read_to_string(dir.join("written.yaml")).unwrap();
            assert!(text.contains("endtime: -1\n"), "{text}");
            assert!(!text.contains("initbgstd"), "{text}");
        }
    }

    #[test]
    fn write_config_refuses_what_would_not_read_back() {
        let dir = temp_files("kfgins-config-refuse", &[]);
        let good = parse_config(CONFIG, "k.yaml").unwrap();
        type Edit = fn(&mut KfGinsConfig);
        let cases: [(Edit, &str); 7] = [
            (|c| c.imu_path = "a\nb".to_owned(), "imupath"),
            (
                |c| c.output_path = Some("both \" and '".to_owned()),
                "outputpath",
            ),
            (|c| c.end_time_s = Some(GpsTime(-1.0)), "endtime"),
            (|c| c.end_time_s = Some(c.start_time_s), "endtime"),
            (|c| c.init_pos_std_ned_m[2] = -1.0, "initposstd[2]"),
            (|c| c.imu_data_columns = 3, "imudatalen"),
            (|c| c.imu_data_rate_hz = 0.0, "imudatarate"),
        ];
        for (edit, field) in cases {
            let mut c = good.clone();
            edit(&mut c);
            let path = dir.join("k.yaml");
            match write_config(&path, &c).unwrap_err() {
                IoError::Invalid { file, field: f, .. } => {
                    assert_eq!((file, f.as_str()), (path.display().to_string(), field));
                }
                other => panic!("expected Invalid, got {other:?}"),
            }
            assert!(!path.exists());
        }
    }
}
