//! `orient detect --target DESIGN IMAGES... --out DIR [--overlay]` on real images: one CSV per
//! image with the pixel convention in its header, an overlay PNG of the image's size, a clear
//! error for a design that needs a range file without one.

mod common;

use common::{orient, scratch_dir, shared_data};

#[test]
fn chessboard_corners_are_written_per_image_with_an_overlay() {
    let (Some(a), Some(b)) = (
        shared_data("opencv-chess/left01.jpg"),
        shared_data("opencv-chess/left14.jpg"),
    ) else {
        return;
    };
    let dir = scratch_dir("detect-chess");
    let out = dir.join("det");
    let run = orient(&[
        "detect",
        "--target",
        "chessboard:9x6",
        "--overlay",
        "--out",
        out.to_str().unwrap(),
        a.to_str().unwrap(),
        b.to_str().unwrap(),
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    for stem in ["left01", "left14"] {
        let text = std::fs::read_to_string(out.join(format!("{stem}.csv"))).unwrap();
        assert!(text.contains("integers at pixel centres"), "{text}");
        let rows: Vec<&str> = text.lines().filter(|l| !l.starts_with('#')).collect();
        assert_eq!(
            rows[0],
            "id,x_px,y_px,sigma_px,semi_major_px,semi_minor_px,fit_rms_px,contrast_dn"
        );
        assert_eq!(rows.len(), 1 + 54);
        for (k, row) in rows[1..].iter().enumerate() {
            let f: Vec<f64> = row.split(',').map(|v| v.parse().unwrap()).collect();
            assert_eq!(f[0], k as f64);
            assert!(
                f[1] > 0.0 && f[1] < 640.0 && f[2] > 0.0 && f[2] < 480.0,
                "{row}"
            );
            assert!(f[3] > 0.0 && f[3] < 0.5, "σ {row}");
        }
        let png = image::open(out.join(format!("{stem}.png"))).unwrap();
        assert_eq!((png.width(), png.height()), (640, 480));
    }
    // A second run into the same folder is refused without --overwrite.
    let again = orient(&[
        "detect",
        "--target",
        "chessboard:9x6",
        "--out",
        out.to_str().unwrap(),
        a.to_str().unwrap(),
    ]);
    assert!(!again.status.success());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_sheet_needs_its_range_file() {
    let run = orient(&[
        "detect",
        "--target",
        "pm-sheet",
        "--out",
        "/nonexistent/x",
        "a.jpg",
    ]);
    assert!(!run.status.success());
    assert!(String::from_utf8_lossy(&run.stderr).contains("--range"));
}
