//! `orient simulate`: plan → truth → IMU increments with sensor errors → GNSS fixes → files.

use std::path::Path;

use anyhow::{bail, Context, Result};
use nalgebra::Vector3;
use orient_ins::integration::{InitialState, IntegrationOptions, SensorEstimate};
use orient_ins::sensors::{corrupt_imu, simulate_gnss, GnssSpec, ImuGrade};
use orient_ins::trajectory::{simulate_consistent, Plan};
use orient_ins::{Ellipsoid, Geodetic};

/// Parses `START:END` (s).
fn outage(text: &str) -> Result<(f64, f64)> {
    let parsed = text
        .split_once(':')
        .and_then(|(a, b)| Some((a.trim().parse::<f64>().ok()?, b.trim().parse::<f64>().ok()?)));
    match parsed {
        Some((a, b)) if a.is_finite() && b.is_finite() && a < b => Ok((a, b)),
        _ => bail!("--gnss-outage must be START:END in seconds with START < END, got `{text}`"),
    }
}

pub fn run(
    out: &Path,
    plan: &str,
    minutes: f64,
    grade: &str,
    rate: f64,
    seed: u64,
    gnss_outages: &[String],
) -> Result<()> {
    if !(minutes > 0.0 && minutes <= 24.0 * 60.0) {
        bail!("--minutes must lie in (0, 1440], got {minutes}");
    }
    if !(1.0..=2000.0).contains(&rate) {
        bail!("--rate must lie in [1, 2000] Hz, got {rate}");
    }
    let imu_grade = match grade {
        "navigation" => ImuGrade::NAVIGATION,
        "tactical" => ImuGrade::TACTICAL,
        _ => ImuGrade::MEMS,
    };
    let outages = gnss_outages
        .iter()
        .map(|o| outage(o))
        .collect::<Result<Vec<_>>>()?;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let e = Ellipsoid::WGS84;
    let plan = match plan {
        "airborne" => {
            Plan::airborne_block(Geodetic::from_degrees(40.0, -83.0, 300.0), 0.3, minutes)
        }
        _ => Plan::land_van(Geodetic::from_degrees(30.5, 114.4, 20.0), 0.3, minutes),
    };
    let kind = if plan.coordinated_turns {
        "airborne"
    } else {
        "land-vehicle"
    };
    let sim = simulate_consistent(&e, &plan, rate);
    let (imu, _) = corrupt_imu(&sim.increments, &imu_grade, seed);
    let spec = GnssSpec {
        interval: 1.0,
        sigma_ned: [0.02, 0.02, 0.03],
        lever_arm_in_body: Vector3::new(0.136, -0.301, -0.184),
        outages,
    };
    let gnss = simulate_gnss(&e, &sim.states, &spec, seed.wrapping_add(1));
    orient_io::kfgins::write_imu(&out.join("imu.txt"), &imu[1..])?;
    orient_io::kfgins::write_gnss(&out.join("gnss.txt"), &gnss)?;
    orient_io::kfgins::write_nav(&out.join("truth.nav"), 0, &sim.states)?;
    // The filter starts from the truth with the σ a good in-air initialisation gives.
    let initial = InitialState {
        state: sim.states[1],
        sigma_pos_ned: Vector3::repeat(0.05),
        sigma_vel_ned: Vector3::repeat(0.01),
        sigma_att_ned: Vector3::new(30.0, 30.0, 90.0) / 206_264.806_247_096_36,
        sensors: SensorEstimate::zero(spec.lever_arm_in_body),
    };
    let options = IntegrationOptions::for_grade(&imu_grade, spec.lever_arm_in_body);
    let config =
        orient_io::kfgins_filter::config_for("imu.txt", "gnss.txt", rate, &options, &initial);
    orient_io::kfgins::write_config(&out.join("config.yaml"), &config)?;
    println!(
        "simulated {:.0} s of {kind} motion at {rate} Hz ({grade} IMU, seed {seed}): {} IMU \
         increments, {} GNSS fixes (σ 2/2/3 cm, lever arm 0.136/−0.301/−0.184 m), truth, \
         config.yaml → {}",
        plan.duration(),
        imu.len() - 1,
        gnss.len(),
        out.display()
    );
    Ok(())
}
