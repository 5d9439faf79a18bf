//! `orient simulate --plan aims`: the AIMS mission of `orient_testranges::aims` (default spec,
//! the given seed) as the files a user of an airborne GNSS/INS + camera system has.
//!
//! | file | content |
//! |---|---|
//! | `imu.txt`, `gnss.txt`, `config.yaml`, `truth.nav` | the INS data set, as `orient simulate --plan airborne` writes it (for `orient ins`) |
//! | `project.xml` + `camera.xml`, `images.txt`, `image_points.txt`, `control.txt`, `check.txt` | a DBAT script project (`orient_io::dbat_write`) |
//! | `exposures.txt` | `image camera_time` (GPS s; the camera's clock: `t_ins = t_camera + time_offset`) |
//! | `eop_rph.csv` | the mission's own smoothed GNSS/INS at each camera time: INS position (map m) and roll, pitch, heading (deg, seed eq. 3) — an EOP file for `--eop … --angles rph` |
//! | `dem.asc` | the terrain as an ESRI ASCII grid (10 m cells, map x/y, height = map z) |
//! | `truth.json` | the true IO, boresight angles, offset, GNSS lever arm, time offset, strip shifts, true EOs |
//!
//! ## Map frame
//!
//! The project's object space is the mission's map frame: the local ENU tangent plane of WGS84
//! at the block centre on the ellipsoid (x east, y north, z up along the ellipsoid normal of
//! the origin, metres). Its origin is in the project's `<meta><map_origin>` as
//! `latitude_deg,longitude_deg,height_m`, which `orient adjust` and `orient georef` read. A
//! user with geodetic coordinates converts them into this frame (`orient_ins::LocalFrame`); z
//! is not an ellipsoidal height away from the origin (≈ 8 cm apart at 1 km).
//!
//! ## Project content (as `IsoSetup::default()` builds its network)
//!
//! * images `s{strip}i{index:02}` (ids 1…), path `images/<name>.tif` (no image files);
//! * image points in pixels from the top-left corner (y down), σ 0.5 px: ≤ 10 tie points per
//!   image, the 2 GCPs (σ 2 cm per axis), and every check point seen in ≥ 2 images (the other 6
//!   control points of the mission are left out; `orient_testranges::aims_user_data`);
//! * the camera with the *nominal* IO: the truth + `IsoSetup::io_perturbation` (c + 0.05 mm,
//!   xp, yp + 0.01 mm), distortion at its truth; c, xp, yp marked as estimated.

use anyhow::{Context, Result};
use nalgebra::UnitQuaternion;
use orient_ins::progress::StepCounter;
use orient_ins::{GpsTime, Progress, ARCSEC};
use orient_io::dbat_write::{
    write_dbat_project, DbatCamera, DbatFileNames, DbatImagePointRecord, DbatImageRecord,
    DbatPointRecord, DbatProject,
};
use orient_io::dem::{write_esri_grid, EsriGrid};
use orient_io::exposures_write::{write_eop_rph_csv, write_exposures, EopRphRow};
use orient_io::ins_data_set::write_ins_data_set_with_progress;
use orient_io::io_values::IoValues;
use orient_io::output_folder::OutputFolder;
use orient_testranges::aims::{nominal_rot_body_from_cam, simulate, AimsMission, AimsSpec};
use orient_testranges::aims_network::IsoSetup;
use orient_testranges::aims_user_data::{
    eop_rows, image_name, project_points, terrain_grid, DEM_CELL_M, MOUNTING,
};
use orient_testranges::ins_simulation::aims_ins_data_set;

use crate::progress::Reporter;

/// The DBAT project of the mission (see the module doc).
fn project(m: &AimsMission, setup: &IsoSetup) -> Result<DbatProject> {
    let points = project_points(m, setup);
    let camera = setup.initial_camera(m);
    let pitch = m.pixel_pitch_mm;
    let size = [m.image_size_px[0] as u32, m.image_size_px[1] as u32];
    let dbat_camera = DbatCamera::from_camera(&camera, 1, size, "camera.xml")?;
    let sigma_px = setup.image_sigma_mm(m) / pitch;
    let origin = m.frame.origin;
    Ok(DbatProject {
        name: format!("AIMS simulated mission, seed {}", m.seed),
        project_unit: "m".into(),
        meta: vec![
            (
                "map_frame".into(),
                "local ENU tangent plane of WGS84 at map_origin: x east, y north, z up along \
                 the ellipsoid normal of the origin (m)"
                    .into(),
            ),
            (
                "map_origin".into(),
                format!(
                    "{},{},{}",
                    origin.lat.to_degrees(),
                    origin.lon.to_degrees(),
                    origin.height
                ),
            ),
            ("mounting".into(), MOUNTING.into()),
            (
                "source".into(),
                format!(
                    "orient simulate --plan aims --seed {} (orient_testranges::aims, default spec)",
                    m.seed
                ),
            ),
        ],
        camera: dbat_camera,
        estimate_io: vec!["cc".into(), "pp".into()],
        images: (0..m.images.len())
            .map(|k| DbatImageRecord {
                id: k as u64 + 1,
                label: image_name(m, k),
                path: format!("images/{}.tif", image_name(m, k)),
            })
            .collect(),
        control_points: points
            .gcps
            .iter()
            .map(|&p| DbatPointRecord {
                id: u64::from(m.points[p].id),
                label: format!("GCP{}", m.points[p].id),
                pos: m.points[p].point_in_map.into(),
                sigma: Some(setup.gcp_sigma),
            })
            .collect(),
        check_points: points
            .checks
            .iter()
            .map(|&p| DbatPointRecord {
                id: u64::from(m.points[p].id),
                label: format!("CHK{}", m.points[p].id),
                pos: m.points[p].point_in_map.into(),
                sigma: None,
            })
            .collect(),
        image_points: m
            .observations
            .iter()
            .filter(|o| points.member[o.point])
            .map(|o| DbatImagePointRecord {
                image_id: o.image as u64 + 1,
                point_id: u64::from(m.points[o.point].id),
                x_px: o.sensor_mm[0] / pitch,
                y_px: o.sensor_mm[1] / pitch,
                sigma_px,
            })
            .collect(),
    })
}

fn truth_json(m: &AimsMission, setup: &IsoSetup) -> serde_json::Value {
    let origin = m.frame.origin;
    let delta = m.spec.boresight_misalignment;
    let images: Vec<serde_json::Value> = m
        .images
        .iter()
        .enumerate()
        .map(|(k, im)| {
            let q = UnitQuaternion::from_matrix(&im.rot_cam_from_map);
            let c = im.projection_centre_in_map;
            serde_json::json!({
                "name": image_name(m, k),
                "strip": im.strip,
                "time_camera_s": im.time_camera,
                "time_ins_s": im.time_ins,
                "centre_in_map_m": [c.x, c.y, c.z],
                "rot_cam_from_map_wxyz": [q.w, q.i, q.j, q.k],
            })
        })
        .collect();
    let strips: Vec<serde_json::Value> = m
        .strips
        .iter()
        .map(|s| {
            let v = s.gnss_shift_in_map;
            serde_json::json!({
                "images": [s.images.start, s.images.end],
                "gnss_shift_in_map_m": [v.x, v.y, v.z],
            })
        })
        .collect();
    let nominal = nominal_rot_body_from_cam();
    serde_json::json!({
        "seed": m.seed,
        "spec": "orient_testranges::aims::AimsSpec::default()",
        "map_frame": "local ENU tangent plane of WGS84 at map_origin (x east, y north, z up, m)",
        "map_origin_deg_m": [origin.lat.to_degrees(), origin.lon.to_degrees(), origin.height],
        "mounting": MOUNTING,
        "rot_body_from_cam_nominal": [
            [nominal[(0, 0)], nominal[(0, 1)], nominal[(0, 2)]],
            [nominal[(1, 0)], nominal[(1, 1)], nominal[(1, 2)]],
            [nominal[(2, 0)], nominal[(2, 1)], nominal[(2, 2)]],
        ],
        "io_true": IoValues::from(&m.iop),
        "io_nominal": IoValues::from(&setup.initial_camera(m).iop),
        "boresight_arcsec": [delta.x * ARCSEC, delta.y * ARCSEC, delta.z * ARCSEC],
        "lever_arm_m": [
            m.boresight_offset_in_body.x,
            m.boresight_offset_in_body.y,
            m.boresight_offset_in_body.z,
        ],
        "gnss_lever_arm_m": [m.lever_arm_in_body.x, m.lever_arm_in_body.y, m.lever_arm_in_body.z],
        "time_offset_s": m.time_offset,
        "notes": "boresight_arcsec: δ of rot_body_from_cam = nominal · Exp(δ), about the camera \
                  axes (x, y, z). lever_arm_m: the boresight offset, the camera's projection \
                  centre relative to the IMU centre in the body frame (x forward, y right, z \
                  down), as `orient adjust --json` reports it; gnss_lever_arm_m: the GNSS \
                  antenna in the body frame (in config.yaml). t_ins = t_camera + time_offset_s.",
        "strips": strips,
        "images": images,
    })
}

/// Simulates the mission of `seed` and writes the data set into `out` (see the module doc).
pub fn run(folder: OutputFolder, seed: u64) -> Result<()> {
    let out = folder.path();
    let spec = AimsSpec::default();
    let mut reporter = Reporter::new("simulate");
    let mut progress = |p: Progress<'_>| reporter.task(p);
    let mut stage = StepCounter::new("simulating the AIMS mission", 1, "stages", &mut progress);
    stage.step();
    let m = simulate(&spec, seed);
    stage.step();
    let setup = IsoSetup::default();
    let data = aims_ins_data_set(&m, &spec).context("the AIMS mission's INS data set")?;
    write_ins_data_set_with_progress(out, &data, &mut progress)?;
    drop(reporter);
    let project = project(&m, &setup)?;
    let script = write_dbat_project(out, &project, &DbatFileNames::default())?;
    let eop = eop_rows(&m);
    let exposures: Vec<(String, GpsTime)> = eop
        .iter()
        .map(|r| (r.name.clone(), r.time_camera))
        .collect();
    write_exposures(&out.join("exposures.txt"), &exposures)?;
    let rows: Vec<EopRphRow> = eop
        .into_iter()
        .map(|r| EopRphRow {
            name: r.name,
            pos_in_map: r.pos_in_map.into(),
            roll_pitch_heading: r.roll_pitch_heading,
        })
        .collect();
    write_eop_rph_csv(&out.join("eop_rph.csv"), &rows)?;
    let t = terrain_grid(&m);
    let grid = EsriGrid {
        ncols: t.ncols,
        nrows: t.nrows,
        x_west_centre: t.x_west_centre,
        y_south_centre: t.y_south_centre,
        cellsize: t.cellsize,
        nodata: None,
        heights: t.heights,
    };
    write_esri_grid(&out.join("dem.asc"), &grid)?;
    let truth = serde_json::to_string_pretty(&truth_json(&m, &setup))?;
    orient_io::write_atomically(&out.join("truth.json"), truth.as_bytes())?;
    let target = folder.target().to_path_buf();
    folder.commit()?;
    let script = target.join(script.file_name().unwrap_or_default());
    println!(
        "simulated the AIMS mission (seed {seed}): {:.0} s of flight at {} Hz, {} images on {} \
         strips; project {} ({} image points: {} tie points ≤ {} per image, {} GCPs, {} check \
         points), exposures.txt, eop_rph.csv, dem.asc ({} × {} cells of {} m), truth.json, and \
         the INS data set (imu.txt, gnss.txt, config.yaml, truth.nav) → {}",
        m.truth.last().map_or(0.0, |s| s.time.seconds()),
        spec.imu_rate,
        m.images.len(),
        m.strips.len(),
        script.display(),
        project.image_points.len(),
        project
            .image_points
            .iter()
            .map(|o| o.point_id)
            .filter(|&id| id < 100_000)
            .collect::<std::collections::BTreeSet<_>>()
            .len(),
        setup.max_tie_points_per_image,
        project.control_points.len(),
        project.check_points.len(),
        grid.ncols,
        grid.nrows,
        DEM_CELL_M,
        target.display()
    );
    Ok(())
}
