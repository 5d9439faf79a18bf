//! camcal (DBAT, 21 images of a calibration sheet, 4 fixed control points): the
//! self-calibration from the nominal focal length alone reproduces DBAT's published result.

mod common;

use orient_ba::models::camera::io;
use orient_ba::models::network::AdjustmentResult;
use orient_calib::{bootstrap, NetworkOptions};

use common::tight_options as options;

fn calibrate(b1_free: bool) -> Option<(orient_ba::models::network::Network, AdjustmentResult)> {
    let path = common::shared_data("dbat/script/camcaldemo/camcaldemo.xml")?;
    let script = orient_io::dbat::read_dbat_script(&path).expect("readable script");
    let mut net = script.to_network().expect("a network").network;
    net.cameras[0].estimate[io::B1] = b1_free;
    if !b1_free {
        net.cameras[0].affinity = orient_ba::models::camera::Affinity::Additive;
    }
    assert_eq!(
        net.cameras[0].iop[io::C],
        7.5,
        "starts from the nominal focal length"
    );
    let boot = bootstrap(&mut net, &NetworkOptions::default()).expect("initial values");
    assert_eq!(boot.images_oriented, 21);
    assert_eq!(boot.points_intersected, 96);
    let result = net.adjust(&options()).expect("adjustment");
    let cam = &net.cameras[0];
    println!(
        "σ0 {:.5}  redundancy {}  iterations {}  {}",
        result.sigma0,
        result.redundancy,
        result.summary.num_iterations(),
        result.summary.termination
    );
    for i in 0..io::SIZE {
        if let Some(s) = result.camera_sigma[0][i] {
            println!("{:>3} {:>14.6e} ± {:.3e}", io::NAMES[i], cam.iop[i], s);
        }
    }
    Some((net, result))
}

/// `|a − b| ≤ tol·|b|`.
fn close(name: &str, a: f64, b: f64, tol: f64) {
    assert!(
        (a - b).abs() <= tol * b.abs(),
        "{name}: {a:.6e} vs DBAT {b:.6e}"
    );
}

#[test]
fn camcal_model_1_matches_dbat() {
    let Some((net, result)) = calibrate(false) else {
        return;
    };
    // dbat/dbatexports/camcal-dbatreport-model1.txt
    assert_eq!(result.redundancy, 3726);
    close("σ0", result.sigma0, 1.68901, 5e-4);
    let iop = &net.cameras[0].iop;
    assert!((iop[io::C] - 7.4574).abs() <= 2e-4, "c {}", iop[io::C]);
    assert!((iop[io::XP] - 3.61589).abs() <= 2e-4, "xp {}", iop[io::XP]);
    assert!((iop[io::YP] - 2.60842).abs() <= 2e-4, "yp {}", iop[io::YP]);
    close("K1", iop[io::K1], 0.00457215, 0.01);
    close("K2", iop[io::K2], -4.26222e-05, 0.01);
    close("K3", iop[io::K3], -2.16112e-06, 0.01);
    close("P1", iop[io::P1], -6.56706e-05, 0.01);
    close("P2", iop[io::P2], -2.96421e-05, 0.01);
}

#[test]
fn camcal_model_3_matches_dbat() {
    let Some((net, result)) = calibrate(true) else {
        return;
    };
    // script/camcaldemo/result/report.txt
    assert_eq!(result.redundancy, 3725);
    close("σ0", result.sigma0, 1.6148, 5e-4);

    // script/camcaldemo/result/top_residuals.txt: `OP id, image id, x, y, resx, resy, resTot`
    // (px). Our 20 largest residuals are DBAT's 20 largest, in order, with the same length.
    let path = common::shared_data("dbat/script/camcaldemo/result/top_residuals.txt").unwrap();
    let text = std::fs::read_to_string(path).unwrap();
    let dbat: Vec<(u64, usize, f64)> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .map(|l| {
            let f: Vec<&str> = l.split(',').map(str::trim).collect();
            (
                f[0].parse().unwrap(),
                f[1].parse().unwrap(),
                f[6].parse().unwrap(),
            )
        })
        .collect();
    let pitch = net.cameras[0].pixel_mm;
    let mut ours: Vec<(f64, usize)> = result
        .residuals_mm
        .iter()
        .enumerate()
        .map(|(k, r)| ((r[0] / pitch[0]).hypot(r[1] / pitch[1]), k))
        .collect();
    ours.sort_by(|a, b| b.0.total_cmp(&a.0));
    for (rank, (&(id, image, total), &(len, k))) in dbat.iter().zip(&ours).take(20).enumerate() {
        let o = &net.observations[k];
        assert_eq!(net.points[o.point].id, id, "rank {rank}: point");
        assert_eq!(o.image + 1, image, "rank {rank}: image");
        assert!(
            (len - total).abs() < 2e-4,
            "rank {rank}: |v| {len:.6} px vs DBAT {total:.6}"
        );
    }
}

/// Baarda's redundancy numbers of camcal, from the sparse cofactor blocks (Schur complement and
/// point blocks): they sum to the redundancy, and they and the MDBs equal those of the dense
/// inverse of the full normal matrix.
#[test]
fn camcal_redundancy_numbers_sum_to_the_redundancy_and_match_a_dense_inverse() {
    let Some((net, result)) = calibrate(true) else {
        return;
    };
    let total: f64 = result
        .reliability
        .iter()
        .map(|c| c.figures.redundancy)
        .sum();
    println!("Σ r = {total:.12} (redundancy {})", result.redundancy);
    assert_eq!(result.reliability.len(), result.num_observations);
    assert!(
        (total - result.redundancy as f64).abs() < 1e-9 * result.redundancy as f64,
        "Σ r = {total}"
    );
    let (problem, _) = net.build().unwrap();
    let (normal, index) = orient_ba::dense_normal_matrix(&problem).unwrap();
    let dense = orient_ba::Covariance::from_dense(&normal.try_inverse().unwrap(), &index);
    let (alpha, power) = orient_ba::models::network::RELIABILITY_DELTA0;
    let delta0 = orient_ba::reliability::non_centrality(alpha, power);
    let reference = orient_ba::reliability::reliability(&problem, &dense, delta0).unwrap();
    let mut worst = (0.0f64, 0.0f64);
    for (ours, dense) in result.reliability.iter().zip(&reference) {
        let o = &ours.figures;
        worst.0 = worst.0.max((o.redundancy - dense.redundancy).abs());
        worst.1 = worst.1.max((o.mdb - dense.mdb).abs() / dense.mdb);
    }
    println!(
        "max |Δr| {:.2e}, max relative ΔMDB {:.2e}",
        worst.0, worst.1
    );
    assert!(worst.0 < 1e-9 && worst.1 < 1e-8, "{worst:?}");
}
