//! Seed Tables 5 and 8 by simulation, printed beside the seed's numbers.
//!
//! * **Table 5** — 3-D ground error of points intersected from a directly oriented stereo pair
//!   for given errors of the exterior orientation (c = 50 mm, 300 m, 60 × 60 mm frame, 60 %
//!   overlap; 2000 sets of the six von Gruber points — at the two nadir points and at the
//!   across-track edges of the overlap — per row). Errors: each projection-centre coordinate and
//!   each attitude angle of each image drawn from N(0, σ²), seeded. The seed's "RMS" is below its
//!   mean, which a root-mean-square cannot be: it is read as the standard deviation, and both
//!   are printed.
//! * **Table 8** — the σ of the ground coordinates from the boresight errors alone (offset σ per
//!   axis, angle σ per axis), by error propagation through seed eq. 7 with the object distance
//!   known (the scale fixed), at the "average location" of a 60 × 60 mm frame — taken as the
//!   image point (15, 15) mm (the mean |x|, |y| over the frame; the seed does not say) — with
//!   heading 100°, pitch 3°, roll 3° and c = 50 mm, for 20 m and 300 m object distance. At
//!   20 m the offset dominates and ours equals the seed's to its two decimals (asserted). At
//!   300 m and 60″ ours is larger (e.g. X 0.09 m against the seed's 0.03 m for a 2 cm offset):
//!   with σ 60″ about each of the three boresight axes a point 300 m away moves by ≈ 300 m ×
//!   60″ = 0.087 m per tilt axis. The seed's table is not consistent with one angle σ: its Y at
//!   60″ holds an angle part of √(0.05² − 0.02²) = 0.046 m with the 2 cm offset but √(0.10² −
//!   0.05²) = 0.087 m with the 5 cm offset (rounding to two decimals cannot explain it); its
//!   definition of the angle error is not given — printed, not asserted.

use nalgebra::{Matrix3, Point3, Vector3};
use orient_calib::georef::{GeorefPose, GeorefSigma};
use orient_calib::intersect;
use orient_ins::{exp_so3, rot_nav_from_body_from_roll_pitch_heading};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

const ARCSEC: f64 = 1.0 / 206_264.806_247_096_36;
const C_MM: f64 = 50.0;
const HEIGHT: f64 = 300.0;
const FRAME_MM: f64 = 60.0;

/// Map ENU from body FRD at heading 0 (flying north), level.
fn level_north() -> Matrix3<f64> {
    Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0)
}

/// Camera looking down, image x along the flight direction: `R_bc = diag(1, −1, −1)`.
fn nadir_mount() -> Matrix3<f64> {
    Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, -1.0))
}

fn table_5_row(sigma_pos: f64, sigma_att_arcsec: f64, sets: usize, seed: u64) -> [f64; 4] {
    let footprint = HEIGHT * FRAME_MM / C_MM;
    let base = 0.4 * footprint;
    let poses = [0.0, base].map(|north| GeorefPose {
        pos_ins_in_map: Point3::new(0.0, north, HEIGHT),
        rot_map_from_body: level_north(),
        rot_body_from_cam: nadir_mount(),
        offset_in_body: Vector3::zeros(),
    });
    let edge = 0.4 * footprint;
    let points: Vec<Point3<f64>> = [0.0, base]
        .iter()
        .flat_map(|&n| [-edge, 0.0, edge].map(|e| Point3::new(e, n, 0.0)))
        .collect();
    // True image coordinates (mm) of a point in a pose.
    let image = |pose: &GeorefPose, p: &Point3<f64>| {
        let d = pose.rot_map_from_cam().transpose() * (p - pose.projection_centre());
        [-C_MM * d.x / d.z, -C_MM * d.y / d.z]
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
    let mut errors = Vec::with_capacity(sets * points.len());
    for _ in 0..sets {
        let perturbed = poses.map(|p| GeorefPose {
            pos_ins_in_map: p.pos_ins_in_map + Vector3::new(n(), n(), n()) * sigma_pos,
            rot_map_from_body: p.rot_map_from_body
                * exp_so3(&(Vector3::new(n(), n(), n()) * sigma_att_arcsec * ARCSEC)),
            ..p
        });
        for p in &points {
            let rays: Vec<_> = poses
                .iter()
                .zip(&perturbed)
                .map(|(truth, wrong)| wrong.ray(image(truth, p), C_MM))
                .collect();
            let x = intersect(&rays).expect("two rays with a 2:1 base");
            errors.push((x.point_in_map - p).norm());
        }
    }
    let count = errors.len() as f64;
    let mean = errors.iter().sum::<f64>() / count;
    let rms = (errors.iter().map(|e| e * e).sum::<f64>() / count).sqrt();
    let std = (errors.iter().map(|e| (e - mean).powi(2)).sum::<f64>() / (count - 1.0)).sqrt();
    errors.sort_by(f64::total_cmp);
    [mean, rms, std, errors[errors.len() / 2]]
}

#[test]
fn table_5_ground_error_from_exterior_orientation_errors() {
    // σ position (m), σ attitude (″), seed's mean / "RMS" / median (m).
    let rows = [
        (0.05, 5.0, [0.142, 0.088, 0.119]),
        (0.05, 10.0, [0.147, 0.091, 0.128]),
        (0.05, 20.0, [0.168, 0.106, 0.142]),
        (0.05, 30.0, [0.192, 0.119, 0.163]),
        (0.05, 60.0, [0.303, 0.193, 0.254]),
        (0.10, 10.0, [0.287, 0.182, 0.239]),
        (0.10, 20.0, [0.297, 0.190, 0.248]),
        (0.10, 30.0, [0.307, 0.194, 0.260]),
        (0.10, 60.0, [0.396, 0.245, 0.346]),
        (0.20, 10.0, [0.569, 0.345, 0.488]),
    ];
    println!("Table 5 (c = 50 mm, 300 m, stereo pair, 2000 sets × 6 von Gruber points per row)");
    println!(
        "{:<12} {:>20}   {:>34}   {:>10}",
        "σ X0, σ ω", "seed mean/RMS/median", "ours mean / RMS / std / median", "ours/seed"
    );
    let mut previous = [0.0f64; 2];
    for (k, &(sp, sa, seed)) in rows.iter().enumerate() {
        let [mean, rms, std, median] = table_5_row(sp, sa, 2000, 500 + k as u64);
        println!(
            "{:<12} {:>6.3} {:>6.3} {:>6.3}   {:>8.3} {:>8.3} {:>8.3} {:>8.3}   {:>10.2}",
            format!("{:.0} cm, {sa:.0}″", sp * 100.0),
            seed[0],
            seed[1],
            seed[2],
            mean,
            rms,
            std,
            median,
            mean / seed[0]
        );
        // The seed's trends: the error grows with the attitude error for a fixed position
        // error, and scales with the position error when the attitude error is small.
        if k > 0 && rows[k - 1].0 == sp {
            assert!(mean > previous[0], "row {k}: {mean} ≤ {}", previous[0]);
        }
        assert!(rms >= mean && median <= mean, "row {k}");
        // Within a factor 2 of the seed's mean (the stereo geometry is not fully specified).
        assert!(
            (0.5..=2.0).contains(&(mean / seed[0])),
            "row {k}: {mean} vs {}",
            seed[0]
        );
        previous = [mean, sp];
    }
}

#[test]
fn table_8_ground_error_from_boresight_errors() {
    let rot_map_from_nav = Matrix3::new(0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
    let rot_map_from_body = rot_map_from_nav
        * rot_nav_from_body_from_roll_pitch_heading(
            3f64.to_radians(),
            3f64.to_radians(),
            100f64.to_radians(),
        );
    let pose = GeorefPose {
        pos_ins_in_map: Point3::new(0.0, 0.0, HEIGHT),
        rot_map_from_body,
        rot_body_from_cam: nadir_mount(),
        offset_in_body: Vector3::zeros(),
    };
    let image = [15.0, 15.0];
    // Rows: offset σ; columns: angle σ at 20 m and at 300 m; the seed's X, Y, Z (m).
    let seed: [(f64, [[f64; 3]; 6]); 3] = [
        (
            0.02,
            [
                [0.02, 0.02, 0.02],
                [0.02, 0.02, 0.02],
                [0.02, 0.02, 0.02],
                [0.02, 0.02, 0.02],
                [0.02, 0.02, 0.02],
                [0.03, 0.05, 0.04],
            ],
        ),
        (
            0.05,
            [
                [0.05, 0.05, 0.05],
                [0.05, 0.05, 0.05],
                [0.05, 0.05, 0.05],
                [0.05, 0.05, 0.05],
                [0.05, 0.06, 0.06],
                [0.06, 0.10, 0.10],
            ],
        ),
        (
            0.10,
            [
                [0.10, 0.10, 0.10],
                [0.10, 0.10, 0.10],
                [0.10, 0.10, 0.10],
                [0.10, 0.10, 0.10],
                [0.10, 0.10, 0.11],
                [0.11, 0.14, 0.13],
            ],
        ),
    ];
    let columns = [
        (20.0, 5.0),
        (20.0, 10.0),
        (20.0, 20.0),
        (300.0, 10.0),
        (300.0, 20.0),
        (300.0, 60.0),
    ];
    println!(
        "Table 8: σ of X, Y, Z (m) from boresight errors; c = 50 mm, image point (15, 15) mm,"
    );
    println!("heading 100°, pitch 3°, roll 3°; columns: object distance / angle σ; seed | ours");
    print!("{:<8}", "offset");
    for (d, a) in columns {
        print!(" {:>21}", format!("{d:.0} m, {a:.0}″"));
    }
    println!();
    for (offset, seed_cols) in seed {
        for (axis, name) in ["X", "Y", "Z"].iter().enumerate() {
            print!("{name} {offset:<6.2}");
            for (c, &(distance, angle)) in columns.iter().enumerate() {
                let sigma = GeorefSigma {
                    boresight: Vector3::repeat(angle * ARCSEC),
                    offset: Vector3::repeat(offset),
                    ..GeorefSigma::default()
                };
                let scale = distance / C_MM;
                let cov = pose
                    .covariance_of(&sigma, |p| Ok(p.point_at_scale(image, C_MM, scale)))
                    .unwrap();
                let ours = cov[(axis, axis)].sqrt();
                print!(" {:>9.2} | {:>9.3}", seed_cols[c][axis], ours);
                // The offset passes one to one; the angles add at most D·θ per axis.
                let lever = distance * (1.0 + 15f64.hypot(15.0) / C_MM) * angle * ARCSEC;
                assert!(ours >= offset * (1.0 - 1e-9), "{ours} < {offset}");
                assert!(ours <= offset.hypot(lever * 3f64.sqrt()) + 1e-9);
                if distance < 100.0 {
                    // At 20 m the offset dominates, as in the seed (its two decimals).
                    let d = (ours - seed_cols[c][axis]).abs();
                    assert!(
                        d <= 0.006,
                        "{name} {offset} col {c}: {ours} vs {}",
                        seed_cols[c][axis]
                    );
                }
            }
            println!();
        }
    }
}
