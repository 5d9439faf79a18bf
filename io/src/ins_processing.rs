//! The file side of a GNSS/INS processing run (`orient ins`): a KF-GINS configuration and its
//! IMU and GNSS text files → the filter's input ([`read_input`]); the processed solution
//! ([`orient_ins::processing::process`]) → `navresult.nav` (KF-GINS navigation result),
//! `sbet.out` and `smrmsg.out` ([`write_solution`]); and the run's summary as text or as a
//! JSON-serialisable record ([`InsSummary`]), in display units (deg/h, mGal, ppm, arcseconds).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use orient_ins::error_state::StateSelection;
use orient_ins::integration::{InitialState, IntegrationOptions, Measurement, MeasurementKind};
use orient_ins::motion_alignment::{align_in_motion, Aligned, MotionAlignment};
use orient_ins::processing::{
    body_kinematics, sensor_estimates, update_stats, Processed, SensorBlock,
};
use orient_ins::progress::{ignore_progress, ProgressFn, StepCounter};
use orient_ins::sensors::GnssFix;
use orient_ins::smoother::SolutionEpoch;
use orient_ins::withheld::horizontal_rms_max;
use orient_ins::{GpsTime, ImuIncrement, NavState, ARCSEC};
use serde::Serialize;

use crate::kfgins::{
    find_imu_gaps, read_config, read_gnss_with_velocity, read_imu, write_nav, ImuGap,
};
use crate::kfgins_filter::filter_setup;
use crate::sbet::{write_sbet, write_smrmsg, SbetRecord, SmrmsgRecord};
use crate::IoError;

/// The files of a run: the configuration and what overrides its paths.
#[derive(Debug, Clone, PartialEq)]
pub struct InsPaths {
    /// The KF-GINS configuration (`.yaml`); its relative paths are resolved against its folder.
    pub config: PathBuf,
    /// IMU file instead of the configuration's `imupath`.
    pub imu: Option<PathBuf>,
    /// GNSS file instead of the configuration's `gnsspath`.
    pub gnss: Option<PathBuf>,
    /// Output folder instead of the configuration's `outputpath`.
    pub out: Option<PathBuf>,
}

/// What [`read_input`] read: the filter's settings and initial state from the configuration,
/// the IMU increments of the processing window, the GNSS fixes as position measurements.
#[derive(Debug, Clone)]
pub struct InsInput {
    pub imu_path: PathBuf,
    pub gnss_path: PathBuf,
    /// The output folder (not created yet).
    pub out: PathBuf,
    /// The increments in `[starttime, endtime]` of the configuration.
    pub imu: Vec<ImuIncrement>,
    /// The gaps of `imu` at the configuration's `imudatarate`.
    pub gaps: Vec<ImuGap>,
    /// Fixes in the GNSS file.
    pub gnss_in_file: usize,
    pub measurements: Vec<Measurement>,
    /// The filter settings of the configuration (AIMS state selection).
    pub integration: IntegrationOptions,
    /// The initial state at the first increment of `imu`.
    pub initial: InitialState,
    /// The in-motion alignment that replaced the configuration's initial state and cut `imu`
    /// to its epoch ([`align_input_in_motion`]), if any.
    pub alignment: Option<Aligned>,
    /// Wall-clock time of reading (s).
    pub read_seconds: f64,
}

/// A path of the configuration, relative ones resolved against the configuration's folder.
fn resolve(config: &Path, path: &str) -> PathBuf {
    let p = Path::new(path);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        config.parent().unwrap_or(Path::new(".")).join(p)
    }
}

/// Reads the configuration, the IMU file (cut to the configuration's time window, at least two
/// increments) and the GNSS file of a run. Errors name the file, line and field.
pub fn read_input(paths: &InsPaths) -> Result<InsInput, IoError> {
    read_input_with_progress(paths, &mut ignore_progress)
}

/// [`read_input`], reporting the task `"reading"` to `progress`: 0 to 3 files (configuration,
/// IMU, GNSS) read.
pub fn read_input_with_progress(
    paths: &InsPaths,
    progress: &mut ProgressFn<'_>,
) -> Result<InsInput, IoError> {
    let mut report = StepCounter::new("reading", 3, "files", progress);
    let clock = Instant::now();
    report.step();
    let config = read_config(&paths.config)?;
    report.step();
    let imu_path = paths
        .imu
        .clone()
        .unwrap_or_else(|| resolve(&paths.config, &config.imu_path));
    let gnss_path = paths
        .gnss
        .clone()
        .unwrap_or_else(|| resolve(&paths.config, &config.gnss_path));
    let out = match (&paths.out, &config.output_path) {
        (Some(o), _) => o.clone(),
        (None, Some(o)) => resolve(&paths.config, o),
        (None, None) => {
            return Err(IoError::Invalid {
                file: paths.config.display().to_string(),
                field: "outputpath".into(),
                message: "no `outputpath` in the configuration and no output folder (--out) \
                          given"
                    .into(),
            })
        }
    };
    let all_imu = read_imu(&imu_path)?;
    report.step();
    let (gnss, velocities) = read_gnss_with_velocity(&gnss_path)?;
    report.step();

    // The processing window.
    let start = config.start_time_s;
    let end = config.end_time_s.unwrap_or(GpsTime(f64::INFINITY));
    let window_error = |message: String| IoError::Invalid {
        file: imu_path.display().to_string(),
        field: "time".into(),
        message,
    };
    let Some(first) = all_imu.iter().position(|r| r.time >= start - 1e-9) else {
        return Err(window_error(format!(
            "no IMU record at or after starttime {start} s (the file ends at {:.3} s)",
            all_imu.last().map_or(GpsTime(f64::NAN), |r| r.time)
        )));
    };
    let last = all_imu
        .iter()
        .rposition(|r| r.time <= end + 1e-9)
        .unwrap_or(0);
    if last < first + 1 {
        return Err(window_error(format!(
            "fewer than two IMU records in [{start}, {end}] s"
        )));
    }
    let imu = all_imu[first..=last].to_vec();
    let gaps = find_imu_gaps(&imu, config.imu_data_rate_hz);
    // Positions and (13-column files) velocities, in time order; at one epoch the position
    // first.
    let mut measurements: Vec<Measurement> = gnss
        .iter()
        .map(|f| Measurement::Position(*f))
        .chain(velocities.iter().map(|v| Measurement::Velocity(*v)))
        .collect();
    measurements.sort_by(|a, b| a.time().seconds().total_cmp(&b.time().seconds()));
    let (integration, initial) = filter_setup(&config, imu[0].time);
    Ok(InsInput {
        imu_path,
        gnss_path,
        out,
        imu,
        gaps,
        gnss_in_file: gnss.len(),
        measurements,
        integration,
        initial,
        alignment: None,
        read_seconds: clock.elapsed().as_secs_f64(),
    })
}

impl InsInput {
    /// The GNSS position fixes among the measurements, in time order.
    pub fn fixes(&self) -> Vec<GnssFix> {
        self.measurements
            .iter()
            .filter_map(|m| match m {
                Measurement::Position(f) => Some(*f),
                _ => None,
            })
            .collect()
    }
}

/// Replaces the configuration's initial state (its attitude above all) by the in-motion
/// alignment ([`orient_ins::motion_alignment`]) from the GNSS fixes and the IMU, and starts the
/// run at its epoch (the increments before it are dropped). The error names the IMU file.
pub fn align_input_in_motion(input: &mut InsInput, opts: &MotionAlignment) -> Result<(), IoError> {
    let fixes = input.fixes();
    let aligned = align_in_motion(
        &input.integration.ellipsoid,
        &input.imu,
        &fixes,
        &input.integration.lever_arm_in_body,
        input.initial.sensors,
        opts,
    )
    .map_err(|e| IoError::Invalid {
        file: input.imu_path.display().to_string(),
        field: "in-motion alignment".into(),
        message: e.to_string(),
    })?;
    input.imu.drain(..aligned.start_index);
    input.initial = aligned.initial;
    input.alignment = Some(aligned);
    Ok(())
}

/// The files [`write_solution`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct InsFiles {
    pub nav: PathBuf,
    pub sbet: PathBuf,
    pub smrmsg: PathBuf,
    /// Wall-clock time of writing (s).
    pub write_seconds: f64,
}

/// Creates the output folder and writes `navresult.nav` (with GPS week `week` in its first
/// column), `sbet.out` and `smrmsg.out` of the processed epochs.
pub fn write_solution(
    input: &InsInput,
    processed: &Processed,
    week: u32,
) -> Result<InsFiles, IoError> {
    write_solution_with_progress(input, processed, week, &mut ignore_progress)
}

/// [`write_solution`], reporting the task `"writing"` to `progress`: 0 to 3 files written.
pub fn write_solution_with_progress(
    input: &InsInput,
    processed: &Processed,
    week: u32,
    progress: &mut ProgressFn<'_>,
) -> Result<InsFiles, IoError> {
    let mut report = StepCounter::new("writing", 3, "files", progress);
    report.step();
    let clock = Instant::now();
    let out = &input.out;
    std::fs::create_dir_all(out).map_err(|source| IoError::Write {
        path: out.clone(),
        source,
    })?;
    let nav = out.join("navresult.nav");
    let states: Vec<NavState> = processed.epochs.iter().map(|e| e.state).collect();
    write_nav(&nav, week, &states)?;
    report.step();
    let (sbet_records, smrmsg_records) = sbet_records(&processed.epochs, &input.imu, processed);
    let sbet = out.join("sbet.out");
    let smrmsg = out.join("smrmsg.out");
    write_sbet(&sbet, &sbet_records)?;
    report.step();
    write_smrmsg(&smrmsg, &smrmsg_records)?;
    report.step();
    Ok(InsFiles {
        nav,
        sbet,
        smrmsg,
        write_seconds: clock.elapsed().as_secs_f64(),
    })
}

/// SBET and SMRMSG records of the solution. Velocities are written in the SBET wander frame
/// with wander angle 0 (north, west, up; [`SbetRecord::vel_in_wander_from_ned`]); the body accelerations and rates are those of
/// [`orient_ins::processing::body_kinematics`]; attitude σ in arc-minutes.
pub fn sbet_records(
    epochs: &[SolutionEpoch],
    imu: &[ImuIncrement],
    processed: &Processed,
) -> (Vec<SbetRecord>, Vec<SmrmsgRecord>) {
    let kinematics = body_kinematics(epochs, imu, &processed.pass);
    epochs
        .iter()
        .zip(&kinematics)
        .map(|(ep, k)| {
            let s = &ep.state;
            let r = s.rot_nav_from_body.to_rotation_matrix();
            let (roll, pitch, heading) =
                orient_ins::roll_pitch_heading_from_rot_nav_from_body(r.matrix());
            let (accel, rate) = (k.accel_in_body, k.rate_in_body);
            let sbet = SbetRecord {
                time: s.time,
                lat: s.position.lat,
                lon: s.position.lon,
                alt: s.position.height,
                vel_in_wander: SbetRecord::vel_in_wander_from_ned(s.vel_in_ned.into(), 0.0),
                roll,
                pitch,
                heading,
                wander: 0.0,
                accel_in_body: [accel.x, accel.y, accel.z],
                rate_in_body: [rate.x, rate.y, rate.z],
            };
            let att = ep.sigma_roll_pitch_heading();
            let smrmsg = SmrmsgRecord {
                time: s.time,
                sigma_pos_ned_m: [ep.sigma[0], ep.sigma[1], ep.sigma[2]],
                sigma_vel_ned_m_per_s: [ep.sigma[3], ep.sigma[4], ep.sigma[5]],
                sigma_roll_pitch_heading_arcmin: att.map(|a| a * ARCSEC / 60.0),
            };
            (sbet, smrmsg)
        })
        .unzip()
}

/// The name `orient ins --states` gives a selection (`aims`, `kf-gins`, `full`; `custom` for
/// any other).
pub fn selection_name(selection: &StateSelection) -> &'static str {
    match *selection {
        StateSelection::AIMS => "aims",
        StateSelection::KF_GINS => "kf-gins",
        StateSelection::FULL => "full",
        _ => "custom",
    }
}

/// The unit a sensor block is reported in and its factor from SI.
pub(crate) fn display_unit(block: SensorBlock) -> (&'static str, f64) {
    match block {
        SensorBlock::GyroBias => ("deg/h", 180.0 / std::f64::consts::PI * 3600.0),
        SensorBlock::AccelBias | SensorBlock::GravityDisturbance => ("mGal", 1e5),
        SensorBlock::GyroScale | SensorBlock::AccelScale => ("ppm", 1e6),
        SensorBlock::LeverArm => ("m", 1.0),
    }
}

/// The summary of one run: what was read, processed and written.
pub struct InsSummary<'a> {
    pub input: &'a InsInput,
    pub processed: &'a Processed,
    pub files: &'a InsFiles,
    /// The selection the run used (its name is printed).
    pub selection: StateSelection,
    pub zupt: bool,
    pub nhc: bool,
    pub output_interval_s: f64,
    /// The imposed GNSS outages (s from the first IMU epoch).
    pub gnss_outages: &'a [(f64, f64)],
}

/// One sensor block of the JSON summary.
#[derive(Debug, Clone, Serialize)]
pub struct SensorJson {
    pub unit: &'static str,
    pub value: [f64; 3],
    pub sigma: [f64; 3],
}

/// One IMU gap of the JSON summary.
#[derive(Debug, Clone, Serialize)]
pub struct GapJson {
    pub record: usize,
    #[serde(rename = "start_s")]
    pub start: GpsTime,
    #[serde(rename = "end_s")]
    pub end: GpsTime,
    pub missing_samples: usize,
    pub repair: &'static str,
}

/// σ at the last written epoch in the JSON summary.
#[derive(Debug, Clone, Serialize)]
pub struct LastEpochJson {
    #[serde(rename = "time_s")]
    pub time: GpsTime,
    pub sigma_pos_ned_m: [f64; 3],
    pub sigma_vel_ned_m_per_s: [f64; 3],
    pub sigma_roll_pitch_heading_arcsec: [f64; 3],
}

/// The gate settings in the JSON summary.
#[derive(Debug, Clone, Serialize)]
pub struct GateJson {
    pub probability: f64,
    pub max_refusals: usize,
    pub max_refused_s: f64,
    pub reaction: &'static str,
}

/// One re-acquisition in the JSON summary.
#[derive(Debug, Clone, Serialize)]
pub struct ReacquisitionJson {
    #[serde(rename = "time_s")]
    pub time: GpsTime,
    pub kind: &'static str,
    pub refused: usize,
    pub refused_s: f64,
    pub nis: f64,
}

/// The imposed GNSS outages and the solution's antenna errors at the withheld fixes in the
/// JSON summary (`--gnss-outage`).
#[derive(Debug, Clone, Serialize)]
pub struct WithheldJson {
    /// `[start, end)` s from the first IMU epoch.
    pub outages_s: Vec<[f64; 2]>,
    pub fixes: usize,
    /// Horizontal RMS and largest horizontal error of the forward solution (m).
    pub forward_horizontal_rms_m: Option<f64>,
    pub forward_horizontal_max_m: Option<f64>,
    /// The same of the smoothed solution (with `--smooth`).
    pub smoothed_horizontal_rms_m: Option<f64>,
    pub smoothed_horizontal_max_m: Option<f64>,
}

/// The in-motion alignment in the JSON summary.
#[derive(Debug, Clone, Serialize)]
pub struct AlignmentJson {
    #[serde(rename = "time_s")]
    pub time: GpsTime,
    pub speed_m_per_s: f64,
    pub roll_pitch_heading_deg: [f64; 3],
    pub sigma_roll_pitch_heading_deg: [f64; 3],
}

/// The name of a measurement kind in summaries.
fn kind_name(kind: MeasurementKind) -> &'static str {
    match kind {
        MeasurementKind::Position => "position",
        MeasurementKind::Velocity => "velocity",
        MeasurementKind::ZeroVelocity => "zero velocity",
        MeasurementKind::NonHolonomic => "non-holonomic",
    }
}

/// Wall-clock times of the JSON summary (s).
#[derive(Debug, Clone, Serialize)]
pub struct SecondsJson {
    pub reading: f64,
    pub forward: f64,
    pub smoother: f64,
    pub writing: f64,
}

/// The JSON summary of `orient ins --json` (serialise it with `serde_json`).
#[derive(Debug, Clone, Serialize)]
pub struct InsSummaryJson {
    /// [`crate::JSON_SCHEMA_VERSION`].
    pub schema_version: u32,
    pub imu_file: String,
    pub gnss_file: String,
    pub imu_increments: usize,
    #[serde(rename = "start_time_s")]
    pub start_time: GpsTime,
    #[serde(rename = "end_time_s")]
    pub end_time: GpsTime,
    pub duration_s: f64,
    pub states: &'static str,
    pub state_dimension: usize,
    /// The blocks of the error state (`position`, `velocity`, …, in state order).
    pub state_blocks: Vec<&'static str>,
    pub state_names: Vec<String>,
    pub imu_gaps: Vec<GapJson>,
    pub gnss_fixes: usize,
    pub gnss_outside_imu: usize,
    pub gnss_accepted: usize,
    pub gnss_refused: usize,
    pub gnss_innovation_rms_ned_m: [f64; 3],
    pub gnss_mean_nis: f64,
    pub gnss_over_gate: usize,
    /// Mean NIS of the fixes within the gate (`null` without any).
    pub gnss_mean_nis_within_gate: Option<f64>,
    /// GNSS velocity updates (13-column GNSS files): accepted, refused, innovation RMS N, E, D.
    pub gnss_velocity_accepted: usize,
    pub gnss_velocity_refused: usize,
    pub gnss_velocity_innovation_rms_ned_m_per_s: [f64; 3],
    pub gate: GateJson,
    pub reacquisitions: Vec<ReacquisitionJson>,
    /// Automatic zero-velocity updates: on, accepted, refused, velocity RMS at them (m/s).
    pub zupt: bool,
    pub zupt_accepted: usize,
    pub zupt_refused: usize,
    pub zupt_velocity_rms_ned_m_per_s: [f64; 3],
    /// Non-holonomic constraints: on, accepted, refused, body velocity RMS (x 0, y, z; m/s),
    /// mean NIS (2 if consistent; `null` without any).
    pub nhc: bool,
    pub nhc_accepted: usize,
    pub nhc_refused: usize,
    pub nhc_velocity_rms_body_m_per_s: [f64; 3],
    pub nhc_mean_nis: Option<f64>,
    pub sensors: std::collections::BTreeMap<String, SensorJson>,
    pub last_epoch: Option<LastEpochJson>,
    /// Imposed GNSS outages (`None` without `--gnss-outage`).
    pub withheld: Option<WithheldJson>,
    /// The in-motion alignment (`None` without `--align-in-motion`).
    pub alignment: Option<AlignmentJson>,
    pub smoothed: bool,
    pub epochs_written: usize,
    /// The output interval (s; 0: every IMU epoch).
    pub output_interval_s: f64,
    pub files: Vec<String>,
    pub seconds: SecondsJson,
}

impl InsSummary<'_> {
    /// The sensor blocks in display units: name, unit, value, σ.
    fn sensor_blocks(&self) -> Vec<(&'static str, &'static str, [[f64; 3]; 2])> {
        sensor_estimates(&self.processed.pass)
            .into_iter()
            .map(|e| {
                let (unit, scale) = display_unit(e.block);
                let (v, s) = (e.value, e.sigma);
                (
                    e.block.name(),
                    unit,
                    [
                        [v.x * scale, v.y * scale, v.z * scale],
                        [s.x * scale, s.y * scale, s.z * scale],
                    ],
                )
            })
            .collect()
    }

    fn state_blocks(&self) -> Vec<&'static str> {
        let l = &self.processed.pass.layout;
        let mut blocks = vec![
            "position",
            "velocity",
            "attitude",
            "gyro_bias",
            "accel_bias",
        ];
        for (on, name) in [
            (l.accel_scale, "accel_scale"),
            (l.gyro_scale, "gyro_scale"),
            (l.gravity, "gravity"),
            (l.lever_arm, "lever_arm"),
        ] {
            if on.is_some() {
                blocks.push(name);
            }
        }
        blocks
    }

    fn first_time(&self) -> GpsTime {
        self.input.imu.first().map_or(GpsTime(f64::NAN), |r| r.time)
    }

    fn last_time(&self) -> GpsTime {
        self.input.imu.last().map_or(GpsTime(f64::NAN), |r| r.time)
    }

    fn duration(&self) -> f64 {
        self.last_time() - self.first_time()
    }

    fn file_names(&self) -> [String; 3] {
        [&self.files.nav, &self.files.sbet, &self.files.smrmsg].map(|p| p.display().to_string())
    }

    fn withheld(&self) -> Option<WithheldJson> {
        if self.gnss_outages.is_empty() {
            return None;
        }
        let p = self.processed;
        let forward = horizontal_rms_max(&p.withheld_forward);
        let smoothed = p.withheld_smoothed.as_deref().and_then(horizontal_rms_max);
        Some(WithheldJson {
            outages_s: self.gnss_outages.iter().map(|&(a, b)| [a, b]).collect(),
            fixes: p.withheld.len(),
            forward_horizontal_rms_m: forward.map(|f| f.0),
            forward_horizontal_max_m: forward.map(|f| f.1),
            smoothed_horizontal_rms_m: smoothed.map(|s| s.0),
            smoothed_horizontal_max_m: smoothed.map(|s| s.1),
        })
    }

    /// The JSON summary.
    pub fn json(&self) -> InsSummaryJson {
        let (input, pass) = (self.input, &self.processed.pass);
        let gnss = update_stats(pass, MeasurementKind::Position);
        let zupt = update_stats(pass, MeasurementKind::ZeroVelocity);
        let nhc = update_stats(pass, MeasurementKind::NonHolonomic);
        let velocity = update_stats(pass, MeasurementKind::Velocity);
        let sensors = self
            .sensor_blocks()
            .into_iter()
            .map(|(name, unit, [value, sigma])| {
                (name.to_string(), SensorJson { unit, value, sigma })
            })
            .collect();
        let last_epoch = self.processed.epochs.last().map(|l| LastEpochJson {
            time: l.state.time,
            sigma_pos_ned_m: [l.sigma[0], l.sigma[1], l.sigma[2]],
            sigma_vel_ned_m_per_s: [l.sigma[3], l.sigma[4], l.sigma[5]],
            sigma_roll_pitch_heading_arcsec: l.sigma_roll_pitch_heading().map(|x| x * ARCSEC),
        });
        InsSummaryJson {
            schema_version: crate::JSON_SCHEMA_VERSION,
            imu_file: input.imu_path.display().to_string(),
            gnss_file: input.gnss_path.display().to_string(),
            imu_increments: input.imu.len(),
            start_time: self.first_time(),
            end_time: self.last_time(),
            duration_s: self.duration(),
            states: selection_name(&self.selection),
            state_dimension: pass.layout.dim,
            state_blocks: self.state_blocks(),
            state_names: pass.layout.names(),
            imu_gaps: input
                .gaps
                .iter()
                .map(|g| GapJson {
                    record: g.record,
                    start: g.start,
                    end: g.end,
                    missing_samples: g.missing_samples,
                    repair: "integrated as one long interval",
                })
                .collect(),
            gnss_fixes: input.gnss_in_file,
            gnss_outside_imu: pass.outside_imu,
            gnss_accepted: gnss.accepted,
            gnss_refused: gnss.refused,
            gnss_innovation_rms_ned_m: gnss.innovation_rms_ned,
            gnss_mean_nis: gnss.mean_nis,
            gnss_over_gate: gnss.over_gate,
            gnss_mean_nis_within_gate: Some(gnss.mean_nis_within_gate).filter(|v| v.is_finite()),
            gnss_velocity_accepted: velocity.accepted,
            gnss_velocity_refused: velocity.refused,
            gnss_velocity_innovation_rms_ned_m_per_s: velocity.innovation_rms_ned,
            gate: GateJson {
                probability: input.integration.gate.probability,
                max_refusals: input.integration.gate.max_refusals,
                max_refused_s: input.integration.gate.max_refused_s,
                reaction: input.integration.gate.reaction.name(),
            },
            reacquisitions: pass
                .reacquisitions
                .iter()
                .map(|r| ReacquisitionJson {
                    time: r.time,
                    kind: kind_name(r.kind),
                    refused: r.refused,
                    refused_s: r.refused_s,
                    nis: r.mahalanobis2,
                })
                .collect(),
            zupt: self.zupt,
            zupt_accepted: zupt.accepted,
            zupt_refused: zupt.refused,
            zupt_velocity_rms_ned_m_per_s: zupt.innovation_rms_ned,
            nhc: self.nhc,
            nhc_accepted: nhc.accepted,
            nhc_refused: nhc.refused,
            nhc_velocity_rms_body_m_per_s: nhc.innovation_rms_ned,
            nhc_mean_nis: Some(nhc.mean_nis).filter(|v| v.is_finite()),
            sensors,
            last_epoch,
            withheld: self.withheld(),
            alignment: input.alignment.map(|a| AlignmentJson {
                time: a.initial.state.time,
                speed_m_per_s: a.speed,
                roll_pitch_heading_deg: [a.roll, a.pitch, a.heading].map(f64::to_degrees),
                sigma_roll_pitch_heading_deg: [
                    a.initial.sigma_att_ned.x,
                    a.initial.sigma_att_ned.y,
                    a.initial.sigma_att_ned.z,
                ]
                .map(f64::to_degrees),
            }),
            smoothed: self.processed.smoothed,
            epochs_written: self.processed.epochs.len(),
            output_interval_s: self.output_interval_s,
            files: self.file_names().to_vec(),
            seconds: SecondsJson {
                reading: input.read_seconds,
                forward: self.processed.forward_seconds,
                smoother: self.processed.smooth_seconds,
                writing: self.files.write_seconds,
            },
        }
    }
}

impl InsSummaryJson {
    /// The text summary, one line per item, rendered from this document.
    pub fn text(&self) -> String {
        let mut t = String::new();
        let _ = writeln!(
            t,
            "orient ins: {:.1} s of IMU data from {} ({} increments, {:.3} – {:.3} s), {} GNSS fixes in {}",
            self.duration_s,
            self.imu_file,
            self.imu_increments,
            self.start_time,
            self.end_time,
            self.gnss_fixes,
            self.gnss_file
        );
        let _ = writeln!(
            t,
            "error state: {} ({} states: {})",
            self.states,
            self.state_dimension,
            self.state_blocks.join(", ")
        );
        match self
            .imu_gaps
            .iter()
            .max_by(|a, b| (a.end - a.start).total_cmp(&(b.end - b.start)))
        {
            None => {
                let _ = writeln!(t, "IMU gaps: none");
            }
            Some(g) => {
                let _ = writeln!(
                    t,
                    "IMU gaps: {} (longest {:.3} s before {:.3} s, {} samples missing) — each \
                     integrated as one long interval",
                    self.imu_gaps.len(),
                    g.end - g.start,
                    g.end,
                    g.missing_samples
                );
            }
        }
        let (rms, gate) = (self.gnss_innovation_rms_ned_m, &self.gate);
        let _ = writeln!(
            t,
            "GNSS position updates: {} accepted, {} refused by the χ² gate ({}), {} outside the IMU data; innovation RMS N {:.4} E {:.4} D {:.4} m; mean NIS {:.2} (3 if consistent), {} over the gate, {} within it",
            self.gnss_accepted,
            self.gnss_refused,
            gate.probability,
            self.gnss_outside_imu,
            rms[0],
            rms[1],
            rms[2],
            self.gnss_mean_nis,
            self.gnss_over_gate,
            self.gnss_mean_nis_within_gate
                .map_or("–".to_string(), |v| format!("{v:.2}"))
        );
        if self.gnss_velocity_accepted + self.gnss_velocity_refused > 0 {
            let rms = self.gnss_velocity_innovation_rms_ned_m_per_s;
            let _ = writeln!(
                t,
                "GNSS velocity updates: {} accepted, {} refused; innovation RMS N {:.4} E {:.4} D {:.4} m/s",
                self.gnss_velocity_accepted, self.gnss_velocity_refused, rms[0], rms[1], rms[2]
            );
        }
        let times: Vec<String> = self
            .reacquisitions
            .iter()
            .map(|r| format!("{:.3}", r.time.seconds()))
            .collect();
        let _ = writeln!(
            t,
            "re-acquisitions ({}, after {} refused in a row or {} s): {}",
            gate.reaction,
            gate.max_refusals,
            gate.max_refused_s,
            if times.is_empty() {
                "none".to_string()
            } else {
                format!("{} — at {} s", times.len(), times.join(", "))
            }
        );
        if self.zupt {
            let rms = self.zupt_velocity_rms_ned_m_per_s;
            let _ = writeln!(
                t,
                "zero-velocity updates (automatic): {} accepted, {} refused; velocity RMS at them N {:.4} E {:.4} D {:.4} m/s",
                self.zupt_accepted, self.zupt_refused, rms[0], rms[1], rms[2]
            );
        }
        if self.nhc {
            let rms = self.nhc_velocity_rms_body_m_per_s;
            let _ = writeln!(
                t,
                "non-holonomic constraints: {} accepted, {} refused; body velocity RMS at them lateral {:.4} vertical {:.4} m/s; mean NIS {} (2 if consistent)",
                self.nhc_accepted,
                self.nhc_refused,
                rms[1],
                rms[2],
                self.nhc_mean_nis.map_or("–".to_string(), |v| format!("{v:.2}"))
            );
        }
        let _ = writeln!(t, "final sensor estimates (± 1σ):");
        for (name, e) in &self.sensors {
            let (v, s) = (e.value, e.sigma);
            let _ = writeln!(
                t,
                "  {name:<20} {:>10.4} {:>10.4} {:>10.4}  ± {:.4} {:.4} {:.4} {}",
                v[0], v[1], v[2], s[0], s[1], s[2], e.unit
            );
        }
        if let Some(last) = &self.last_epoch {
            let (p, a) = (last.sigma_pos_ned_m, last.sigma_roll_pitch_heading_arcsec);
            let _ = writeln!(
                t,
                "σ at the last epoch: position N {:.4} E {:.4} D {:.4} m, roll {:.2}″ pitch {:.2}″ heading {:.2}″",
                p[0], p[1], p[2], a[0], a[1], a[2]
            );
        }
        if let Some(a) = &self.alignment {
            let (v, s) = (a.roll_pitch_heading_deg, a.sigma_roll_pitch_heading_deg);
            let _ = writeln!(
                t,
                "in-motion alignment at {:.3} s ({:.2} m/s): roll {:.2}° pitch {:.2}° heading {:.2}° (σ {:.1}° {:.1}° {:.1}°), the configuration's initial state replaced",
                a.time, a.speed_m_per_s, v[0], v[1], v[2], s[0], s[1], s[2]
            );
        }
        if let Some(w) = &self.withheld {
            let outages: Vec<String> = w
                .outages_s
                .iter()
                .map(|[a, b]| format!("{a}–{b}"))
                .collect();
            let m = |v: Option<f64>| v.map_or("–".to_string(), |v| format!("{v:.3}"));
            let _ = writeln!(
                t,
                "imposed GNSS outages {} s: {} fixes withheld; antenna error at them, horizontal RMS (max): forward {} ({}) m, smoothed {} ({}) m",
                outages.join(", "),
                w.fixes,
                m(w.forward_horizontal_rms_m),
                m(w.forward_horizontal_max_m),
                m(w.smoothed_horizontal_rms_m),
                m(w.smoothed_horizontal_max_m)
            );
        }
        let _ = writeln!(
            t,
            "solution: {} — {} epochs written ({}): {}",
            if self.smoothed {
                "RTS smoothed"
            } else {
                "forward filter"
            },
            self.epochs_written,
            if self.output_interval_s > 0.0 {
                format!("every {} s", self.output_interval_s)
            } else {
                "every epoch".to_string()
            },
            self.files.join(", ")
        );
        let sec = &self.seconds;
        let _ = writeln!(
            t,
            "time: reading {:.2} s, forward filter {:.2} s, {} {:.2} s, writing {:.2} s",
            sec.reading,
            sec.forward,
            if self.smoothed {
                "smoother"
            } else {
                "solution"
            },
            sec.smoother,
            sec.writing
        );
        t
    }
}
