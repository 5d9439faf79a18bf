#!/usr/bin/env python3
"""The pyins side of ins_rover_vs_pyins.sh, and the comparison: GNSS outages imposed on a real
rover data set (KF-GINS files + config.yaml, e.g. ../shared/data/rover-utias), pyins'
feedback EKF run on the fixes outside them, and the antenna error of any KF-GINS navigation
file at the withheld fixes.

    ins_rover_pyins.py run DIR --out NAV --outage A:B [--outage A:B]... [--config YAML]
                           [--summary JSON]
    ins_rover_pyins.py table DIR --outage A:B... --side NAME NAV NOTE... [--config YAML] [--json]

run    pyins (python-ins 1.0.1) `filters.run_feedback_filter` from the configuration's initial
       state (initpos/initvel/initatt at its starttime, initposstd/initvelstd/initattstd) with
       the configuration's IMU model (arw, vrw, biases as random constants with initbgstd /
       initbastd plus a walk gbstd*sqrt(2/T): ins_pyins.estimation_models) and lever arm, on
       the GNSS fixes of DIR/gnss_rtk.txt (or --gnss; the configuration --config, default
       DIR/config.yaml) outside the outages (seconds from the
       first IMU epoch at or after starttime, the origin `orient ins --gnss-outage` uses).
table  for each side: the antenna error (solution position + C_nb * lever arm, linearly
       interpolated in time, minus the fix) at the withheld fixes, horizontal RMS and max per
       outage and over all, and the horizontal RMS at the fixes used.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ins_pyins as peer                                     # noqa: E402
from ins_pyins import np, pd, filters, transform              # noqa: E402
from ins_pyins import LLA_COLS, TRAJECTORY_COLS               # noqa: E402


def parse_outage(text: str):
    a, _, b = text.partition(":")
    a, b = float(a), float(b)
    if not a < b:
        raise argparse.ArgumentTypeError(f"outage START:END with START < END, got {text}")
    return a, b


def config_path(args) -> str:
    return args.config or os.path.join(args.dir, "config.yaml")


def load(args):
    """The configuration (--config, default DIR/config.yaml), DIR/imu.txt, the GNSS file (--gnss,
    default DIR/gnss_rtk.txt) and the first IMU epoch at or after starttime."""
    cfg = peer.parse_config(config_path(args))
    imu = peer.read_table(os.path.join(args.dir, "imu.txt"), 7)
    gnss = peer.read_table(os.path.join(args.dir, args.gnss or "gnss_rtk.txt"), 7)
    start = float(cfg["starttime"])
    t0 = float(imu[imu[:, 0] >= start - 1e-9][0, 0])
    return cfg, imu, gnss, t0


def split_fixes(gnss: np.ndarray, t0: float, outages):
    s = gnss[:, 0] - t0
    inside = np.zeros(len(gnss), bool)
    for a, b in outages:
        inside |= (s >= a) & (s < b)
    return gnss[~inside], gnss[inside]


def cmd_run(args) -> int:
    t_start = time.perf_counter()
    cfg, imu, gnss, t0 = load(args)
    used, withheld = split_fixes(gnss, t0, args.outage)
    noise, lever, source = peer.sensor_model(args.dir, False, config_path(args))
    gyro_model, accel_model = peer.estimation_models(noise)
    # config.yaml's initatt is roll, pitch, yaw (deg, ZYX) as pyins' roll, pitch, heading.
    pva0 = pd.Series(list(cfg["initpos"]) + list(cfg["initvel"]) + list(cfg["initatt"]),
                     index=TRAJECTORY_COLS, name=t0)
    increments = peer.increments_from_file(imu, t0)
    jit = peer.warm_up_numba(pva0, increments)
    gnss_df = pd.DataFrame(used[:, 1:4], index=used[:, 0], columns=LLA_COLS)
    position = peer.PositionNed(gnss_df, used[:, 4:7], lever)
    sd = [max(cfg["initposstd"]), max(cfg["initvelstd"]), max(cfg["initattstd"][:2]),
          cfg["initattstd"][2]]
    t_filter = time.perf_counter()
    res = filters.run_feedback_filter(pva0, *sd, increments, gyro_model=gyro_model,
                                      accel_model=accel_model, measurements=[position],
                                      time_step=args.time_step, with_altitude=True)
    t_filter = time.perf_counter() - t_filter
    traj = res.trajectory
    traj = traj[~traj.index.duplicated(keep="last")]
    peer.write_nav(args.out, traj.index.to_numpy(), traj[TRAJECTORY_COLS].to_numpy())
    summary = {"peer": "pyins", "version": peer.PYINS_VERSION,
               "solution": "forward EKF (pyins has no smoother)",
               "sensor_model_source": source, "lever_arm": [float(x) for x in lever],
               "fixes_used": int(len(used)), "fixes_withheld": int(len(withheld)),
               "time_step": args.time_step, "filter_seconds": t_filter,
               "wall_seconds": time.perf_counter() - t_start - jit, "nav": args.out}
    text = json.dumps(summary)
    if args.summary:
        with open(args.summary, "w") as f:
            f.write(text + "\n")
    print(text)
    return 0


def antenna_errors(nav: np.ndarray, fixes: np.ndarray, lever) -> np.ndarray:
    """Antenna position of `nav` (t, lat, lon, h, vN, vE, vD, roll, pitch, heading) at the fix
    times, minus the fixes: N, E, D (m) per fix within the nav's span (others NaN)."""
    t = nav[:, 0]
    out = np.full((len(fixes), 3), np.nan)
    lever = np.asarray(lever, float)
    for i, fx in enumerate(fixes):
        k = np.searchsorted(t, fx[0])
        if k == 0 or k >= len(t):
            if k < len(t) and abs(t[k] - fx[0]) < 1e-9:
                k = max(k, 1)
            else:
                continue
        errs = []
        for j in (k - 1, k):
            mat = transform.mat_from_rph(nav[j, 7:10])
            d = transform.compute_lla_difference(nav[j, 1:4], fx[1:4])
            errs.append(d + mat @ lever)
        u = (fx[0] - t[k - 1]) / (t[k] - t[k - 1]) if t[k] > t[k - 1] else 0.0
        out[i] = (1 - u) * errs[0] + u * errs[1]
    return out


def horizontal(e: np.ndarray):
    h = np.hypot(e[:, 0], e[:, 1])
    h = h[np.isfinite(h)]
    if len(h) == 0:
        return None, None, 0
    return float(np.sqrt(np.mean(h ** 2))), float(np.max(h)), int(len(h))


def cmd_table(args) -> int:
    cfg, _, gnss, t0 = load(args)
    used, withheld = split_fixes(gnss, t0, args.outage)
    _, lever, _ = peer.sensor_model(args.dir, False, config_path(args))
    rows = []
    for name, path, note in args.side or []:
        row = {"peer": name, "nav": path, "note": note}
        if not os.path.isfile(path):
            row["error"] = note or "no navigation file"
            rows.append(row)
            continue
        nav = peer.read_nav(path)
        row["used_fixes"] = dict(zip(("rms_m", "max_m", "n"),
                                     horizontal(antenna_errors(nav, used, lever))))
        e = antenna_errors(nav, withheld, lever)
        row["withheld"] = dict(zip(("rms_m", "max_m", "n"), horizontal(e)))
        per = []
        for a, b in args.outage:
            s = withheld[:, 0] - t0
            m = (s >= a) & (s < b)
            per.append(dict(zip(("rms_m", "max_m", "n"), horizontal(e[m])), outage_s=[a, b]))
        row["per_outage"] = per
        rows.append(row)
    if args.json:
        print(json.dumps({"data": os.path.abspath(args.dir), "t0": t0,
                          "outages_s": args.outage, "sides": rows}))
        return 0
    f = lambda v: "-" if v is None else f"{v:.3f}"                # noqa: E731
    heads = ["peer", "withheld RMS [m]", "max [m]"] + \
        [f"{a:g}-{b:g} s RMS" for a, b in args.outage] + ["used-fix RMS [m]"]
    lines = []
    for r in rows:
        if "withheld" not in r:
            lines.append([r["peer"]] + ["-"] * (len(heads) - 1))
            continue
        lines.append([r["peer"], f(r["withheld"]["rms_m"]), f(r["withheld"]["max_m"])]
                     + [f(p["rms_m"]) for p in r["per_outage"]] + [f(r["used_fixes"]["rms_m"])])
    w = [max(len(x[i]) for x in lines + [heads]) for i in range(len(heads))]
    fmt = lambda x: " | ".join(s.ljust(w[i]) if i == 0 else s.rjust(w[i])  # noqa: E731
                               for i, s in enumerate(x))
    print(fmt(heads))
    print("-+-".join("-" * x for x in w))
    for x in lines:
        print(fmt(x))
    print()
    print(f"{len(withheld)} fixes withheld in {len(args.outage)} outages (s from the first IMU "
          f"epoch {t0:.3f}), {len(used)} used; horizontal antenna error at the fixes")
    for r in rows:
        print(f"{r['peer']}: {r.get('error', r['note'])}")
    by = {r["peer"]: r for r in rows if "withheld" in r}
    if {"pyins", "orient forward", "orient smoothed"} <= by.keys():
        p, fw, sm = (by[k]["withheld"]["rms_m"] for k in
                     ("pyins", "orient forward", "orient smoothed"))
        print(f"orient forward / pyins = {fw / p:.2f} (must be <= 1.5); "
              f"orient smoothed / forward = {sm / fw:.2f} (must be < 1)")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    for name in ("run", "table"):
        p = sub.add_parser(name)
        p.add_argument("dir")
        p.add_argument("--outage", type=parse_outage, action="append", required=True)
        p.add_argument("--gnss", help="GNSS file in DIR (default gnss_rtk.txt)")
        p.add_argument("--config", help="configuration (default DIR/config.yaml): initial "
                       "state, IMU model, lever arm")
    r = sub.choices["run"]
    r.add_argument("--out", required=True)
    r.add_argument("--summary")
    r.add_argument("--time-step", type=float, default=0.1,
                   help="pyins' covariance propagation step (s), default 0.1")
    t = sub.choices["table"]
    t.add_argument("--side", nargs=3, action="append", metavar=("NAME", "NAV", "NOTE"))
    t.add_argument("--json", action="store_true")
    args = ap.parse_args()
    return {"run": cmd_run, "table": cmd_table}[args.cmd](args)


if __name__ == "__main__":
    sys.exit(main())
