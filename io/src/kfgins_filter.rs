//! A KF-GINS configuration as the GNSS/INS filter's settings and initial state, and back
//! (for simulated data sets). Units are converted here and nowhere else:
//!
//! ```text
//! arw   deg/√h   → rad/√s   × π/180 / 60        vrw    m/s/√h → m/s/√s  / 60
//! gbstd deg/h    → rad/s    × π/180 / 3600      abstd  mGal   → m/s²    × 1e-5
//! gsstd, asstd ppm → –      × 1e-6              corrtime h    → s       × 3600
//! initatt roll, pitch, yaw deg (ZYX, seed eq. 3) → C_b^n;  initattstd roll, pitch, yaw deg →
//! σ of the attitude error about north, east, down (as KF-GINS uses them)
//! ```

use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use orient_ins::error_state::ImuNoise;
use orient_ins::gate::GateOptions;
use orient_ins::integration::{InitialState, IntegrationOptions, SensorEstimate, SensorSigma};
use orient_ins::nhc::NonHolonomic;
use orient_ins::{
    roll_pitch_heading_from_rot_nav_from_body, rot_nav_from_body_from_roll_pitch_heading, Geodetic,
    GpsTime, NavState,
};

use crate::kfgins::{KfGinsConfig, KfGinsImuNoise};

const DEG_PER_SQRT_H: f64 = std::f64::consts::PI / 180.0 / 60.0;
const DEG_PER_H: f64 = std::f64::consts::PI / 180.0 / 3600.0;
const MGAL: f64 = 1e-5;
const PPM: f64 = 1e-6;

fn v3(a: [f64; 3], scale: f64) -> Vector3<f64> {
    Vector3::from(a) * scale
}

fn arr(v: &Vector3<f64>, scale: f64) -> [f64; 3] {
    [v.x / scale, v.y / scale, v.z / scale]
}

/// The IMU noise model of a configuration, SI units.
pub fn imu_noise(n: &KfGinsImuNoise) -> ImuNoise {
    ImuNoise {
        angle_random_walk: v3(n.arw_deg_per_sqrt_h, DEG_PER_SQRT_H),
        velocity_random_walk: v3(n.vrw_m_per_s_per_sqrt_h, 1.0 / 60.0),
        gyro_bias: v3(n.gyro_bias_std_deg_per_h, DEG_PER_H),
        accel_bias: v3(n.accel_bias_std_mgal, MGAL),
        gyro_scale: v3(n.gyro_scale_std_ppm, PPM),
        accel_scale: v3(n.accel_scale_std_ppm, PPM),
        correlation_time: n.corr_time_h * 3600.0,
    }
}

/// The filter options (AIMS state; change `selection` as needed) and the initial state at
/// `start_time` (the first IMU epoch used) from a configuration.
pub fn filter_setup(
    config: &KfGinsConfig,
    start_time: GpsTime,
) -> (IntegrationOptions, InitialState) {
    let noise = imu_noise(&config.imu_noise);
    let mut options =
        IntegrationOptions::new(noise, Vector3::from(config.antenna_lever_arm_in_body_m));
    let given = [
        config.init_gyro_bias_std_deg_per_h.is_some(),
        config.init_accel_bias_std_mgal.is_some(),
        config.init_gyro_scale_std_ppm.is_some(),
        config.init_accel_scale_std_ppm.is_some(),
    ];
    if given.iter().any(|&g| g) {
        let or = |v: Option<[f64; 3]>, scale: f64, default: Vector3<f64>| {
            v.map_or(default, |a| v3(a, scale))
        };
        options.initial_sensor_sigma = Some(SensorSigma {
            gyro_bias: or(
                config.init_gyro_bias_std_deg_per_h,
                DEG_PER_H,
                noise.gyro_bias,
            ),
            accel_bias: or(config.init_accel_bias_std_mgal, MGAL, noise.accel_bias),
            gyro_scale: or(config.init_gyro_scale_std_ppm, PPM, noise.gyro_scale),
            accel_scale: or(config.init_accel_scale_std_ppm, PPM, noise.accel_scale),
        });
    }
    let gate = &mut options.gate;
    gate.probability = config.gate_probability.unwrap_or(gate.probability);
    gate.max_refusals = config
        .gate_max_refusals
        .map_or(gate.max_refusals, |n| n as usize);
    gate.max_refused_s = config.gate_max_refused_time_s.unwrap_or(gate.max_refused_s);
    gate.reaction = config.gate_reaction.unwrap_or(gate.reaction);
    options.nhc = config.nhc_std_m_per_s.map(|sigma| NonHolonomic {
        sigma_lateral: sigma,
        sigma_vertical: sigma,
        ..NonHolonomic::default()
    });
    let [lat, lon, h] = config.init_lat_lon_deg_height_m;
    let [roll, pitch, yaw] = config.init_roll_pitch_yaw_deg.map(f64::to_radians);
    let rot = rot_nav_from_body_from_roll_pitch_heading(roll, pitch, yaw);
    let mut sensors = SensorEstimate::zero(options.lever_arm_in_body);
    sensors.gyro_bias = v3(config.init_gyro_bias_deg_per_h, DEG_PER_H);
    sensors.accel_bias = v3(config.init_accel_bias_mgal, MGAL);
    sensors.gyro_scale = v3(config.init_gyro_scale_ppm, PPM);
    sensors.accel_scale = v3(config.init_accel_scale_ppm, PPM);
    let initial = InitialState {
        state: NavState {
            time: start_time,
            position: Geodetic::from_degrees(lat, lon, h),
            vel_in_ned: Vector3::from(config.init_vel_ned_m_per_s),
            rot_nav_from_body: UnitQuaternion::from_rotation_matrix(
                &Rotation3::from_matrix_unchecked(rot),
            ),
        },
        sigma_pos_ned: Vector3::from(config.init_pos_std_ned_m),
        sigma_vel_ned: Vector3::from(config.init_vel_std_ned_m_per_s),
        sigma_att_ned: v3(config.init_att_std_roll_pitch_yaw_deg, 1f64.to_radians()),
        sensors,
    };
    (options, initial)
}

/// The configuration that [`filter_setup`] turns back into the options' noise, initial
/// sensor σ and lever arm and `initial`, for data files `imu_path`, `gnss_path` at `rate_hz`.
pub fn config_for(
    imu_path: &str,
    gnss_path: &str,
    rate_hz: f64,
    options: &IntegrationOptions,
    initial: &InitialState,
) -> KfGinsConfig {
    let noise = &options.imu_noise;
    let lever_arm_in_body = &options.lever_arm_in_body;
    let (gate, default_gate) = (&options.gate, GateOptions::default());
    fn differs<T: PartialEq>(value: T, default: T) -> Option<T> {
        (value != default).then_some(value)
    }
    let sensor_sigma = options.initial_sensor_sigma;
    let s = &initial.state;
    let (roll, pitch, yaw) = roll_pitch_heading_from_rot_nav_from_body(
        s.rot_nav_from_body.to_rotation_matrix().matrix(),
    );
    KfGinsConfig {
        imu_path: imu_path.to_string(),
        gnss_path: gnss_path.to_string(),
        output_path: None,
        imu_data_columns: 7,
        imu_data_rate_hz: rate_hz,
        start_time_s: s.time,
        end_time_s: None,
        init_lat_lon_deg_height_m: [
            s.position.lat.to_degrees(),
            s.position.lon.to_degrees(),
            s.position.height,
        ],
        init_vel_ned_m_per_s: arr(&s.vel_in_ned, 1.0),
        init_roll_pitch_yaw_deg: [roll.to_degrees(), pitch.to_degrees(), yaw.to_degrees()],
        init_gyro_bias_deg_per_h: arr(&initial.sensors.gyro_bias, DEG_PER_H),
        init_accel_bias_mgal: arr(&initial.sensors.accel_bias, MGAL),
        init_gyro_scale_ppm: arr(&initial.sensors.gyro_scale, PPM),
        init_accel_scale_ppm: arr(&initial.sensors.accel_scale, PPM),
        init_pos_std_ned_m: arr(&initial.sigma_pos_ned, 1.0),
        init_vel_std_ned_m_per_s: arr(&initial.sigma_vel_ned, 1.0),
        init_att_std_roll_pitch_yaw_deg: arr(&initial.sigma_att_ned, 1f64.to_radians()),
        init_gyro_bias_std_deg_per_h: sensor_sigma.map(|s| arr(&s.gyro_bias, DEG_PER_H)),
        init_accel_bias_std_mgal: sensor_sigma.map(|s| arr(&s.accel_bias, MGAL)),
        init_gyro_scale_std_ppm: sensor_sigma.map(|s| arr(&s.gyro_scale, PPM)),
        init_accel_scale_std_ppm: sensor_sigma.map(|s| arr(&s.accel_scale, PPM)),
        imu_noise: KfGinsImuNoise {
            arw_deg_per_sqrt_h: arr(&noise.angle_random_walk, DEG_PER_SQRT_H),
            vrw_m_per_s_per_sqrt_h: arr(&noise.velocity_random_walk, 1.0 / 60.0),
            gyro_bias_std_deg_per_h: arr(&noise.gyro_bias, DEG_PER_H),
            accel_bias_std_mgal: arr(&noise.accel_bias, MGAL),
            gyro_scale_std_ppm: arr(&noise.gyro_scale, PPM),
            accel_scale_std_ppm: arr(&noise.accel_scale, PPM),
            corr_time_h: noise.correlation_time / 3600.0,
        },
        antenna_lever_arm_in_body_m: arr(lever_arm_in_body, 1.0),
        // The gate keys where they differ from the defaults (so the file stays KF-GINS's
        // where it can, and `filter_setup` gives the options' gate back either way).
        gate_probability: differs(gate.probability, default_gate.probability),
        gate_max_refusals: differs(gate.max_refusals as u64, default_gate.max_refusals as u64),
        gate_max_refused_time_s: differs(gate.max_refused_s, default_gate.max_refused_s),
        gate_reaction: differs(gate.reaction, default_gate.reaction),
        nhc_std_m_per_s: options.nhc.map(|c| c.sigma_lateral),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use orient_ins::sensors::ImuGrade;

    #[test]
    fn the_shared_sample_converts_to_si_units() {
        let Some(path) = crate::test_support::shared_file("kf-gins/kf-gins.yaml") else {
            return;
        };
        let config = crate::kfgins::read_config(&path).unwrap();
        let (opts, init) = filter_setup(&config, GpsTime(456300.0));
        // arw 0.003 deg/√h, gbstd 0.027 deg/h, abstd 15 mGal, corrtime 4 h (the sample's).
        let n = opts.imu_noise;
        assert!((n.angle_random_walk.x - 0.003f64.to_radians() / 60.0).abs() < 1e-18);
        assert!((n.gyro_bias.x - 0.027f64.to_radians() / 3600.0).abs() < 1e-18);
        assert!((n.accel_bias.x - 15e-5).abs() < 1e-18);
        assert_eq!(n.correlation_time, config.imu_noise.corr_time_h * 3600.0);
        assert!((init.state.position.lat.to_degrees() - 30.4447873701).abs() < 1e-12);
        let (_, _, yaw) = roll_pitch_heading_from_rot_nav_from_body(
            init.state.rot_nav_from_body.to_rotation_matrix().matrix(),
        );
        assert!((yaw.to_degrees().rem_euclid(360.0) - 185.70235133).abs() < 1e-9);
        assert_eq!(
            opts.lever_arm_in_body,
            Vector3::from(config.antenna_lever_arm_in_body_m)
        );
    }

    #[test]
    fn config_for_round_trips_through_filter_setup() {
        let lever = Vector3::new(0.136, -0.301, -0.184);
        let options = IntegrationOptions::for_grade(&ImuGrade::NAVIGATION, lever);
        let noise = options.imu_noise;
        let state = NavState {
            time: GpsTime(1000.0),
            position: Geodetic::from_degrees(40.0, -83.0, 300.0),
            vel_in_ned: Vector3::new(70.0, 2.0, -0.5),
            rot_nav_from_body: UnitQuaternion::from_euler_angles(0.01, -0.02, 0.3),
        };
        let initial = InitialState {
            state,
            sigma_pos_ned: Vector3::repeat(0.05),
            sigma_vel_ned: Vector3::repeat(0.01),
            sigma_att_ned: Vector3::new(1e-4, 1e-4, 3e-4),
            sensors: SensorEstimate::zero(lever),
        };
        let config = config_for("imu.txt", "gnss.txt", 200.0, &options, &initial);
        let (opts, back) = filter_setup(&config, GpsTime(1000.0));
        let (s0, s1) = (
            opts.initial_sensor_sigma.unwrap(),
            options.initial_sensor_sigma.unwrap(),
        );
        let close =
            |a: &Vector3<f64>, b: &Vector3<f64>| (a - b).norm() <= 1e-12 * b.norm().max(1e-300);
        assert!(close(&s0.accel_bias, &s1.accel_bias) && close(&s0.gyro_scale, &s1.gyro_scale));
        assert!(close(&opts.imu_noise.gyro_bias, &noise.gyro_bias));
        assert!(close(
            &opts.imu_noise.velocity_random_walk,
            &noise.velocity_random_walk
        ));
        assert!((opts.imu_noise.correlation_time - noise.correlation_time).abs() < 1e-9);
        assert!(close(&back.sigma_att_ned, &initial.sigma_att_ned));
        assert!(
            back.state
                .rot_nav_from_body
                .angle_to(&state.rot_nav_from_body)
                < 1e-12
        );
        assert!((back.state.position.lat - state.position.lat).abs() < 1e-15);
        assert!(close(&opts.lever_arm_in_body, &lever));
        assert_eq!(opts.gate, options.gate);
        assert_eq!(config.gate_probability, None, "defaults are not written");

        // A gate and constraints of its own survive the round trip, also through the text.
        let mut custom = options.clone();
        custom.gate = GateOptions {
            probability: 0.99,
            max_refusals: 3,
            max_refused_s: 2.5,
            reaction: orient_ins::gate::Reacquire::Reset,
        };
        custom.nhc = Some(NonHolonomic {
            sigma_lateral: 0.05,
            sigma_vertical: 0.05,
            ..NonHolonomic::default()
        });
        let config = config_for("imu.txt", "gnss.txt", 200.0, &custom, &initial);
        let dir = crate::test_support::temp_dir("config-for-gate");
        let path = dir.join("c.yaml");
        crate::kfgins::write_config(&path, &config).unwrap();
        let reread = crate::kfgins::read_config(&path).unwrap();
        let (opts, _) = filter_setup(&reread, GpsTime(1000.0));
        assert_eq!(opts.gate, custom.gate);
        assert_eq!(opts.nhc, custom.nhc);
    }
}
