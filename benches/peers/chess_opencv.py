#!/usr/bin/env python3
"""The OpenCV side of chess_vs_opencv.sh: find the 9 x 6 chessboard in the images with OpenCV,
calibrate, and print OpenCV's figures beside ours (OURS_JSON, `orient calibrate --target
chessboard:9x6:1 --json` on the same images).

    chess_opencv.py [--json] [--corners DIR] OURS_JSON IMAGES...

OpenCV: cv2.findChessboardCorners(grey, (9, 6)) (default flags), cv2.cornerSubPix with an
11 x 11 window and criteria (EPS + COUNT, 30, 0.001) (the OpenCV tutorial's settings), then
cv2.calibrateCameraExtended with the object points (col, row, 0) in squares, twice:
  default     flags 0: fx, fy, cx, cy and the 5 coefficients k1 k2 p1 p2 k3 (OpenCV's own
              reference calibration of these images);
  fx = fy     CALIB_FIX_ASPECT_RATIO (the same parameter count as ours: one focal length).

With --corners DIR (the CSVs of `orient detect --target chessboard:9x6 --out DIR`), also
  our corners  cv2.calibrateCameraExtended (flags 0) on our detected corners: the same
              estimator as OpenCV's own row, so a difference to it is the detection alone,
              a difference to ours the estimation (our backward distortion model);
and our corners against OpenCV's (each matched to the nearest): mean offset and RMS.

Conventions:
* pixels: OpenCV puts the centre of the top-left pixel at (0, 0); so do our image points,
  but our principal point (xp, yp) is in the sensor frame from the outer top-left corner of
  the frame (x_mm = (x_px + 0.5) * pitch, pitch 1 here): cx = xp - 0.5, cy = yp - 0.5; fx = c.
  Our distortion is backward (a function of the measured point), OpenCV's forward; c, xp, yp
  mean the same in both (the scale and the centre of the projection).
* sigma: ours are the a-posteriori sigma (scaled by sigma0) of c, xp, yp; OpenCV's
  stdDeviationsIntrinsics (scaled by its residual variance). combined = sqrt(s1^2 + s2^2);
  "d/comb" = (ours - OpenCV) / combined.
* RMS reprojection error: sqrt(mean |r|^2) over all points, r the 2-D residual (OpenCV's
  returned rms; ours the JSON's rms_px, computed the same way).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import cv2  # noqa: E402
import numpy as np  # noqa: E402

PATTERN = (9, 6)
SUBPIX = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.001)


def opencv_corners(paths):
    found, object_points, image_points, size = [], [], [], None
    obj = np.zeros((PATTERN[0] * PATTERN[1], 3), np.float32)
    obj[:, :2] = np.mgrid[0:PATTERN[0], 0:PATTERN[1]].T.reshape(-1, 2)
    for p in paths:
        grey = cv2.imread(p, cv2.IMREAD_GRAYSCALE)
        if grey is None:
            raise SystemExit(f"cannot read {p}")
        size = (grey.shape[1], grey.shape[0])
        ok, corners = cv2.findChessboardCorners(grey, PATTERN)
        found.append(bool(ok))
        if ok:
            corners = cv2.cornerSubPix(grey, corners, (11, 11), (-1, -1), SUBPIX)
            object_points.append(obj)
            image_points.append(corners)
    return found, object_points, image_points, size


def calibrate(object_points, image_points, size, flags):
    k0 = np.array([[1.0, 0.0, size[0] / 2.0], [0.0, 1.0, size[1] / 2.0], [0.0, 0.0, 1.0]])
    (rms, k, d, _r, _t, std_in, _std_ex, _per_view) = cv2.calibrateCameraExtended(
        object_points, image_points, size, k0, np.zeros(5), flags=flags)
    std = std_in.ravel().copy()
    if flags & cv2.CALIB_FIX_ASPECT_RATIO and std[0] == 0.0:
        std[0] = std[1]  # fx = fy: OpenCV reports the focal length's sigma under fy
    return {
        "rms_px": float(rms),
        "fx": float(k[0, 0]), "fy": float(k[1, 1]), "cx": float(k[0, 2]), "cy": float(k[1, 2]),
        "sigma": {"fx": float(std[0]), "fy": float(std[1]), "cx": float(std[2]), "cy": float(std[3])},
        "dist": [float(v) for v in d.ravel()],
    }


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--corners")
    ap.add_argument("ours")
    ap.add_argument("images", nargs="+")
    a = ap.parse_args()
    with open(a.ours) as f:
        ours_doc = json.load(f)
    cam = ours_doc["cameras"][0]
    ours = {
        "fx": cam["c_mm"], "cx": cam["xp_mm"] - 0.5, "cy": cam["yp_mm"] - 0.5,
        "sigma": {"fx": cam["sigma"]["c_mm"], "cx": cam["sigma"]["xp_mm"], "cy": cam["sigma"]["yp_mm"]},
        "rms_px": ours_doc["rms_px"],
        "boards": len(ours_doc["images"]),
        "excluded": ours_doc["excluded_images"],
    }
    found, objp, imgp, size = opencv_corners(a.images)
    cv_default = calibrate(objp, imgp, size, 0)
    cv_square = calibrate(objp, imgp, size, cv2.CALIB_FIX_ASPECT_RATIO)
    runs = [("default", cv_default), ("fx = fy", cv_square)]
    corner_stats = None
    if a.corners:
        ours_pts = []
        for p in a.images:
            stem = os.path.splitext(os.path.basename(p))[0]
            rows_csv = [l for l in open(os.path.join(a.corners, stem + ".csv")) if not l.startswith("#")][1:]
            ours_pts.append(np.array([[float(v) for v in l.split(",")[1:3]] for l in rows_csv], np.float32))
        cv_ours = calibrate(objp, [q.reshape(-1, 1, 2) for q in ours_pts], size, 0)
        runs.append(("our corners", cv_ours))
        diffs = []
        for q, c in zip(ours_pts, imgp):
            c = c.reshape(-1, 2)
            for p in q:
                k = int(np.argmin(((c - p) ** 2).sum(axis=1)))
                diffs.append(p - c[k])
        diffs = np.array(diffs)
        mean = diffs.mean(axis=0)
        corner_stats = {"mean_dx_px": float(mean[0]), "mean_dy_px": float(mean[1]),
                        "rms_2d_px": float(np.sqrt(((diffs - mean) ** 2).sum(axis=1).mean())),
                        "max_px": float(np.sqrt((diffs ** 2).sum(axis=1)).max())}
    rows = []
    for label, cv in runs:
        for name in ("fx", "cx", "cy"):
            comb = math.hypot(ours["sigma"][name], cv["sigma"][name])
            rows.append({
                "opencv": label, "name": name, "ours": ours[name], "ours_sigma": ours["sigma"][name],
                "opencv_value": cv[name], "opencv_sigma": cv["sigma"][name],
                "d_over_combined": (ours[name] - cv[name]) / comb,
            })
    checks = {
        "all_boards_ours": ours["boards"] == len(a.images) and not ours["excluded"],
        "all_boards_opencv": all(found),
        "within_3_combined_sigma": all(abs(r["d_over_combined"]) <= 3.0 for r in rows if r["opencv"] == "default"),
        "rms_not_above_opencv": ours["rms_px"] <= cv_default["rms_px"],
    }
    if a.json:
        print(json.dumps({"images": len(a.images), "ours": ours, "opencv_default": cv_default,
                          "opencv_fix_aspect": cv_square, "opencv_on_our_corners": dict(runs).get("our corners"),
                          "corners_ours_minus_opencv": corner_stats, "rows": rows, "checks": checks}, indent=1))
    else:
        print(f"chessboard 9x6, {len(a.images)} images {size[0]} x {size[1]} px: boards found "
              f"ours {ours['boards']}, OpenCV {sum(found)}")
        print(f"{'OpenCV run':<11} {'':>3} {'ours':>10} {'± σ':>7} {'OpenCV':>10} {'± σ':>7} {'d/comb':>7}")
        for r in rows:
            print(f"{r['opencv']:<11} {r['name']:>3} {r['ours']:>10.3f} {r['ours_sigma']:>7.3f} "
                  f"{r['opencv_value']:>10.3f} {r['opencv_sigma']:>7.3f} {r['d_over_combined']:>7.2f}")
        print(f"OpenCV default: fy {cv_default['fy']:.3f} ± {cv_default['sigma']['fy']:.3f}; "
              f"k1 k2 p1 p2 k3 {' '.join(f'{v:.4f}' for v in cv_default['dist'])}")
        print(f"RMS reprojection error (px): ours {ours['rms_px']:.4f}, OpenCV default "
              f"{cv_default['rms_px']:.4f}, OpenCV fx = fy {cv_square['rms_px']:.4f}")
        if corner_stats:
            print(f"OpenCV on our corners: RMS {dict(runs)['our corners']['rms_px']:.4f} px; our corners - "
                  f"OpenCV's: mean ({corner_stats['mean_dx_px']:+.4f}, {corner_stats['mean_dy_px']:+.4f}) px, "
                  f"RMS about it {corner_stats['rms_2d_px']:.4f} px 2-D, max {corner_stats['max_px']:.3f} px")
        for k, v in checks.items():
            print(f"  {k}: {'yes' if v else 'NO'}")
    return 0 if all(checks.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
