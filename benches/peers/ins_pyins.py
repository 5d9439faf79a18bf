#!/usr/bin/env python3
"""The pyins side of ins_vs_pyins.sh: run pyins (python-ins, Nikolay Mayorov) on an
`orient simulate` data set, and compare any KF-GINS navigation file with the truth.

    ins_pyins.py run DIR --out NAV [--summary JSON] [--time-step S] [--init-sd brief|config]
                     [--no-scale]
    ins_pyins.py rms TRUTH NAV [--rate HZ]
    ins_pyins.py table DIR [--side NAME NAV WALL_S NOTE]... [--rate HZ] [--json]
    ins_pyins.py check DIR [--seconds S]

run    reads DIR/imu.txt, DIR/gnss.txt, DIR/truth.nav (and the IMU model and lever arm from
       DIR/config.yaml when it is there), runs pyins' feedback (extended) Kalman filter with
       GNSS position updates, writes the trajectory as a KF-GINS .nav file and prints a JSON
       summary (also to --summary).
rms    prints the position (N, E, D, m) and attitude (roll, pitch, heading, arcsec) RMS of NAV
       against TRUTH as JSON.
table  prints `peer | pos RMS N E D [m] | roll pitch heading RMS [arcsec] | wall time [s]`
       for every --side against DIR/truth.nav.
check  the convention check: pyins' own ideal increments made from truth.nav (pyins.sim)
       against imu.txt (the difference must be the simulated sensor errors alone), and
       pyins' pure strapdown integration of imu.txt against the truth.

Conventions (pyins 1.0.1, read from its source): time in s on one clock, increments
indexed by the end time of their interval with `dt`; NED navigation frame, body
forward-right-down; lat/lon in degrees, altitude up in m; roll, pitch, heading in degrees,
C_nb = Rz(heading) Ry(pitch) Rx(roll) (scipy 'xyz' extrinsic = the KF-GINS ZYX sequence);
heading in (-180, 180]. Gyro/accel noise as root-PSD in SI units. These are orient's too.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

# One BLAS thread: pyins' matrices are 21x21 (42x42 in expm); OpenBLAS's threads only add
# overhead there and, on a busy 2-core machine, made the filter 2-3x slower. Set before numpy
# is imported; an explicit OPENBLAS_NUM_THREADS / OMP_NUM_THREADS in the environment wins.
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402

T_IMPORT0 = time.perf_counter()
import pandas as pd                                          # noqa: E402
import pyins                                                 # noqa: E402
from pyins import (filters, inertial_sensor, measurements,   # noqa: E402
                   sim, strapdown, transform, util)
from pyins.util import LLA_COLS, RPH_COLS, TRAJECTORY_COLS   # noqa: E402
IMPORT_SECONDS = time.perf_counter() - T_IMPORT0

try:
    from importlib.metadata import version as _dist_version
    PYINS_VERSION = _dist_version("python-ins")
except Exception:                                            # pragma: no cover
    PYINS_VERSION = getattr(pyins, "__version__", "?")

DEG_PER_H = math.pi / 180 / 3600          # rad/s
DEG_PER_SQRT_H = math.pi / 180 / 60       # rad/sqrt(s)
MICRO_G = 9.80665e-6                      # m/s^2
MGAL = 1e-5                               # m/s^2
ARCSEC = 3600.0                           # arcsec per degree

# The navigation grade of `orient simulate --grade navigation` (LN-100 class,
# orient_ins::sensors::ImuGrade::NAVIGATION), in KF-GINS config units.
# gbstd/abstd are the in-run Gauss-Markov instability, initbgstd/initbastd the initial sigma
# (turn-on bias and instability combined), as `orient simulate` writes them.
DEFAULT_IMU_NOISE = {
    "arw": [0.001] * 3,                   # deg/sqrt(h)
    "vrw": [0.0006] * 3,                  # m/s/sqrt(h)
    "gbstd": [0.0006] * 3,                # deg/h
    "abstd": [5.0 * MICRO_G / MGAL] * 3,  # mGal (5 ug)
    "gsstd": [1.0] * 3,                   # ppm
    "asstd": [40.0] * 3,                  # ppm
    "corrtime": 1.0,                      # h
    "initbgstd": [math.hypot(0.003, 0.0006)] * 3,               # deg/h
    "initbastd": [math.hypot(25.0, 5.0) * MICRO_G / MGAL] * 3,  # mGal
}
TOP_LEVEL_KEYS = ("initbgstd", "initbastd")
DEFAULT_LEVER_ARM = [0.136, -0.301, -0.184]   # m, forward-right-down, IMU -> antenna
# Initial sigma (the brief of the harness): 1 cm, 1 mm/s, 10 arcsec.
INIT_POS_SD, INIT_VEL_SD, INIT_ATT_SD_DEG = 0.01, 0.001, 10.0 / ARCSEC

WGS84_A = 6378137.0
WGS84_E2 = 6.69437999014e-3


# ----------------------------------------------------------------------------------------
# reading
# ----------------------------------------------------------------------------------------

def read_table(path: str, min_cols: int) -> np.ndarray:
    """Whitespace separated numbers, '#' comments and blank lines skipped."""
    df = pd.read_csv(path, sep=r"\s+", header=None, comment="#", engine="c",
                     skip_blank_lines=True, dtype=np.float64)
    a = df.to_numpy()
    if a.ndim != 2 or a.shape[1] < min_cols or len(a) == 0:
        raise SystemExit(f"{path}: expected at least {min_cols} columns of numbers")
    return a


def read_nav(path: str) -> np.ndarray:
    """KF-GINS navigation file -> columns t, lat, lon, h, vN, vE, vD, roll, pitch, yaw."""
    a = read_table(path, 11)
    return a[:, 1:11]


def parse_config(path: str) -> dict:
    """The KF-GINS YAML subset orient writes: `key: scalar`, `key: [a, b, c]`, one level of
    nested blocks, '#' comments. Returns {key: value} with nested dicts."""
    def value(text: str):
        text = text.strip()
        if text.startswith("[") and text.endswith("]"):
            return [float(x) for x in text[1:-1].split(",") if x.strip()]
        try:
            return float(text)
        except ValueError:
            return text.strip("'\"")

    out: dict = {}
    block = None
    with open(path) as f:
        for raw in f:
            line = raw.split("#", 1)[0].rstrip()
            if not line.strip():
                continue
            indented = line[0] in " \t"
            key, sep, rest = line.strip().partition(":")
            if not sep:
                continue
            if indented and block is not None:
                block[key.strip()] = value(rest)
            elif rest.strip() == "":
                block = out.setdefault(key.strip(), {})
            else:
                block = None
                out[key.strip()] = value(rest)
    return out


def sensor_model(data_dir: str, with_scale: bool, cfg_path: str | None = None):
    """IMU noise model and lever arm: from `cfg_path` (default DIR/config.yaml) when present
    (the file orient reads), else the navigation-grade defaults. Returns (noise dict, lever
    arm, source)."""
    noise = dict(DEFAULT_IMU_NOISE)
    lever = list(DEFAULT_LEVER_ARM)
    source = "built-in LN-100 defaults (no config.yaml)"
    cfg_path = cfg_path or os.path.join(data_dir, "config.yaml")
    if os.path.isfile(cfg_path):
        try:
            cfg = parse_config(cfg_path)
            got = dict(cfg.get("imunoise", {}))
            got.update({k: cfg[k] for k in TOP_LEVEL_KEYS if k in cfg})
            for k in noise:
                if k in got:
                    noise[k] = got[k]
            if isinstance(cfg.get("antlever"), list) and len(cfg["antlever"]) == 3:
                lever = cfg["antlever"]
            missing = [k for k in DEFAULT_IMU_NOISE if k not in got]
            source = os.path.basename(cfg_path) + (f" (defaults for {', '.join(missing)})" if missing else "")
        except Exception as e:                               # malformed: say so, go on
            source = f"built-in defaults (config.yaml unreadable: {e})"
    if not with_scale:
        noise["gsstd"] = [0.0] * 3
        noise["asstd"] = [0.0] * 3
    return noise, lever, source


def initial_sd(data_dir: str, which: str):
    """pyins' initial sigma (one each for position, velocity, level, azimuth; m, m/s, deg):
    'brief' = 1 cm, 1 mm/s, 10 arcsec; 'config' = the largest of config.yaml's
    initposstd / initvelstd / initattstd roll and pitch, and its yaw, as orient uses them."""
    sd = [INIT_POS_SD, INIT_VEL_SD, INIT_ATT_SD_DEG, INIT_ATT_SD_DEG]
    if which == "config":
        path = os.path.join(data_dir, "config.yaml")
        try:
            cfg = parse_config(path)
            sd = [max(cfg["initposstd"]), max(cfg["initvelstd"]), max(cfg["initattstd"][:2]),
                  cfg["initattstd"][2]]
        except (OSError, KeyError, TypeError, ValueError, IndexError) as e:
            raise SystemExit(f"--init-sd config: cannot take initposstd / initvelstd / "
                             f"initattstd from {path}: {e!r}")
    return [float(x) for x in sd]


def estimation_models(noise: dict):
    """pyins EstimationModel for gyros and accelerometers. KF-GINS models biases (and scale
    factors) as first-order Gauss-Markov with correlation time T; pyins has a random constant
    plus a random walk: its initial sigma is initbgstd/initbastd (turn-on and in-run), the
    walk gets the GM's driving intensity gbstd*sqrt(2/T) (same short-term growth); scale
    factors are random constants (diagonal only)."""
    tau = float(noise["corrtime"]) * 3600.0
    v3 = lambda k: np.asarray(noise[k], dtype=float).reshape(3)   # noqa: E731
    gb = v3("gbstd") * DEG_PER_H
    ab = v3("abstd") * MGAL
    gb0 = v3("initbgstd") * DEG_PER_H
    ab0 = v3("initbastd") * MGAL
    gs = v3("gsstd") * 1e-6
    as_ = v3("asstd") * 1e-6
    gyro = inertial_sensor.EstimationModel(
        bias_sd=gb0, noise=v3("arw") * DEG_PER_SQRT_H, bias_walk=gb * math.sqrt(2.0 / tau),
        scale_misal_sd=np.diag(gs) if np.any(gs > 0) else None)
    accel = inertial_sensor.EstimationModel(
        bias_sd=ab0, noise=v3("vrw") / 60.0, bias_walk=ab * math.sqrt(2.0 / tau),
        scale_misal_sd=np.diag(as_) if np.any(as_ > 0) else None)
    return gyro, accel


class PositionNed(measurements.Measurement):
    """pyins.measurements.Position with a per-epoch, per-axis sigma (N, E, D) as in the
    KF-GINS GNSS file; Position itself takes one sigma for all axes. Same z, H otherwise."""

    def __init__(self, data: pd.DataFrame, sd_ned: np.ndarray, imu_to_antenna_b):
        super().__init__(data[LLA_COLS])
        self.imu_to_antenna_b = np.asarray(imu_to_antenna_b, dtype=float)
        self._row = {t: i for i, t in enumerate(data.index)}
        self._lla = data[LLA_COLS].to_numpy()
        self._var = np.asarray(sd_ned, dtype=float) ** 2

    def compute_matrices(self, time, pva, error_model):
        i = self._row.get(time)
        if i is None:
            return None
        z = transform.compute_lla_difference(pva[LLA_COLS].to_numpy(dtype=float), self._lla[i])
        mat_nb = transform.mat_from_rph(pva[RPH_COLS].to_numpy(dtype=float))
        z = z + mat_nb @ self.imu_to_antenna_b
        H = error_model.position_error_jacobian(pva, self.imu_to_antenna_b)
        R = np.diag(self._var[i])
        if not error_model.with_altitude:
            return z[:2], H[:2], R[:2, :2]
        return z, H, R


def increments_from_file(imu: np.ndarray, t0: float) -> pd.DataFrame:
    """KF-GINS increments (time = end of interval) -> pyins Increments. pyins wants one
    "before" sample for increment sensors (its coning/sculling use the previous interval),
    so a zero increment at the initial epoch t0 is put in front, as orient's mechanization
    takes a zero previous increment for its first step."""
    imu = imu[imu[:, 0] > t0 + 1e-9]
    raw = np.vstack([np.r_[t0, np.zeros(6)], imu[:, :7]])
    df = pd.DataFrame(raw[:, 1:], index=pd.Index(raw[:, 0], name="time"),
                      columns=util.GYRO_COLS + util.ACCEL_COLS)
    return strapdown.compute_increments_from_imu(df, "increment")


def initial_pva(truth: np.ndarray) -> pd.Series:
    return pd.Series(truth[0, 1:10], index=TRAJECTORY_COLS, name=float(truth[0, 0]))


def warm_up_numba(pva: pd.Series, increments: pd.DataFrame) -> float:
    """pyins' strapdown kernel is numba-jitted (not cached): compile it before the clock."""
    t = time.perf_counter()
    integ = strapdown.Integrator(pva)
    integ.integrate(increments.iloc[:2])
    integ.predict(increments.iloc[2])
    return time.perf_counter() - t


def write_nav(path: str, t: np.ndarray, traj: np.ndarray, week: int = 0):
    os.makedirs(os.path.dirname(os.path.abspath(path)), exist_ok=True)
    out = np.column_stack([np.full(len(t), week), t, traj])
    tmp = path + ".tmp"
    np.savetxt(tmp, out, fmt=["%d", "%.6f", "%.12f", "%.12f", "%.6f", "%.7f", "%.7f",
                              "%.7f", "%.9f", "%.9f", "%.9f"])
    os.replace(tmp, path)


def cmd_run(args) -> int:
    d = args.dir
    t_start = time.perf_counter()
    imu = read_table(os.path.join(d, "imu.txt"), 7)
    gnss = read_table(os.path.join(d, "gnss.txt"), 7)
    truth_first = read_table_head(os.path.join(d, "truth.nav"))
    t_read = time.perf_counter() - t_start

    noise, lever, source = sensor_model(d, not args.no_scale)
    gyro_model, accel_model = estimation_models(noise)
    pva0 = initial_pva(truth_first)
    increments = increments_from_file(imu, pva0.name)
    jit = warm_up_numba(pva0, increments)
    gnss_df = pd.DataFrame(gnss[:, 1:4], index=gnss[:, 0], columns=LLA_COLS)
    position = PositionNed(gnss_df, gnss[:, 4:7], lever)

    init_sd = initial_sd(d, args.init_sd)

    t_filter = time.perf_counter()
    res = filters.run_feedback_filter(
        pva0, *init_sd, increments,
        gyro_model=gyro_model, accel_model=accel_model, measurements=[position],
        time_step=args.time_step, with_altitude=True)
    t_filter = time.perf_counter() - t_filter

    # pyins 1.0.1 returns the forward EKF only; a later version may add a smoothed trajectory.
    smoothed_keys = [k for k in res.keys() if "smooth" in k.lower() and
                     isinstance(res[k], pd.DataFrame) and "lat" in res[k]]
    if smoothed_keys:
        traj, kind = res[smoothed_keys[0]], f"smoothed ({smoothed_keys[0]})"
    else:
        traj, kind = res.trajectory, "forward EKF (pyins has no smoother)"
    traj = traj[~traj.index.duplicated(keep="last")]
    write_nav(args.out, traj.index.to_numpy(), traj[TRAJECTORY_COLS].to_numpy())
    wall = time.perf_counter() - t_start - jit

    innov = res.innovations.get(PositionNed.__name__)
    summary = {
        "peer": "pyins", "version": PYINS_VERSION, "solution": kind,
        "returned": sorted(res.keys()),
        "wall_seconds": wall, "filter_seconds": t_filter, "read_seconds": t_read,
        "numba_jit_seconds_excluded": jit, "import_seconds_excluded": IMPORT_SECONDS,
        "time_step": args.time_step, "imu_epochs": len(increments),
        "gnss_updates": 0 if innov is None else len(innov),
        "innovation_rms": None if innov is None or len(innov) == 0
        else [float(x) for x in np.sqrt(np.mean(innov.to_numpy() ** 2, axis=0))],
        "initial_sd": {"position_m": init_sd[0], "velocity_m_per_s": init_sd[1],
                       "level_arcsec": init_sd[2] * ARCSEC,
                       "azimuth_arcsec": init_sd[3] * ARCSEC, "from": args.init_sd},
        "sensor_model_source": source, "lever_arm": [float(x) for x in lever],
        "sensor_model": {k: noise[k] for k in noise},
        "states": int(9 + gyro_model.n_states + accel_model.n_states),
        "gyro_bias_deg_per_h": [float(x) / DEG_PER_H for x in
                                 gyro_model.bias],
        "accel_bias_ug": [float(x) / MICRO_G for x in accel_model.bias],
        "nav": os.path.abspath(args.out),
    }
    text = json.dumps(summary)
    if args.summary:
        with open(args.summary, "w") as f:
            f.write(text + "\n")
    print(text)
    return 0


def read_table_head(path: str, n: int = 2) -> np.ndarray:
    """The first n records of a nav file, columns t..yaw."""
    rows = []
    with open(path) as f:
        for line in f:
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            rows.append([float(x) for x in s.split()[1:11]])
            if len(rows) == n:
                break
    return np.asarray(rows)


# ----------------------------------------------------------------------------------------
# comparison with the truth
# ----------------------------------------------------------------------------------------

def wrap180(a):
    return (np.asarray(a) + 180.0) % 360.0 - 180.0


def nav_errors(truth: np.ndarray, nav: np.ndarray, rate: float):
    """Errors of nav against truth at the nav epochs on a `rate` Hz grid (all nav epochs when
    rate <= 0) within the truth's span. Truth is matched by time (1 us) and interpolated
    (positions and velocities linearly, attitude by slerp) where it has no such epoch.
    Returns times, NED position error (m), NED velocity error (m/s), roll/pitch/heading
    error (deg, wrapped to +-180)."""
    t = nav[:, 0]
    keep = (t >= truth[0, 0] - 1e-6) & (t <= truth[-1, 0] + 1e-6)
    if rate > 0:
        k = t * rate
        keep &= np.abs(k - np.round(k)) < 1e-6 * rate + 1e-9
    nav = nav[keep]
    t = nav[:, 0]
    if len(t) == 0:
        raise SystemExit("no common epochs between the solution and the truth")
    tt = truth[:, 0]
    j = np.clip(np.searchsorted(tt, t), 0, len(tt) - 1)
    j0 = np.clip(j - 1, 0, len(tt) - 1)
    near = np.where(np.abs(tt[j] - t) <= np.abs(tt[j0] - t), j, j0)
    exact = np.abs(tt[near] - t) <= 1e-6
    ref = truth[near].copy()
    if not np.all(exact):
        from scipy.spatial.transform import Rotation, Slerp
        m = ~exact
        for c in range(1, 7):
            ref[m, c] = np.interp(t[m], tt, truth[:, c])
        rots = Rotation.from_euler("xyz", truth[:, 7:10], degrees=True)
        ref[m, 7:10] = Slerp(tt, rots)(np.clip(t[m], tt[0], tt[-1])).as_euler("xyz", degrees=True)
    lat = np.deg2rad(ref[:, 1])
    s2 = np.sin(lat) ** 2
    rn = WGS84_A / np.sqrt(1 - WGS84_E2 * s2)              # prime vertical
    rm = rn * (1 - WGS84_E2) / (1 - WGS84_E2 * s2)         # meridian
    h = ref[:, 3]
    dpos = np.column_stack([
        np.deg2rad(nav[:, 1] - ref[:, 1]) * (rm + h),
        np.deg2rad(wrap180(nav[:, 2] - ref[:, 2])) * (rn + h) * np.cos(lat),
        -(nav[:, 3] - ref[:, 3]),
    ])
    dvel = nav[:, 4:7] - ref[:, 4:7]
    datt = wrap180(nav[:, 7:10] - ref[:, 7:10])
    return t, dpos, dvel, datt


def rms_of(truth: np.ndarray, nav: np.ndarray, rate: float) -> dict:
    t, dpos, dvel, datt = nav_errors(truth, nav, rate)
    rms = lambda a: [float(x) for x in np.sqrt(np.mean(a ** 2, axis=0))]   # noqa: E731
    return {
        "epochs": int(len(t)), "from_s": float(t[0]), "to_s": float(t[-1]),
        "pos_rms_ned_m": rms(dpos), "vel_rms_ned_m_per_s": rms(dvel),
        "att_rms_rph_arcsec": [x * ARCSEC for x in rms(datt)],
        "pos_max_ned_m": [float(x) for x in np.max(np.abs(dpos), axis=0)],
        "att_max_rph_arcsec": [float(x) * ARCSEC for x in np.max(np.abs(datt), axis=0)],
    }


def cmd_rms(args) -> int:
    print(json.dumps(rms_of(read_nav(args.truth), read_nav(args.nav), args.rate)))
    return 0


def cmd_table(args) -> int:
    truth = read_nav(os.path.join(args.dir, "truth.nav"))
    rows = []
    status = 0
    for name, nav, wall, note in args.side or []:
        row = {"peer": name, "nav": nav, "note": note}
        try:
            row["wall_seconds"] = float(wall)
        except ValueError:
            row["wall_seconds"] = None
        if nav and os.path.isfile(nav):
            try:
                row.update(rms_of(truth, read_nav(nav), args.rate))
            except (SystemExit, ValueError) as e:
                row["error"] = str(e)
                status = 1
        else:
            row["error"] = note or "no navigation file"
            if not note:
                status = 1
        rows.append(row)
    if args.json:
        print(json.dumps({"data": os.path.abspath(args.dir), "rate_hz": args.rate,
                          "sides": rows}))
        return status
    head = ("peer", "pos RMS N E D [m]", "roll pitch heading RMS [arcsec]", "wall time [s]")
    lines = []
    for r in rows:
        if "pos_rms_ned_m" in r:
            p = " ".join(f"{x:7.4f}" for x in r["pos_rms_ned_m"])
            a = " ".join(f"{x:7.3f}" for x in r["att_rms_rph_arcsec"])
        else:
            p, a = "-", "-"
        w = "-" if r["wall_seconds"] is None else f"{r['wall_seconds']:.1f}"
        lines.append((r["peer"], p, a, w))
    widths = [max(len(x[i]) for x in lines + [head]) for i in range(4)]
    fmt = lambda x: " | ".join(s.ljust(widths[i]) if i == 0 else s.rjust(widths[i])  # noqa: E731
                               for i, s in enumerate(x))
    print(fmt(head))
    print("-+-".join("-" * w for w in widths))
    for x in lines:
        print(fmt(x))
    print()
    for r in rows:
        if "epochs" in r:
            print(f"{r['peer']}: {r['note']}; {r['epochs']} epochs "
                  f"{r['from_s']:.1f}-{r['to_s']:.1f} s"
                  + (f" at {args.rate:g} Hz" if args.rate > 0 else "")
                  + "; vel RMS N E D [mm/s] "
                  + " ".join(f"{1000 * x:.2f}" for x in r["vel_rms_ned_m_per_s"])
                  + "; max |pos| [m] " + " ".join(f"{x:.4f}" for x in r["pos_max_ned_m"])
                  + "; max |att| [arcsec] "
                  + " ".join(f"{x:.2f}" for x in r["att_max_rph_arcsec"]))
        else:
            print(f"{r['peer']}: {r.get('error', r['note'])}")
    return status


# ----------------------------------------------------------------------------------------
# convention check
# ----------------------------------------------------------------------------------------

def cmd_check(args) -> int:
    d = args.dir
    truth = read_nav(os.path.join(d, "truth.nav"))
    imu = read_table(os.path.join(d, "imu.txt"), 7)
    t0 = truth[0, 0]
    truth = truth[truth[:, 0] <= t0 + args.seconds + 1e-9]
    imu = imu[(imu[:, 0] > t0 + 1e-9) & (imu[:, 0] <= truth[-1, 0] + 1e-9)]
    if len(imu) != len(truth) - 1 or np.any(np.abs(imu[:, 0] - truth[1:, 0]) > 1e-6):
        print("check: imu.txt epochs are not those of truth.nav (one per truth interval)")
        return 1
    noise, _, source = sensor_model(d, True)
    # (1) pyins' ideal increments from the truth (its own inverse of the strapdown equations)
    _, ideal = sim.generate_imu(truth[:, 0], truth[:, 1:4], truth[:, 7:10], truth[:, 4:7],
                                "increment")
    diff = imu[:, 1:7] - ideal.to_numpy()[1:]
    dt = np.diff(truth[:, 0])[:, None]
    mean_rate = (diff / dt).mean(axis=0)
    arw = np.asarray(noise["arw"], float) * DEG_PER_SQRT_H
    vrw = np.asarray(noise["vrw"], float) / 60.0
    sd_ratio_g = diff[:, :3].std(axis=0) / (arw * np.sqrt(dt.mean()))
    sd_ratio_a = diff[:, 3:].std(axis=0) / (vrw * np.sqrt(dt.mean()))
    print(f"check over {truth[-1, 0] - t0:.0f} s, model from {source}")
    print("  imu.txt - pyins.sim.generate_imu(truth):")
    print("    mean gyro error [deg/h]  " + " ".join(f"{x:+.4f}" for x in mean_rate[:3] / DEG_PER_H)
          + f"   (bias sigma {noise['gbstd'][0]:g}, + scale x rate, + ARW mean)")
    print("    mean accel error [ug]    " + " ".join(f"{x:+.2f}" for x in mean_rate[3:] / MICRO_G)
          + f"   (bias sigma {noise['abstd'][0] * MGAL / MICRO_G:g}, + {noise['asstd'][0]:g} ppm"
          " scale x specific force)")
    print("    per-sample sd / (ARW sqrt dt)  " + " ".join(f"{x:.3f}" for x in sd_ratio_g))
    print("    per-sample sd / (VRW sqrt dt)  " + " ".join(f"{x:.3f}" for x in sd_ratio_a))
    # (2) pure strapdown of the file's increments from the first truth epoch
    pva0 = initial_pva(truth)
    inc = increments_from_file(imu, t0)
    integ = strapdown.Integrator(pva0)
    integ.integrate(inc)
    tr = integ.trajectory
    nav = np.column_stack([tr.index.to_numpy(), tr[TRAJECTORY_COLS].to_numpy()])
    _, dpos, dvel, datt = nav_errors(truth, nav, 0)
    print("  pyins strapdown of imu.txt (free inertial) vs truth, at the end:")
    print("    position N E D [m]        " + " ".join(f"{x:+.4f}" for x in dpos[-1]))
    print("    velocity N E D [mm/s]     " + " ".join(f"{1000 * x:+.3f}" for x in dvel[-1]))
    print("    roll pitch heading [\"]    " + " ".join(f"{x * ARCSEC:+.3f}" for x in datt[-1]))
    ok = (np.all(np.abs(sd_ratio_g - 1) < 0.1) and np.all(np.abs(sd_ratio_a - 1) < 0.1)
          and np.all(np.abs(datt[-1]) * ARCSEC < 60))
    print("  conventions consistent" if ok else "  MISMATCH: conventions or units differ")
    return 0 if ok else 1


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run pyins on DIR, write a .nav file")
    r.add_argument("dir")
    r.add_argument("--out", required=True)
    r.add_argument("--summary")
    r.add_argument("--time-step", type=float, default=1.0,
                   help="pyins' covariance propagation step (s), default 1.0 (= GNSS rate)")
    r.add_argument("--init-sd", choices=("brief", "config"), default="config",
                   help="initial sigma: config.yaml's initposstd/initvelstd/initattstd "
                        "(config, default) or 1 cm / 1 mm/s / 10 arcsec (brief)")
    r.add_argument("--no-scale", action="store_true",
                   help="do not estimate scale factors (biases only)")
    m = sub.add_parser("rms", help="RMS of a .nav file against a truth .nav file")
    m.add_argument("truth")
    m.add_argument("nav")
    m.add_argument("--rate", type=float, default=10.0,
                   help="compare at the epochs on this grid (Hz); <= 0: every epoch")
    t = sub.add_parser("table", help="the side-by-side table")
    t.add_argument("dir")
    t.add_argument("--side", nargs=4, action="append", metavar=("NAME", "NAV", "WALL", "NOTE"))
    t.add_argument("--rate", type=float, default=10.0)
    t.add_argument("--json", action="store_true")
    c = sub.add_parser("check", help="convention check against pyins' own simulator")
    c.add_argument("dir")
    c.add_argument("--seconds", type=float, default=120.0)
    args = ap.parse_args()
    return {"run": cmd_run, "rms": cmd_rms, "table": cmd_table, "check": cmd_check}[args.cmd](args)


if __name__ == "__main__":
    sys.exit(main())
