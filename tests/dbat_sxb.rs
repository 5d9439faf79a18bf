//! sxb (DBAT, aerial block over Strasbourg: 5 images, 1196 image points, 14 weighted control
//! points, check points 351 and 410): the adjustment from the control points alone
//! reproduces DBAT's `script/sxb/result/report.txt` — σ0, redundancy, exterior orientations,
//! control point posteriors and the check point residuals.
//!
//! What DBAT did (report and `sxb.xml`): IO fixed (`<io>false</io>`, "0 IO" parameters, c
//! 123.9392 mm, pp 26.577/38.811 mm, no distortion); all EO free; datum by the 14 control
//! points weighted with σ 0.02/0.02/0.04 m ("42 OP" observations); image σ 0.5 px
//! (markpts.txt) and 1.0 px (smartpts.txt) from the `sxy` attributes. The check points are
//! *in* its adjustment as free tie points: its 2392 image observations are all 1196 image
//! points (the 7 of the check points included) and its 1143 object-point unknowns are
//! 381 points = 14 + 2 + 365. Their `Posterior` is that bundle estimate, their `Diff` is
//! posterior − prior. `DbatNetwork::network_with_check_points` builds that network;
//! `orient_calib::evaluate_check_points` intersects the check points from the adjusted
//! orientations (σ-weighted image-space intersection, which is the bundle's estimate of a
//! tie point for those orientations).
//!
//! Tolerances: a report figure printed with `d` decimals is the true value ±0.5·10⁻ᵈ; we
//! allow that plus `MARGIN` for the difference between two converged solvers (our
//! projection centres agree with the report's 6-decimal ones to ≤ 1e-5 m).

mod common;

use orient_ba::models::camera::io;
use orient_ba::models::network::{AdjustmentResult, Network, PointKind};
use orient_calib::{
    bootstrap, evaluate_check_points, CalibError, CheckPointOptions, CheckPointSummary,
    NetworkOptions,
};
use orient_io::dbat_network::DbatNetwork;

/// Allowed difference beyond the rounding of a report figure (map units / degrees).
const MARGIN: f64 = 2e-5;

use common::tight_options as options;

fn load() -> Option<DbatNetwork> {
    let path = common::shared_data("dbat/script/sxb/sxb.xml")?;
    let script = orient_io::dbat::read_dbat_script(&path).expect("readable script");
    Some(script.to_network().expect("a network"))
}

/// Bootstrap from the control points (DBAT: spatial_resection, forward_intersection), then
/// the bundle adjustment.
fn adjust(net: &mut Network, tie_points: usize) -> AdjustmentResult {
    let cam = &net.cameras[0];
    assert_eq!(cam.estimate, [false; io::SIZE], "IO fixed as in DBAT");
    assert_eq!(
        (cam.iop[io::C], cam.iop[io::XP], cam.iop[io::YP]),
        (123.9392, 26.577, 38.811)
    );
    let boot = bootstrap(net, &NetworkOptions::default()).expect("initial values");
    println!(
        "bootstrap: {} images, {} points, {} rounds, resection RMS {:.2e} rad",
        boot.images_oriented, boot.points_intersected, boot.rounds, boot.resection_rms
    );
    assert_eq!(boot.images_oriented, 5);
    assert_eq!(boot.points_intersected, tie_points);
    let result = net.adjust(&options()).expect("adjustment");
    println!(
        "σ0 {:.6}  redundancy {} ({} observations, {} unknowns)  iterations {}  {}",
        result.sigma0,
        result.redundancy,
        result.num_observations,
        result.num_unknowns,
        result.summary.num_iterations(),
        result.summary.termination
    );
    assert!(result.summary.termination.is_converged());
    result
}

fn print_check(summary: &CheckPointSummary) {
    println!("check points (estimated − reference, m; σ from the image σ, EO/IO exact, ×σ0):");
    println!("  id        dx        dy        dz  rays  angle°     σx     σy     σz");
    for p in &summary.points {
        println!(
            "{:>4} {:>9.4} {:>9.4} {:>9.4} {:>5} {:>7.3} {:>6.4} {:>6.4} {:>6.4}",
            p.id,
            p.delta.x,
            p.delta.y,
            p.delta.z,
            p.rays,
            p.max_angle.to_degrees(),
            p.sigma[0],
            p.sigma[1],
            p.sigma[2]
        );
    }
    println!(
        "RMS x {:.4} y {:.4} z {:.4}  RMS |δ| {:.4}",
        summary.rms[0], summary.rms[1], summary.rms[2], summary.rms_length
    );
}

/// `ours` equals the report figure `printed` to its rounding (±0.5 in its last digit) plus
/// `MARGIN`.
fn rounded(name: &str, ours: f64, printed: &str) {
    let value: f64 = printed.parse().expect("a number");
    let decimals = printed.split('.').nth(1).map_or(0, str::len) as i32;
    let tol = 0.5 * 10f64.powi(-decimals) + MARGIN;
    assert!(
        (ours - value).abs() <= tol,
        "{name}: ours {ours:.7} vs DBAT {printed} (tolerance {tol:.2e})"
    );
}

/// `script/sxb/result/report.txt`, "Photograph Standard Deviations": ω, φ, κ (deg), X0, Y0,
/// Z0 and the σ of X0, Y0, Z0.
const EO: [[&str; 9]; 5] = [
    [
        "0.829772",
        "-0.417236",
        "-89.914549",
        "999660.940086",
        "112368.368648",
        "1916.563176",
        "0.465",
        "0.657",
        "0.097",
    ],
    [
        "-0.124396",
        "0.007180",
        "92.621856",
        "1000062.186284",
        "112625.534228",
        "1916.417372",
        "0.397",
        "0.743",
        "0.0935",
    ],
    [
        "-0.159645",
        "0.006196",
        "94.400652",
        "1000077.371177",
        "112417.544493",
        "1910.362078",
        "0.343",
        "0.565",
        "0.0567",
    ],
    [
        "-0.202540",
        "0.134993",
        "96.145997",
        "1000094.134327",
        "112202.936957",
        "1906.983111",
        "0.376",
        "0.869",
        "0.103",
    ],
    [
        "0.521419",
        "-0.220515",
        "-92.540800",
        "1000482.579395",
        "112370.473450",
        "1937.066185",
        "0.797",
        "0.655",
        "0.161",
    ],
];

/// "Ctrl measurements / Posterior": id, x, y, z, σx, σy, σz.
const CONTROL: [(u64, [&str; 6]); 14] = [
    (
        317,
        [
            "999604.591",
            "112344.411",
            "139.434",
            "0.0195",
            "0.0189",
            "0.0451",
        ],
    ),
    (
        333,
        [
            "1000134.491",
            "112591.198",
            "138.004",
            "0.0197",
            "0.0191",
            "0.0462",
        ],
    ),
    (
        347,
        [
            "1000460.333",
            "112765.833",
            "139.462",
            "0.0211",
            "0.0207",
            "0.0459",
        ],
    ),
    (
        375,
        [
            "999619.070",
            "112370.845",
            "138.951",
            "0.0199",
            "0.0194",
            "0.0456",
        ],
    ),
    (
        403,
        [
            "999170.661",
            "112692.523",
            "139.636",
            "0.023",
            "0.0227",
            "0.0469",
        ],
    ),
    (
        422,
        [
            "1000126.775",
            "112179.084",
            "138.556",
            "0.0188",
            "0.0184",
            "0.0453",
        ],
    ),
    (
        428,
        [
            "999971.967",
            "112044.548",
            "139.529",
            "0.0198",
            "0.0198",
            "0.0455",
        ],
    ),
    (
        492,
        [
            "999606.884",
            "112342.389",
            "139.140",
            "0.0204",
            "0.0196",
            "0.0451",
        ],
    ),
    (
        552,
        [
            "1000575.046",
            "112258.182",
            "139.628",
            "0.0209",
            "0.02",
            "0.0461",
        ],
    ),
    (
        563,
        [
            "1000166.799",
            "112674.258",
            "138.758",
            "0.0196",
            "0.0193",
            "0.0462",
        ],
    ),
    (
        590,
        [
            "999980.983",
            "112051.064",
            "139.411",
            "0.0208",
            "0.0205",
            "0.046",
        ],
    ),
    (
        607,
        [
            "1000502.483",
            "112625.886",
            "139.637",
            "0.0198",
            "0.0196",
            "0.0456",
        ],
    ),
    (
        634,
        [
            "1000441.910",
            "112677.079",
            "139.757",
            "0.0207",
            "0.0204",
            "0.0459",
        ],
    ),
    (
        651,
        [
            "1000359.451",
            "112429.750",
            "139.165",
            "0.0186",
            "0.0184",
            "0.0457",
        ],
    ),
];

/// "Check measurements": id, rays, Diff x, y, z (posterior − prior), posterior σx, σy, σz.
const CHECK: [(u64, usize, [&str; 6]); 2] = [
    (
        351,
        4,
        ["0.167", "0.008", "-0.459", "0.0551", "0.0347", "0.24"],
    ),
    (
        410,
        3,
        ["0.096", "-0.296", "0.136", "0.0345", "0.0356", "0.18"],
    ),
];

#[test]
fn sxb_matches_dbat() {
    let Some(dn) = load() else {
        return;
    };
    assert_eq!(dn.check_point_ids(), [351, 410]);
    assert_eq!(dn.check_observations.len(), 7);
    let (mut net, index) = dn.network_with_check_points();
    let result = adjust(&mut net, 365 + 2);

    // Report: "Sigma0: 1.1786", "Redundancy 1261", 1173 params (0 IO, 30 EO, 1143 OP),
    // 2434 observations (2392 IP, 42 OP). Measured: σ0 1.17860, the same counts.
    assert_eq!(result.num_observations, 2434);
    assert_eq!(result.num_unknowns, 1173);
    assert_eq!(result.redundancy, 1261);
    assert!(
        (result.sigma0 - 1.1786).abs() <= 5e-4 * 1.1786,
        "σ0 {} vs DBAT 1.1786",
        result.sigma0
    );

    // Exterior orientations. DBAT's ω, φ, κ are those of R_x(ω) R_y(φ) R_z(κ) =
    // rot_map_from_cam (seed eq. 12 applied to the transpose of our rotation).
    println!("image       ω°          φ°          κ°        ΔX0 (m, ours − DBAT)          σX0    σY0    σZ0");
    for (k, (im, e)) in net.images.iter().zip(&EO).enumerate() {
        let r = im.rot_cam_from_map.to_rotation_matrix().into_inner();
        let (o, p, kappa) = orient_ins::omega_phi_kappa_from_rot(&r.transpose());
        let angles = [o, p, kappa].map(f64::to_degrees);
        let sigma = result.image_sigma[k].1;
        println!(
            "{:>8} {:>11.6} {:>11.6} {:>11.6}  {:>9.6} {:>9.6} {:>9.6}  {:.4} {:.4} {:.4}",
            im.name,
            angles[0],
            angles[1],
            angles[2],
            im.centre_in_map.x - e[3].parse::<f64>().unwrap(),
            im.centre_in_map.y - e[4].parse::<f64>().unwrap(),
            im.centre_in_map.z - e[5].parse::<f64>().unwrap(),
            sigma[0],
            sigma[1],
            sigma[2]
        );
        for a in 0..3 {
            rounded(&format!("{} angle {a}", im.name), angles[a], e[a]);
            rounded(
                &format!("{} X0[{a}]", im.name),
                im.centre_in_map[a],
                e[3 + a],
            );
            rounded(&format!("{} σX0[{a}]", im.name), sigma[a], e[6 + a]);
        }
    }

    // Control points: posterior coordinates and σ.
    for (id, row) in CONTROL {
        let k = net.points.iter().position(|p| p.id == id).expect("control");
        let p = &net.points[k];
        assert!(matches!(p.kind, PointKind::ControlWeighted { .. }));
        let s = result.point_sigma[k].expect("σ");
        for a in 0..3 {
            rounded(&format!("control {id}[{a}]"), p.position[a], row[a]);
            rounded(&format!("control {id} σ[{a}]"), s[a], row[3 + a]);
        }
    }

    // Check points, intersected from the adjusted orientations.
    let check = evaluate_check_points(
        &net,
        &dn.check_point_list(),
        &dn.check_observations,
        &CheckPointOptions {
            sigma0: result.sigma0,
            ..CheckPointOptions::default()
        },
    )
    .expect("check points");
    print_check(&check);
    println!("  id  bundle − intersected (m)          bundle σx σy σz (DBAT's posterior σ)");
    for ((p, k), (id, rays, row)) in check.points.iter().zip(&index).zip(&CHECK) {
        assert_eq!((p.id, p.rays), (*id, *rays));
        let k = k.expect("the check point is in the network");
        // The intersection is the bundle's tie-point estimate (measured ≤ 2e-7 m apart:
        // the solver's parameter tolerance on 10⁶ m coordinates).
        let gap = net.points[k].position - p.estimated;
        let s = result.point_sigma[k].expect("σ");
        println!(
            "{:>4}  {:>9.2e} {:>9.2e} {:>9.2e}   {:.4} {:.4} {:.4}",
            p.id, gap.x, gap.y, gap.z, s[0], s[1], s[2]
        );
        assert!(gap.norm() < 1e-5, "{id}: {gap:?}");
        // "Point Angles / CCP": 15.2° (351), 25.8° (410). Measured 15.205°, 25.751° (at the
        // rounding boundary of 25.8; the angle of the measured rays, 25.749°, would not be).
        let angle = if *id == 351 { "15.2" } else { "25.8" };
        rounded(
            &format!("check {id} angle"),
            p.max_angle.to_degrees(),
            angle,
        );
        for a in 0..3 {
            // Measured: 351 (0.1665, 0.0082, −0.4588), 410 (0.0965, −0.2962, 0.1361).
            rounded(&format!("check {id} δ[{a}]"), p.delta[a], row[a]);
            // DBAT's posterior σ of a check point is the bundle σ of the tie point (with the
            // uncertainty of the orientations); the fixed-orientation propagation of
            // `evaluate_check_points` is smaller (measured 351: 0.048/0.029/0.195 m).
            rounded(&format!("check {id} σ[{a}]"), s[a], row[3 + a]);
            assert!(p.sigma[a] < s[a]);
        }
    }
    // "Check point delta RMS: 0.421 ou (from 2 items)" — the RMS of |δ|.
    rounded("check RMS", check.rms_length, "0.421");
    // "Max X,Y,Z: X 0.167, Y 0.296, Z 0.459".
    for (a, printed) in ["0.167", "0.296", "0.459"].iter().enumerate() {
        rounded(&format!("check max[{a}]"), check.max_abs[a], printed);
    }
}

/// The check points kept out of the adjustment (independent check points, as `to_network`
/// returns them): 7 image points (14 observations) and 2 points (6 unknowns) fewer, so the
/// redundancy is 1253, σ0 and the check point residuals differ slightly from DBAT's.
#[test]
fn sxb_with_independent_check_points() {
    let Some(dn) = load() else {
        return;
    };
    let mut net = dn.network.clone();
    assert!(!net
        .points
        .iter()
        .any(|p| dn.check_points.contains_key(&p.id)));
    let result = adjust(&mut net, 365);
    assert_eq!(result.num_observations, 2434 - 14);
    assert_eq!(result.num_unknowns, 1173 - 6);
    assert_eq!(result.redundancy, 1253);
    // Measured σ0 1.16520: not DBAT's figure, since DBAT adjusts the check points.
    assert!(
        (result.sigma0 - 1.1652).abs() < 1e-3,
        "σ0 {}",
        result.sigma0
    );
    let check = evaluate_check_points(
        &net,
        &dn.check_point_list(),
        &dn.check_observations,
        &CheckPointOptions {
            sigma0: result.sigma0,
            ..CheckPointOptions::default()
        },
    )
    .expect("check points");
    print_check(&check);
    // Measured 351 (0.1668, 0.0073, −0.4653), 410 (0.0997, −0.2919, 0.0937): within 5 cm of
    // DBAT's (the largest gap, 4.2 cm in Z of 410, seen by 3 images only; its own
    // observations no longer pull the orientations).
    for (p, (id, _, row)) in check.points.iter().zip(&CHECK) {
        assert_eq!(p.id, *id);
        for (a, printed) in row[..3].iter().enumerate() {
            let dbat: f64 = printed.parse().unwrap();
            assert!((p.delta[a] - dbat).abs() < 0.05, "{id}[{a}] {}", p.delta[a]);
        }
    }
}

/// A check point seen by one image only is left out of the adjustment and named by the
/// evaluation.
#[test]
fn sxb_check_point_seen_once_is_named() {
    let Some(mut dn) = load() else {
        return;
    };
    let k410 = dn
        .check_point_ids()
        .iter()
        .position(|&id| id == 410)
        .unwrap();
    let mut seen = false;
    dn.check_observations.retain(|o| {
        let keep = o.point != k410 || !seen;
        seen |= o.point == k410;
        keep
    });
    let (mut net, index) = dn.network_with_check_points();
    assert_eq!(index[k410], None, "one ray: not a tie point");
    assert!(index[1 - k410].is_some());
    adjust(&mut net, 365 + 1);
    let err = evaluate_check_points(
        &net,
        &dn.check_point_list(),
        &dn.check_observations,
        &CheckPointOptions::default(),
    )
    .unwrap_err();
    println!("{err}");
    assert_eq!(err, CalibError::CheckPointTooFewRays { id: 410, rays: 1 });
}
