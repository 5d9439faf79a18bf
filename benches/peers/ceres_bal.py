#!/usr/bin/env python3
"""Peer harness, Ceres side: solve one BAL problem with Ceres Solver and print its figures.

    ceres_bal.py FILE [--threads N] [--linear-solver sparse-schur|dense-schur]
                      [--formulation colmap|snavely] [--json] [--verify] [--trace]
                      [--function-tolerance 1e-6] [--gradient-tolerance 1e-10]
                      [--parameter-tolerance 1e-8] [--max-iterations 100]

BAL ("Bundle Adjustment in the Large") file: header `num_cameras num_points num_observations`,
then `cam_idx point_idx x y` per observation, then 9 parameters per camera (angle-axis rotation
(3), translation (3), f, k1, k2), then 3 per point.

Snavely model (Ceres's SnavelyReprojectionError): P = R(aa) X + t;  p = -P.xy / P.z;
d = 1 + k1 |p|^2 + k2 |p|^4;  predicted = f d p;  residual = predicted - observed;
cost = 1/2 sum |r|^2.  Behind-camera rule (both sides): where -P.z < DBL_EPSILON the two
residuals and their Jacobian rows are zero; re-decided at every evaluation.

Two ways of handing the problem to Ceres (--formulation):

colmap (default; the timed one). pycolmap's own C++ bundle adjuster builds the ceres::Problem
  from a pycolmap.Reconstruction (one RADIAL camera per BAL camera, trivial rig and frame per
  image); everything is evaluated in C++ by Ceres 2.2.0 inside pycolmap:
  * points: 3-vectors, free (Ceres eliminates them: ordering 7776,98 on problem-49);
  * poses: cam_from_world 7-vectors (Eigen quaternion x,y,z,w + translation) with
    ProductManifold(EigenQuaternionManifold, R^3), tangent size 6;
  * intrinsics: RADIAL [f, cx, cy, k1, k2], SubsetManifold holding cx = cy = 0 constant
    (refine_principal_point = False), so f, k1, k2 are refined;
  * cost: COLMAP's ReprojErrorCost for RADIAL, trivial loss; no gauge fixed.
  Convention change BAL -> COLMAP (camera looks along +z, x = X/Z): R' = diag(1,-1,-1) R,
  t' = diag(1,-1,-1) t, observation (x, -y). COLMAP's residual is then the Snavely residual
  with its y component negated, so the cost is the same function. COLMAP's behind-camera rule
  (RadialCameraModel::ImgFromCam is false when w = (R'X + t').z < DBL_EPSILON, and the cost
  then sets both residuals, hence their Jacobian rows, to zero) is exactly ours, since
  w = -P.z. Solver options are passed through unchanged (auto solver selection off, COLMAP's
  "1 thread below 50000 residuals" rule off).
  What differs from ours: the rotation is a quaternion on its manifold (Ceres steps in a
  3-dimensional tangent space, Plus = Exp(delta) * q), not an angle-axis vector updated
  additively in R^3; and each camera is two f-blocks (pose 6 + intrinsics 3, Schur structure
  2,3,d) instead of one 9-block (2,3,9). Same cost function, same minimum, but LM's damped
  steps are not invariant under that change of variables, so the iterates, the iteration
  count and the last digits of the final cost may differ from an angle-axis solver.

snavely (exact formulation, slow). A pyceres.Problem (Ceres 2.2.0 inside the pyceres wheel)
  with one Python CostFunction per observation on a 9-vector camera block (angle-axis, t, f,
  k1, k2; plain R^9, no manifold) and a 3-vector point block: Schur structure 2,3,9, exactly
  our parametrization, with analytic Jacobians (d(R X)/d(aa) = -R [X]x J_r(aa)).
  Use it to compare iterates, iteration counts and final costs; its evaluation times are
  Python's (tens of seconds), its linear solver time is Ceres's own.

--verify checks, with numpy, the initial cost of the Snavely model with and without the
behind-camera zeroing (problem-49: 8.508021e+05 with its 31 behind-camera observations
zeroed, 8.509125e+05 without), that Ceres's initial cost equals the zeroed one, that the
cost of the parameters Ceres returns equals its final cost, and (snavely) the Jacobian
against central differences. It exits 3 when a check fails.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import resource
import sys
import time

import numpy as np

DBL_EPS = float(np.finfo(np.float64).eps)   # 2.220446049250313e-16 = DBL_EPSILON

LINEAR_SOLVERS = {"sparse-schur": "SPARSE_SCHUR", "dense-schur": "DENSE_SCHUR"}


def rss_mib() -> float:
    """Peak RSS of this process so far (ru_maxrss is KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


# ----------------------------------------------------------------------------------------
# BAL reading and the reference (numpy) model
# ----------------------------------------------------------------------------------------

class Bal:
    def __init__(self, path: str):
        with open(path, "rb") as f:
            tok = f.read().split()
        nc, npt, nobs = int(tok[0]), int(tok[1]), int(tok[2])
        need = 4 * nobs + 9 * nc + 3 * npt
        if len(tok) - 3 < need:
            raise ValueError(f"{path}: expected {need} numbers after the header, found {len(tok) - 3}")
        body = np.array(tok[3: 3 + need], dtype=np.float64)
        obs = body[: 4 * nobs].reshape(nobs, 4)
        self.num_cameras, self.num_points, self.num_observations = nc, npt, nobs
        self.cam_idx = obs[:, 0].astype(np.int64)
        self.pt_idx = obs[:, 1].astype(np.int64)
        self.xy = obs[:, 2:4].copy()
        o = 4 * nobs
        self.cameras = body[o: o + 9 * nc].reshape(nc, 9).copy()
        o += 9 * nc
        self.points = body[o: o + 3 * npt].reshape(npt, 3).copy()
        if nobs and (self.cam_idx.min() < 0 or self.cam_idx.max() >= nc
                     or self.pt_idx.min() < 0 or self.pt_idx.max() >= npt):
            raise ValueError(f"{path}: observation index out of range")


def angle_axis_rotate(aa: np.ndarray, X: np.ndarray) -> np.ndarray:
    """Row-wise R(aa) X, the formula of ceres::AngleAxisRotatePoint (first order below
    theta^2 = DBL_EPSILON)."""
    th2 = (aa * aa).sum(1)
    big = th2 > DBL_EPS
    out = X + np.cross(aa, X)                                   # small-angle branch
    if big.any():
        th = np.sqrt(th2[big])[:, None]
        w = aa[big] / th
        x = X[big]
        c, s = np.cos(th), np.sin(th)
        out[big] = x * c + np.cross(w, x) * s + w * ((w * x).sum(1, keepdims=True) * (1 - c))
    return out


def snavely_residuals(bal: Bal, cameras=None, points=None):
    """Residuals (n,2) of the Snavely model (no zeroing) and the camera-frame P.z (n,)."""
    cameras = bal.cameras if cameras is None else cameras
    points = bal.points if points is None else points
    c = bal.cam_idx
    P = angle_axis_rotate(cameras[c, 0:3], points[bal.pt_idx]) + cameras[c, 3:6]
    with np.errstate(divide="ignore", invalid="ignore"):
        p = -P[:, :2] / P[:, 2:3]
    r2 = (p * p).sum(1)
    d = 1.0 + cameras[c, 7] * r2 + cameras[c, 8] * r2 * r2
    pred = cameras[c, 6:7] * d[:, None] * p
    return pred - bal.xy, P[:, 2]


def snavely_costs(bal: Bal, cameras=None, points=None):
    """(cost with the behind-camera zeroing, cost without it, number zeroed)."""
    res, pz = snavely_residuals(bal, cameras, points)
    behind = -pz < DBL_EPS
    keep = ~behind
    zeroed = 0.5 * float((res[keep] ** 2).sum())
    allc = 0.5 * float((res ** 2).sum()) if np.isfinite(res).all() else float("nan")
    return zeroed, allc, int(behind.sum())


# ----------------------------------------------------------------------------------------
# BAL <-> COLMAP conversion (the colmap formulation)
# ----------------------------------------------------------------------------------------

def aa_to_quat_wxyz(aa: np.ndarray) -> np.ndarray:
    th = float(np.linalg.norm(aa))
    s_over = 0.5 if th < 1e-12 else math.sin(0.5 * th) / th    # sin(th/2)/th
    return np.array([math.cos(0.5 * th), *(s_over * aa)])


def quat_wxyz_to_aa(q: np.ndarray) -> np.ndarray:
    q = q / np.linalg.norm(q)
    if q[0] < 0:
        q = -q
    s = float(np.linalg.norm(q[1:]))
    if s < 1e-300:
        return 2.0 * q[1:]
    th = 2.0 * math.atan2(s, q[0])
    return q[1:] * (th / s)


def bal_to_colmap_pose(aa: np.ndarray, t: np.ndarray):
    """BAL (angle-axis, t) -> COLMAP cam_from_world (quaternion x,y,z,w; t'), with
    R' = F R, t' = F t, F = diag(1,-1,-1) = rotation by pi about x = quaternion (w=0, 1,0,0).
    q' = (0,1,0,0) * q(aa): w' = -v_x, v' = (c, -v_z, v_y)."""
    c, vx, vy, vz = aa_to_quat_wxyz(aa)
    q = np.array([c, -vz, vy, -vx])             # x, y, z, w
    return q / np.linalg.norm(q), np.array([t[0], -t[1], -t[2]])


def colmap_to_bal_camera(q_xyzw: np.ndarray, t: np.ndarray, intr: np.ndarray) -> np.ndarray:
    """Inverse of bal_to_colmap_pose, plus f, k1, k2 from RADIAL [f, cx, cy, k1, k2]:
    q(aa) = (0,1,0,0)^-1 * q' = (0,-1,0,0) * q'."""
    x, y, z, w = q_xyzw
    # (0,-1,0,0) * (w, x, y, z): w'' = x, v'' = (-w, z, -y)... derived from F^-1 = F.
    qb = np.array([x, -w, z, -y])               # w, x, y, z of q(aa) (up to sign)
    aa = quat_wxyz_to_aa(qb)
    return np.concatenate([aa, [t[0], -t[1], -t[2]], [intr[0], intr[3], intr[4]]])


def build_reconstruction(pycolmap, bal: Bal):
    rec = pycolmap.Reconstruction()
    ext = float(np.abs(bal.xy).max()) if bal.num_observations else 1.0
    size = max(2, int(math.ceil(2 * ext)) + 2)   # bookkeeping only, never in the cost
    order = np.argsort(bal.cam_idx, kind="stable")
    counts = np.bincount(bal.cam_idx, minlength=bal.num_cameras)
    starts = np.concatenate([[0], np.cumsum(counts)])
    local_idx = np.empty(bal.num_observations, dtype=np.int64)   # point2D_idx in its image
    for j in range(bal.num_cameras):
        sel = order[starts[j]: starts[j + 1]]
        local_idx[sel] = np.arange(sel.size)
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
        rec.add_image_with_trivial_frame(
            img, pycolmap.Rigid3d(rotation=pycolmap.Rotation3d(q), translation=t))
    pt_order = np.argsort(bal.pt_idx, kind="stable")
    pcounts = np.bincount(bal.pt_idx, minlength=bal.num_points)
    pstarts = np.concatenate([[0], np.cumsum(pcounts)])
    point_ids = np.empty(bal.num_points, dtype=np.int64)
    cam1 = (bal.cam_idx + 1).tolist()
    loc = local_idx.tolist()
    for i in range(bal.num_points):
        track = pycolmap.Track()
        for o in pt_order[pstarts[i]: pstarts[i + 1]].tolist():
            track.add_element(cam1[o], loc[o])
        point_ids[i] = rec.add_point3D(bal.points[i], track)
    return rec, point_ids


def read_back_bal(rec, bal: Bal, point_ids):
    """The solved reconstruction as BAL cameras (n,9) and points (m,3)."""
    cams = np.empty((bal.num_cameras, 9))
    for j in range(bal.num_cameras):
        cfw = rec.images[j + 1].cam_from_world()
        cams[j] = colmap_to_bal_camera(np.asarray(cfw.rotation.quat), np.asarray(cfw.translation),
                                       np.asarray(rec.cameras[j + 1].params))
    pts = np.stack([np.asarray(rec.points3D[int(pid)].xyz) for pid in point_ids])
    cx_cy = max(float(np.abs(np.asarray(rec.cameras[j + 1].params)[1:3]).max())
                for j in range(bal.num_cameras))
    return cams, pts, cx_cy


def solve_colmap(args, bal: Bal, t_wall0: float):
    import pycolmap
    import pycolmap.pyceres as pc

    t_read = time.perf_counter()
    rec, point_ids = build_reconstruction(pycolmap, bal)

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
    ce.solver_options = solver_options(pc, args)
    opts.ceres = ce

    config = pycolmap.BundleAdjustmentConfig()   # no gauge fixed (none is asked for)
    for j in range(bal.num_cameras):
        config.add_image(j + 1)

    adjuster = pycolmap.create_default_ceres_bundle_adjuster(opts, config, rec)
    t_setup = time.perf_counter()
    s = adjuster.solve().ceres_summary
    t_end = time.perf_counter()
    times = {"read_seconds": t_read - t_wall0, "setup_seconds": t_setup - t_read,
             "wall_seconds": t_end - t_wall0}

    def final_state():
        cams, pts, cx_cy = read_back_bal(rec, bal, point_ids)
        return cams, pts, {"max_abs_cx_cy_final": cx_cy}

    return s, times, final_state, "pycolmap " + pycolmap.__version__, None


# ----------------------------------------------------------------------------------------
# The exact formulation: pyceres.Problem with a Python Snavely cost
# ----------------------------------------------------------------------------------------

def snavely_eval(cam, X, ox, oy, want_jac):
    """Residual (2) and, if asked, Jacobians (2x9 and 2x3, row-major lists) of the Snavely
    model with the behind-camera zeroing. Pure Python floats (called once per block)."""
    a0, a1, a2, t0, t1, t2, f, k1, k2 = cam
    x0, x1, x2 = X
    th2 = a0 * a0 + a1 * a1 + a2 * a2
    if th2 > DBL_EPS:
        th = math.sqrt(th2)
        ct, st = math.cos(th), math.sin(th)
        w0, w1, w2 = a0 / th, a1 / th, a2 / th
        oc = 1.0 - ct
        # R = ct I + st [w]x + (1-ct) w w^T
        r00 = ct + oc * w0 * w0; r01 = oc * w0 * w1 - st * w2; r02 = oc * w0 * w2 + st * w1
        r10 = oc * w1 * w0 + st * w2; r11 = ct + oc * w1 * w1; r12 = oc * w1 * w2 - st * w0
        r20 = oc * w2 * w0 - st * w1; r21 = oc * w2 * w1 + st * w0; r22 = ct + oc * w2 * w2
        # as ceres::AngleAxisRotatePoint: X ct + (w x X) st + w (w.X)(1-ct)
        tmp = (w0 * x0 + w1 * x1 + w2 * x2) * oc
        P0 = x0 * ct + (w1 * x2 - w2 * x1) * st + w0 * tmp + t0
        P1 = x1 * ct + (w2 * x0 - w0 * x2) * st + w1 * tmp + t1
        P2 = x2 * ct + (w0 * x1 - w1 * x0) * st + w2 * tmp + t2
        # right Jacobian J_r = I - (1-ct)/th^2 [a]x + (th-st)/th^3 [a]x^2
        A = oc / th2
        B = (th - st) / (th2 * th)
    else:
        r00, r01, r02 = 1.0, -a2, a1
        r10, r11, r12 = a2, 1.0, -a0
        r20, r21, r22 = -a1, a0, 1.0
        P0 = x0 + a1 * x2 - a2 * x1 + t0
        P1 = x1 + a2 * x0 - a0 * x2 + t1
        P2 = x2 + a0 * x1 - a1 * x0 + t2
        A = 0.5
        B = 1.0 / 6.0
    if -P2 < DBL_EPS:
        return (0.0, 0.0), ([0.0] * 18, [0.0] * 6) if want_jac else None
    iz = 1.0 / P2
    px = -P0 * iz
    py = -P1 * iz
    r2 = px * px + py * py
    d = 1.0 + r2 * (k1 + k2 * r2)
    res = (f * d * px - ox, f * d * py - oy)
    if not want_jac:
        return res, None
    # d pred / d p = f (d I + p (dd/dp)^T), dd/dp = 2 (k1 + 2 k2 r2) p
    g = 2.0 * (k1 + 2.0 * k2 * r2)
    m00 = f * (d + px * g * px); m01 = f * px * g * py
    m10 = f * py * g * px; m11 = f * (d + py * g * py)
    # d p / d P = (1/P2) [[-1, 0, -px], [0, -1, -py]]  (p = -P.xy/P.z)
    n00 = -m00 * iz; n01 = -m01 * iz; n02 = -(m00 * px + m01 * py) * iz
    n10 = -m10 * iz; n11 = -m11 * iz; n12 = -(m10 * px + m11 * py) * iz
    # J_point = N R (2x3)
    jx = [n00 * r00 + n01 * r10 + n02 * r20, n00 * r01 + n01 * r11 + n02 * r21,
          n00 * r02 + n01 * r12 + n02 * r22,
          n10 * r00 + n11 * r10 + n12 * r20, n10 * r01 + n11 * r11 + n12 * r21,
          n10 * r02 + n11 * r12 + n12 * r22]
    # d P / d aa = -R [X]x J_r;  J_aa = -(J_point [X]x) J_r
    # C = J_point [X]x, [X]x = [[0,-x2,x1],[x2,0,-x0],[-x1,x0,0]]
    c00 = jx[1] * x2 - jx[2] * x1; c01 = -jx[0] * x2 + jx[2] * x0; c02 = jx[0] * x1 - jx[1] * x0
    c10 = jx[4] * x2 - jx[5] * x1; c11 = -jx[3] * x2 + jx[5] * x0; c12 = jx[3] * x1 - jx[4] * x0
    # J_r = I - A [a]x + B [a]x^2, [a]x^2 = a a^T - th2 I
    j00 = 1.0 + B * (a0 * a0 - th2); j01 = A * a2 + B * a0 * a1; j02 = -A * a1 + B * a0 * a2
    j10 = -A * a2 + B * a1 * a0; j11 = 1.0 + B * (a1 * a1 - th2); j12 = A * a0 + B * a1 * a2
    j20 = A * a1 + B * a2 * a0; j21 = -A * a0 + B * a2 * a1; j22 = 1.0 + B * (a2 * a2 - th2)
    dpx, dpy = d * px, d * py
    jc = [-(c00 * j00 + c01 * j10 + c02 * j20), -(c00 * j01 + c01 * j11 + c02 * j21),
          -(c00 * j02 + c01 * j12 + c02 * j22), n00, n01, n02, dpx, f * r2 * px, f * r2 * r2 * px,
          -(c10 * j00 + c11 * j10 + c12 * j20), -(c10 * j01 + c11 * j11 + c12 * j21),
          -(c10 * j02 + c11 * j12 + c12 * j22), n10, n11, n12, dpy, f * r2 * py, f * r2 * r2 * py]
    return res, (jc, jx)


def make_cost_class(pyceres):
    class SnavelyBehindZero(pyceres.CostFunction):
        __slots__ = ("ox", "oy")

        def __init__(self, ox, oy):
            super().__init__()
            self.set_num_residuals(2)
            self.set_parameter_block_sizes([9, 3])
            self.ox, self.oy = ox, oy

        def Evaluate(self, parameters, residuals, jacobians):
            res, jac = snavely_eval(parameters[0].tolist(), parameters[1].tolist(),
                                    self.ox, self.oy, jacobians is not None)
            residuals[0], residuals[1] = res
            if jac is not None:
                if jacobians[0] is not None and jacobians[0].size:
                    jacobians[0][:] = jac[0]
                if jacobians[1] is not None and jacobians[1].size:
                    jacobians[1][:] = jac[1]
            return True

    return SnavelyBehindZero


def solve_snavely(args, bal: Bal, t_wall0: float):
    import pyceres

    t_read = time.perf_counter()
    Cost = make_cost_class(pyceres)
    cams = bal.cameras.copy()       # Ceres works on these rows in place
    pts = bal.points.copy()
    cam_rows = [cams[j] for j in range(bal.num_cameras)]
    pt_rows = [pts[i] for i in range(bal.num_points)]
    prob = pyceres.Problem()
    keep = []                       # the Python cost objects must outlive the solve
    ci, pi, xy = bal.cam_idx.tolist(), bal.pt_idx.tolist(), bal.xy.tolist()
    for o in range(bal.num_observations):
        cf = Cost(xy[o][0], xy[o][1])
        keep.append(cf)
        prob.add_residual_block(cf, None, [cam_rows[ci[o]], pt_rows[pi[o]]])
    so = solver_options(pyceres, args)
    trace = []
    if args.trace:
        class Trace(pyceres.IterationCallback):
            def __call__(self, it):
                trace.append({"iteration": it.iteration, "cost": it.cost,
                              "cost_change": it.cost_change, "successful": it.step_is_successful,
                              "trust_region_radius": it.trust_region_radius,
                              "gradient_max_norm": it.gradient_max_norm,
                              "step_norm": it.step_norm,
                              "relative_decrease": it.relative_decrease})
                return pyceres.CallbackReturnType.SOLVER_CONTINUE
        so.callbacks = [Trace()]
        so.update_state_every_iteration = False
    s = pyceres.SolverSummary()
    t_setup = time.perf_counter()
    pyceres.solve(so, prob, s)
    t_end = time.perf_counter()
    times = {"read_seconds": t_read - t_wall0, "setup_seconds": t_setup - t_read,
             "wall_seconds": t_end - t_wall0}
    del keep

    def final_state():
        return cams, pts, {}

    return s, times, final_state, f"pyceres {getattr(pyceres, '__version__', '?')}", trace


def solver_options(pc, args):
    so = pc.SolverOptions()          # Ceres's own defaults (not COLMAP's BA defaults) ...
    so.minimizer_type = pc.MinimizerType.TRUST_REGION
    so.trust_region_strategy_type = pc.TrustRegionStrategyType.LEVENBERG_MARQUARDT
    so.linear_solver_type = getattr(pc.LinearSolverType, LINEAR_SOLVERS[args.linear_solver])
    so.num_threads = args.threads
    so.function_tolerance = args.function_tolerance
    so.gradient_tolerance = args.gradient_tolerance
    so.parameter_tolerance = args.parameter_tolerance
    so.max_num_iterations = args.max_iterations
    so.initial_trust_region_radius = 1e4   # ... spelled out where they matter
    so.max_trust_region_radius = 1e16
    so.min_lm_diagonal = 1e-6
    so.max_lm_diagonal = 1e32
    so.min_relative_decrease = 1e-3
    so.jacobi_scaling = True
    so.use_nonmonotonic_steps = False
    so.use_inner_iterations = False
    so.minimizer_progress_to_stdout = False
    so.logging_type = pc.LoggingType.SILENT
    return so


# ----------------------------------------------------------------------------------------
# checks
# ----------------------------------------------------------------------------------------

def check_jacobian(bal: Bal, n=200, seed=1):
    """Largest relative difference between snavely_eval's Jacobian and central differences
    over n observations (excluding behind-camera ones)."""
    rng = np.random.default_rng(seed)
    worst = 0.0
    idx = rng.choice(bal.num_observations, size=min(n, bal.num_observations), replace=False)
    for o in idx:
        cam = bal.cameras[bal.cam_idx[o]].astype(float)
        X = bal.points[bal.pt_idx[o]].astype(float)
        ox, oy = bal.xy[o]
        (r0, r1), jac = snavely_eval(cam.tolist(), X.tolist(), ox, oy, True)
        if r0 == 0.0 and r1 == 0.0:
            continue
        Jc = np.array(jac[0]).reshape(2, 9)
        Jx = np.array(jac[1]).reshape(2, 3)
        for J, base, k in ((Jc, cam, 9), (Jx, X, 3)):
            num = np.empty((2, k))
            for q in range(k):
                h = 1e-6 * max(1.0, abs(base[q]))
                up, dn = base.copy(), base.copy()
                up[q] += h
                dn[q] -= h
                if k == 9:
                    ru = snavely_eval(up.tolist(), X.tolist(), ox, oy, False)[0]
                    rd = snavely_eval(dn.tolist(), X.tolist(), ox, oy, False)[0]
                else:
                    ru = snavely_eval(cam.tolist(), up.tolist(), ox, oy, False)[0]
                    rd = snavely_eval(cam.tolist(), dn.tolist(), ox, oy, False)[0]
                num[:, q] = (np.array(ru) - np.array(rd)) / (2 * h)
            scale = max(1.0, float(np.abs(num).max()))
            worst = max(worst, float(np.abs(J - num).max()) / scale)
    return worst


def verify_block(bal: Bal, initial_cost, final_cost, cams_f, pts_f, extra=None):
    """The --verify checks; returns (dict, list of failed check names)."""
    z0, a0, nb0 = snavely_costs(bal)
    z1, _, nb1 = snavely_costs(bal, cams_f, pts_f)
    v = {"numpy_initial_cost_zeroed": z0, "numpy_initial_cost_all": a0,
         "behind_camera_initial": nb0, "numpy_final_cost_zeroed": z1,
         "behind_camera_final": nb1, **(extra or {})}
    failed = []
    for name, a, b, tol in (
            ("ceres initial cost == numpy zeroed Snavely cost", initial_cost, z0, 1e-10),
            ("ceres final cost == numpy cost of the returned parameters", final_cost, z1, 1e-9)):
        # relative, except near a zero cost (e.g. an exactly solvable toy problem), where it
        # is relative to the initial cost
        rel = abs(a - b) / max(abs(b), 1e-12 * abs(z0), 1e-300)
        v[name] = {"ceres": a, "numpy": b, "rel_diff": rel, "ok": rel <= tol}
        if rel > tol:
            failed.append(name)
    return v, failed


def check_solution(args) -> int:
    bal = Bal(args.file)
    with open(args.check_solution, "rb") as f:
        sol = np.array(f.read().split(), dtype=np.float64)
    nc, npt = bal.num_cameras, bal.num_points
    if sol.size != 9 * nc + 3 * npt:
        print(f"{args.check_solution}: expected {9 * nc + 3 * npt} numbers, found {sol.size}",
              file=sys.stderr)
        return 2
    v, failed = verify_block(bal, args.claimed_initial_cost, args.claimed_final_cost,
                             sol[: 9 * nc].reshape(nc, 9), sol[9 * nc:].reshape(npt, 3))
    v["failed"] = failed
    print(json.dumps({"final_cost": args.claimed_final_cost, "verify": v}))
    return 3 if failed else 0


def ceres_version(summary) -> str:
    m = re.search(r"Solver Summary \(v (\d+\.\d+\.\d+)", summary.FullReport())
    return m.group(1) if m else "unknown"


def enum_name(v) -> str:
    return str(v).split(".")[-1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("file")
    ap.add_argument("--json", action="store_true", help="print one JSON line")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--linear-solver", choices=sorted(LINEAR_SOLVERS), default="sparse-schur")
    ap.add_argument("--formulation", choices=["colmap", "snavely"], default="colmap")
    ap.add_argument("--function-tolerance", type=float, default=1e-6)
    ap.add_argument("--gradient-tolerance", type=float, default=1e-10)
    ap.add_argument("--parameter-tolerance", type=float, default=1e-8)
    ap.add_argument("--max-iterations", type=int, default=100)
    ap.add_argument("--verify", action="store_true",
                    help="numpy checks of the initial and final costs (see the module doc)")
    ap.add_argument("--trace", action="store_true",
                    help="per-iteration costs (snavely formulation only)")
    ap.add_argument("--check-solution", metavar="PATH",
                    help="do not solve: run the --verify checks on a solution written by "
                         "ceres_bal_cxx --write-final PATH, against --claimed-initial-cost and "
                         "--claimed-final-cost")
    ap.add_argument("--claimed-initial-cost", type=float)
    ap.add_argument("--claimed-final-cost", type=float)
    args = ap.parse_args(argv)
    if args.threads < 1:
        ap.error("--threads must be >= 1")
    if args.check_solution:
        return check_solution(args)

    # imported before the clock starts: wall = file read .. solution, as for a native binary
    if args.formulation == "colmap":
        import pycolmap  # noqa: F401
        import pycolmap.pyceres  # noqa: F401
    else:
        import pyceres  # noqa: F401
    rss_base = rss_mib()

    t_wall0 = time.perf_counter()
    bal = Bal(args.file)
    solve = solve_colmap if args.formulation == "colmap" else solve_snavely
    s, times, final_state, via, trace = solve(args, bal, t_wall0)
    rss_peak = rss_mib()

    term = enum_name(s.termination_type)
    reason = next((r for key, r in (("Function tolerance", "function_tolerance"),
                                    ("Gradient tolerance", "gradient_tolerance"),
                                    ("Parameter tolerance", "parameter_tolerance"),
                                    ("Maximum number of iterations", "max_iterations"))
                   if s.message.startswith(key)), None)
    out = {
        "solver": "ceres",
        "formulation": args.formulation,
        "version": f"ceres {ceres_version(s)} via {via}",
        "file": os.path.basename(args.file),
        "initial_cost": s.initial_cost,
        "final_cost": s.final_cost,
        # Ceres counts iteration 0 (the initial evaluation) as a successful step:
        # iterations = successful + unsuccessful = number of LM steps tried + 1.
        "iterations": s.num_successful_steps + s.num_unsuccessful_steps,
        "successful_iterations": s.num_successful_steps,
        "termination": term,
        "termination_reason": reason,
        "message": s.message,
        "wall_seconds": times["wall_seconds"],
        "solve_seconds": s.total_time_in_seconds,
        "read_seconds": times["read_seconds"],
        "setup_seconds": times["setup_seconds"],
        "preprocessor_seconds": s.preprocessor_time_in_seconds,
        "linear_solver_seconds": s.linear_solver_time_in_seconds,
        "residual_evaluation_seconds": s.residual_evaluation_time_in_seconds,
        "jacobian_evaluation_seconds": s.jacobian_evaluation_time_in_seconds,
        "num_linear_solves": s.num_linear_solves,
        "num_residual_evaluations": s.num_residual_evaluations,
        "num_jacobian_evaluations": s.num_jacobian_evaluations,
        "threads": s.num_threads_used,
        "linear_solver": enum_name(s.linear_solver_type_used),
        "schur_structure": s.schur_structure_used,
        "num_residuals": s.num_residuals,
        "num_parameters": s.num_effective_parameters,
        "options": {"function_tolerance": args.function_tolerance,
                    "gradient_tolerance": args.gradient_tolerance,
                    "parameter_tolerance": args.parameter_tolerance,
                    "max_num_iterations": args.max_iterations,
                    "initial_trust_region_radius": 1e4, "num_threads": args.threads},
        "rss_after_imports_mib": rss_base,
        "self_peak_rss_mib": rss_peak,
    }
    if trace:
        out["trace"] = trace

    failed = []
    if args.verify:
        cams_f, pts_f, extra = final_state()
        v, failed = verify_block(bal, s.initial_cost, s.final_cost, cams_f, pts_f, extra)
        if args.formulation == "snavely":
            v["jacobian_max_rel_error_vs_central_differences"] = check_jacobian(bal)
            if v["jacobian_max_rel_error_vs_central_differences"] > 1e-5:
                failed.append("analytic Jacobian differs from central differences")
        v["failed"] = failed
        out["verify"] = v

    if args.json:
        print(json.dumps(out))
    else:
        print(s.FullReport())
        for k, val in out.items():
            if k in ("trace", "verify", "options"):
                continue
            print(f"{k:28s} {val:.10e}" if isinstance(val, float) and "cost" in k
                  else f"{k:28s} {val}")
        if trace:
            print("\niter  cost               cost_change       ok  radius")
            for t in trace:
                print(f"{t['iteration']:4d}  {t['cost']:.10e}  {t['cost_change']:+.6e}  "
                      f"{'y' if t['successful'] else 'n'}   {t['trust_region_radius']:.3e}")
        if args.verify:
            v = out["verify"]
            print("\nverify (numpy, Snavely model in BAL's frame):")
            print(f"  initial cost, behind-camera obs zeroed  {v['numpy_initial_cost_zeroed']:.10e}"
                  f"  ({v['behind_camera_initial']} obs with -P.z < DBL_EPSILON)")
            print(f"  initial cost, all observations          {v['numpy_initial_cost_all']:.10e}")
            print(f"  final cost of returned parameters       {v['numpy_final_cost_zeroed']:.10e}"
                  f"  ({v['behind_camera_final']} behind)")
            for k, val in v.items():
                if isinstance(val, dict):
                    print(f"  {'OK  ' if val['ok'] else 'FAIL'} {k}: ceres {val['ceres']:.12e}, "
                          f"numpy {val['numpy']:.12e}, rel diff {val['rel_diff']:.1e}")
                elif k not in ("numpy_initial_cost_zeroed", "numpy_initial_cost_all",
                               "behind_camera_initial", "numpy_final_cost_zeroed",
                               "behind_camera_final", "failed"):
                    print(f"  {k}: {val}")
            print("  verify: " + ("FAILED: " + "; ".join(failed) if failed else "all checks passed"))
    if failed:
        return 3
    return 0 if term in ("CONVERGENCE", "NO_CONVERGENCE") else 1


if __name__ == "__main__":
    sys.exit(main())
