#!/usr/bin/env python3
"""Peer harness: solve a BAL problem with Ceres, through pycolmap's C++ bundle adjuster.

BAL ("Bundle Adjustment in the Large") file: header `num_cameras num_points num_observations`,
then `cam_idx point_idx x y` per observation, then 9 parameters per camera (angle-axis rotation
(3), translation (3), f, k1, k2), then 3 per point.

Snavely model: P = R(aa) X + t;  p = -P / P.z;  d = 1 + k1 |p|^2 + k2 |p|^4;
predicted = f d p;  residual = predicted - observed;  cost = 1/2 sum |r|^2.

How the problem is handed to Ceres
----------------------------------
pycolmap's C++ reprojection cost for a variable pose takes one 7-vector block
(Eigen quaternion x,y,z,w + translation), and needs a product manifold (EigenQuaternion x
Euclidean(3)) on it. PyPI's pyceres 2.6 binds no ProductManifold, and its Python `Manifold`
trampoline cannot override Plus/PlusJacobian, so a pyceres.Problem built by hand cannot
give that block a correct manifold. Instead the BAL scene is loaded into a
pycolmap.Reconstruction (one RADIAL camera per BAL camera, trivial rig/frame per image) and
pycolmap's own `create_default_ceres_bundle_adjuster` builds the ceres::Problem in C++:
  * points: 3-vectors, free;
  * poses: rig_from_world 7-vectors with ProductManifold(EigenQuaternionManifold, R^3);
  * intrinsics: RADIAL params [f, cx, cy, k1, k2] with SubsetManifold holding cx, cy (= 0)
    constant (refine_principal_point = False), so only f, k1, k2 are refined;
  * cost: COLMAP's ReprojErrorCost for RADIAL (C++; autodiff functor, or the analytic
    variant where the model has one), trivial loss; no gauge fixed.
It is then solved by that bundle adjuster's ceres::Solve (Ceres 2.2.0 inside pycolmap) with
the solver options below passed through unchanged (auto solver selection off, COLMAP's
"1 thread below 50000 residuals" rule off). The Schur ordering is left to Ceres (automatic:
it eliminates the points). pyceres (the PyPI package) is used only for the optional
`--verify` cross-check, which evaluates the initial cost with a hand-built pyceres.Problem
of pycolmap.cost_functions.ReprojErrorCost blocks.

Convention change BAL -> COLMAP (camera looks along +z, x = X/Z): R' = diag(1,-1,-1) R,
t' = diag(1,-1,-1) t, observation (x, -y). Then COLMAP's residual equals the Snavely one
with its y component negated, so the cost is the same, except for COLMAP's
behind-camera rule: RadialCameraModel::ImgFromCam returns false when the camera-frame depth
w = (R' X + t').z < DBL_EPSILON (2.220446049250313e-16), and the cost functor then sets both
residuals to 0 (so, being a constant, their Jacobian rows are 0 too); this is re-decided at
every evaluation.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import sys
import time

import numpy as np

DBL_EPS = float(np.finfo(np.float64).eps)

LINEAR_SOLVERS = {"sparse-schur": "SPARSE_SCHUR", "dense-schur": "DENSE_SCHUR"}


# ----------------------------------------------------------------------------------------
# BAL reading and the reference (numpy) model
# ----------------------------------------------------------------------------------------

class Bal:
    def __init__(self, path: str):
        with open(path, "rb") as f:
            tok = f.read().split()
        nc, npt, nobs = int(tok[0]), int(tok[1]), int(tok[2])
        body = np.array(tok[3:], dtype=np.float64)
        need = 4 * nobs + 9 * nc + 3 * npt
        if body.size < need:
            raise ValueError(f"{path}: expected {need} numbers after the header, found {body.size}")
        obs = body[: 4 * nobs].reshape(nobs, 4)
        self.num_cameras, self.num_points, self.num_observations = nc, npt, nobs
        self.cam_idx = obs[:, 0].astype(np.int64)
        self.pt_idx = obs[:, 1].astype(np.int64)
        self.xy = obs[:, 2:4].copy()
        o = 4 * nobs
        self.cameras = body[o: o + 9 * nc].reshape(nc, 9).copy()
        o += 9 * nc
        self.points = body[o: o + 3 * npt].reshape(npt, 3).copy()
        if self.cam_idx.min() < 0 or self.cam_idx.max() >= nc or self.pt_idx.min() < 0 \
                or self.pt_idx.max() >= npt:
            raise ValueError(f"{path}: observation index out of range")


def rodrigues(aa: np.ndarray) -> np.ndarray:
    """Angle-axis (n,3) -> rotation matrices (n,3,3)."""
    theta = np.linalg.norm(aa, axis=1)
    out = np.empty((aa.shape[0], 3, 3))
    for i, (w, th) in enumerate(zip(aa, theta)):
        if th < 1e-12:
            k = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
            out[i] = np.eye(3) + k
        else:
            a = w / th
            k = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
            out[i] = np.eye(3) + math.sin(th) * k + (1 - math.cos(th)) * (k @ k)
    return out


def snavely_residuals(bal: Bal, cameras=None, points=None):
    """Returns (residuals (n,2), depth P.z (n,)) of the Snavely model."""
    cameras = bal.cameras if cameras is None else cameras
    points = bal.points if points is None else points
    R = rodrigues(cameras[:, 0:3])
    c = bal.cam_idx
    P = np.einsum("nij,nj->ni", R[c], points[bal.pt_idx]) + cameras[c, 3:6]
    p = -P[:, :2] / P[:, 2:3]
    r2 = (p * p).sum(1)
    d = 1.0 + cameras[c, 7] * r2 + cameras[c, 8] * r2 * r2
    pred = cameras[c, 6:7] * d[:, None] * p
    return pred - bal.xy, P[:, 2]


def cost_from(res: np.ndarray, mask=None) -> float:
    if mask is not None:
        res = res[mask]
    return 0.5 * float((res * res).sum())


def bal_to_colmap_pose(aa: np.ndarray, t: np.ndarray):
    """BAL camera (angle-axis, t) -> COLMAP cam_from_world (quat xyzw, t') with
    R' = diag(1,-1,-1) R, t' = diag(1,-1,-1) t.  diag(1,-1,-1) is the rotation by pi about x,
    quaternion (x,y,z,w) = (1,0,0,0); q' = (1,0,0,0) * q(aa)."""
    th = float(np.linalg.norm(aa))
    c = math.cos(0.5 * th)
    s_over = 0.5 if th < 1e-12 else math.sin(0.5 * th) / th   # sin(th/2)/th
    v = s_over * aa                                              # vector part of q(aa)
    q = np.array([c, -v[2], v[1], -v[0]])                        # xyzw
    q /= np.linalg.norm(q)
    return q, np.array([t[0], -t[1], -t[2]])


def quat_xyzw_to_matrix(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def colmap_model_cost(bal: Bal, quats, trans, intr, points):
    """Cost of the COLMAP-convention problem, evaluated in numpy exactly as
    ReprojErrorCostFunctor<RadialCameraModel> does (including the behind-camera zeroing).
    Returns (cost, number of zeroed observations)."""
    R = np.stack([quat_xyzw_to_matrix(q) for q in quats])
    c = bal.cam_idx
    Pc = np.einsum("nij,nj->ni", R[c], points[bal.pt_idx]) + trans[c]
    w = Pc[:, 2]
    ok = w >= DBL_EPS
    wz = np.where(ok, w, 1.0)
    uu, vv = Pc[:, 0] / wz, Pc[:, 1] / wz
    r2 = uu * uu + vv * vv
    f, cx, cy, k1, k2 = (intr[c, i] for i in range(5))
    radial = k1 * r2 + k2 * r2 * r2
    x = f * (uu + uu * radial) + cx
    y = f * (vv + vv * radial) + cy
    obs = np.stack([bal.xy[:, 0], -bal.xy[:, 1]], 1)
    res = np.stack([x, y], 1) - obs
    res[~ok] = 0.0
    return 0.5 * float((res * res).sum()), int((~ok).sum())


# ----------------------------------------------------------------------------------------
# Ceres via pycolmap
# ----------------------------------------------------------------------------------------

def build_reconstruction(pycolmap, bal: Bal):
    rec = pycolmap.Reconstruction()
    ext = float(np.abs(bal.xy).max()) if bal.num_observations else 1.0
    size = max(2, int(math.ceil(2 * ext)) + 2)   # only used for bookkeeping, never in the cost
    order = np.argsort(bal.cam_idx, kind="stable")
    counts = np.bincount(bal.cam_idx, minlength=bal.num_cameras)
    starts = np.concatenate([[0], np.cumsum(counts)])
    # point2D_idx of each observation inside its image
    local_idx = np.empty(bal.num_observations, dtype=np.int64)
    for j in range(bal.num_cameras):
        sel = order[starts[j]: starts[j + 1]]
        local_idx[sel] = np.arange(sel.size)
    quats, trans = [], []
    for j in range(bal.num_cameras):
        f, k1, k2 = bal.cameras[j, 6:9]
        cam = pycolmap.Camera(camera_id=j + 1, model=pycolmap.CameraModelId.RADIAL,
                              width=size, height=size,
                              params=np.array([f, 0.0, 0.0, k1, k2]))
        rec.add_camera_with_trivial_rig(cam)
        sel = order[starts[j]: starts[j + 1]]
        kp = np.stack([bal.xy[sel, 0], -bal.xy[sel, 1]], 1)
        img = pycolmap.Image(name=f"cam{j}", keypoints=kp, camera_id=j + 1, image_id=j + 1)
        q, t = bal_to_colmap_pose(bal.cameras[j, 0:3], bal.cameras[j, 3:6])
        quats.append(q)
        trans.append(t)
        rec.add_image_with_trivial_frame(
            img, pycolmap.Rigid3d(rotation=pycolmap.Rotation3d(q), translation=t))
    pt_order = np.argsort(bal.pt_idx, kind="stable")
    pcounts = np.bincount(bal.pt_idx, minlength=bal.num_points)
    pstarts = np.concatenate([[0], np.cumsum(pcounts)])
    point_ids = np.empty(bal.num_points, dtype=np.int64)
    for i in range(bal.num_points):
        sel = pt_order[pstarts[i]: pstarts[i + 1]]
        track = pycolmap.Track()
        for o in sel:
            track.add_element(int(bal.cam_idx[o]) + 1, int(local_idx[o]))
        point_ids[i] = rec.add_point3D(bal.points[i], track)
    return rec, np.array(quats), np.array(trans), point_ids


def read_back(rec, bal: Bal, point_ids):
    quats = np.empty((bal.num_cameras, 4))
    trans = np.empty((bal.num_cameras, 3))
    intr = np.empty((bal.num_cameras, 5))
    for j in range(bal.num_cameras):
        cfw = rec.images[j + 1].cam_from_world()
        quats[j] = np.asarray(cfw.rotation.quat)
        trans[j] = np.asarray(cfw.translation)
        intr[j] = np.asarray(rec.cameras[j + 1].params)
    pts = np.stack([np.asarray(rec.points3D[int(pid)].xyz) for pid in point_ids])
    return quats, trans, intr, pts


def verify_with_pyceres(pycolmap, bal, quats, trans, intr, points):
    """Initial cost from a hand-built pyceres.Problem of pycolmap.cost_functions blocks."""
    import pyceres
    import pycolmap.cost_functions as cf
    prob = pyceres.Problem()
    poses = [np.concatenate([quats[j], trans[j]]) for j in range(bal.num_cameras)]
    cams = [intr[j].copy() for j in range(bal.num_cameras)]
    pts = [points[i].copy() for i in range(bal.num_points)]
    model = pycolmap.CameraModelId.RADIAL
    for o in range(bal.num_observations):
        j, i = int(bal.cam_idx[o]), int(bal.pt_idx[o])
        cost = cf.ReprojErrorCost(model, np.array([bal.xy[o, 0], -bal.xy[o, 1]]))
        prob.add_residual_block(cost, None, [pts[i], poses[j], cams[j]])
    r = np.asarray(prob.evaluate_residuals())
    return 0.5 * float(r @ r)


def ceres_version(summary) -> str:
    """'2.2.0-eigen-(3.5.0)-...' from the first line of FullReport (the Ceres inside pycolmap)."""
    m = re.search(r"Solver Summary \(v (\d+\.\d+\.\d+)", summary.FullReport())
    return m.group(1) if m else "unknown"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("file")
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--linear-solver", choices=sorted(LINEAR_SOLVERS), default="sparse-schur")
    ap.add_argument("--function-tolerance", type=float, default=1e-6)
    ap.add_argument("--gradient-tolerance", type=float, default=1e-10)
    ap.add_argument("--parameter-tolerance", type=float, default=1e-8)
    ap.add_argument("--max-iterations", type=int, default=100)
    ap.add_argument("--verify", action="store_true",
                    help="also check the initial cost against numpy and a hand-built pyceres problem")
    args = ap.parse_args(argv)

    import pycolmap            # imported before the clock starts: wall = file read .. finish
    import pycolmap.pyceres as pc

    t_wall0 = time.perf_counter()
    bal = Bal(args.file)
    rec, q0, t0, point_ids = build_reconstruction(pycolmap, bal)

    opts = pycolmap.BundleAdjustmentOptions()
    opts.backend = pycolmap.BundleAdjustmentBackend.CERES
    opts.refine_focal_length = True
    opts.refine_principal_point = False
    opts.refine_extra_params = True
    opts.refine_points3D = True
    opts.refine_rig_from_world = True
    opts.min_track_length = 0
    opts.print_summary = False
    ce = opts.ceres
    ce.loss_function_type = pycolmap.LossFunctionType.TRIVIAL
    ce.use_gpu = False
    ce.auto_select_solver_type = False
    ce.min_num_residuals_for_cpu_multi_threading = 0
    so = pc.SolverOptions()   # Ceres's own defaults, not COLMAP's BA defaults
    so.minimizer_type = pc.MinimizerType.TRUST_REGION
    so.trust_region_strategy_type = pc.TrustRegionStrategyType.LEVENBERG_MARQUARDT
    so.linear_solver_type = getattr(pc.LinearSolverType, LINEAR_SOLVERS[args.linear_solver])
    so.num_threads = args.threads
    so.function_tolerance = args.function_tolerance
    so.gradient_tolerance = args.gradient_tolerance
    so.parameter_tolerance = args.parameter_tolerance
    so.max_num_iterations = args.max_iterations
    so.minimizer_progress_to_stdout = False
    so.logging_type = pc.LoggingType.SILENT
    ce.solver_options = so
    opts.ceres = ce

    config = pycolmap.BundleAdjustmentConfig()
    for j in range(bal.num_cameras):
        config.add_image(j + 1)

    adjuster = pycolmap.create_default_ceres_bundle_adjuster(opts, config, rec)
    ba_summary = adjuster.solve()
    s = ba_summary.ceres_summary
    t_wall1 = time.perf_counter()

    extra = {}
    if args.verify:
        res, z = snavely_residuals(bal)
        extra["snavely_initial_cost_all"] = cost_from(res)
        extra["behind_camera_initial"] = int((z >= 0).sum())
        intr0 = np.column_stack([bal.cameras[:, 6], np.zeros(bal.num_cameras),
                                 np.zeros(bal.num_cameras), bal.cameras[:, 7], bal.cameras[:, 8]])
        c0, nz0 = colmap_model_cost(bal, q0, t0, intr0, bal.points)
        extra["numpy_colmap_initial_cost"] = c0
        extra["numpy_colmap_zeroed_initial"] = nz0
        extra["pyceres_initial_cost"] = verify_with_pyceres(pycolmap, bal, q0, t0, intr0,
                                                            bal.points)
        qf, tf, intrf, ptsf = read_back(rec, bal, point_ids)
        cf_, nzf = colmap_model_cost(bal, qf, tf, intrf, ptsf)
        extra["numpy_colmap_final_cost"] = cf_
        extra["numpy_colmap_zeroed_final"] = nzf
        extra["max_abs_cx_cy_final"] = float(np.abs(intrf[:, 1:3]).max())

    out = {
        "solver": "ceres",
        "version": f"ceres {ceres_version(s)} via pycolmap {pycolmap.__version__}",
        "file": os.path.basename(args.file),
        "initial_cost": s.initial_cost,
        "final_cost": s.final_cost,
        "iterations": s.num_successful_steps + s.num_unsuccessful_steps,
        "successful_iterations": s.num_successful_steps,
        "termination": str(s.termination_type).split(".")[-1],
        "solve_seconds": s.total_time_in_seconds,
        "wall_seconds": t_wall1 - t_wall0,
        "threads": s.num_threads_used,
        "linear_solver": str(s.linear_solver_type_used).split(".")[-1],
        "num_residuals": s.num_residuals,
        "num_parameters": s.num_effective_parameters,
        "schur_structure": s.schur_structure_used,
        "message": s.message,
    }
    out.update(extra)
    if args.json:
        print(json.dumps(out))
    else:
        print(s.FullReport())
        for k, v in out.items():
            print(f"{k:28s} {v}")
    return 0 if str(s.termination_type).split(".")[-1] in ("CONVERGENCE", "NO_CONVERGENCE") else 1


if __name__ == "__main__":
    sys.exit(main())
