#!/usr/bin/env python3
"""Run `orient bal` and the Ceres peer (ceres_bal.py) on one BAL file with the same options,
measure each process (wall time, peak RSS), and print the figures side by side.

Normally started by bal_vs_ceres.sh, which prepares the virtual environment and the binary.
Peak RSS comes from /usr/bin/time -v when it exists, else from os.wait4() on the child
(the kernel's per-child rusage, the same figure /usr/bin/time reports).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
GNU_TIME = os.environ.get("PEERS_GNU_TIME", "/usr/bin/time")   # set to "" to force os.wait4


def run_measured(cmd: list[str], cwd: str) -> dict:
    """Runs cmd; returns rc, stdout, stderr, elapsed seconds, peak RSS in KiB (or None)."""
    res = {"cmd": cmd, "rc": None, "stdout": "", "stderr": "", "elapsed": None, "maxrss_kib": None,
           "error": None}
    use_time = bool(GNU_TIME) and os.access(GNU_TIME, os.X_OK)
    tfile = None
    full = cmd
    if use_time:
        fd, tfile = tempfile.mkstemp(prefix="peers-time-")
        os.close(fd)
        full = [GNU_TIME, "-v", "-o", tfile] + cmd
    out_f = tempfile.TemporaryFile()
    err_f = tempfile.TemporaryFile()
    t0 = time.perf_counter()
    try:
        p = subprocess.Popen(full, cwd=cwd, stdout=out_f, stderr=err_f, stdin=subprocess.DEVNULL)
    except OSError as e:
        res["error"] = f"cannot start {cmd[0]}: {e}"
        return res
    _, status, ru = os.wait4(p.pid, 0)
    p.returncode = os.waitstatus_to_exitcode(status)
    res["elapsed"] = time.perf_counter() - t0
    res["rc"] = p.returncode
    out_f.seek(0)
    err_f.seek(0)
    res["stdout"] = out_f.read().decode(errors="replace")
    res["stderr"] = err_f.read().decode(errors="replace")
    if use_time:
        # /usr/bin/time reports the measured command's own exit status and rusage.
        try:
            with open(tfile) as f:
                for line in f:
                    line = line.strip()
                    if line.startswith("Maximum resident set size (kbytes):"):
                        res["maxrss_kib"] = int(line.split(":")[1])
                    elif line.startswith("Exit status:"):
                        res["rc"] = int(line.split(":")[1])
                    elif line.startswith("Command terminated by signal"):
                        res["rc"] = -int(line.split()[-1])
        finally:
            os.unlink(tfile)
        res["rss_source"] = "/usr/bin/time -v"
    else:
        # KiB on Linux. The kernel's figure is max(peak of the program, resident size of the
        # launching process image at exec time), so a program smaller than this Python
        # launcher reads as the launcher's size; rss_floor_kib tells that floor.
        res["maxrss_kib"] = int(ru.ru_maxrss)
        res["rss_source"] = "os.wait4 rusage"
        res["rss_floor_kib"] = launcher_floor_kib()
    return res


_FLOOR = None


def launcher_floor_kib():
    global _FLOOR
    if _FLOOR is None:
        true = shutil.which("true") or "/bin/true"
        p = subprocess.Popen([true], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        _FLOOR = int(os.wait4(p.pid, 0)[2].ru_maxrss)
    return _FLOOR


def fmt_rss(r):
    if r["maxrss_kib"] is None:
        return "-"
    floor = r.get("rss_floor_kib")
    if floor is not None and r["maxrss_kib"] <= floor * 1.05:
        return f"<={r['maxrss_kib'] / 1024:.1f}"
    return f"{r['maxrss_kib'] / 1024:.1f}"


def last_json(text: str) -> dict | None:
    for line in reversed(text.strip().splitlines()):
        line = line.strip()
        if line.startswith("{"):
            try:
                d = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(d, dict) and "final_cost" in d:
                return d
    return None


def fmt_e(x, digits=7):
    return "-" if x is None else f"{x:.{digits - 1}e}"


def fmt_f(x, nd=3):
    return "-" if x is None else f"{x:.{nd}f}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("file")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--linear-solver", choices=["sparse-schur", "dense-schur"], default="sparse-schur")
    ap.add_argument("--ours", default=os.path.join(ROOT, "target", "release", "orient"),
                    help="our binary (default: target/release/orient)")
    ap.add_argument("--python", default=sys.executable,
                    help="Python with pycolmap (default: this interpreter)")
    ap.add_argument("--ours-note", default="", help="why our side may be missing (from the build)")
    ap.add_argument("--skip-ours", action="store_true",
                    help="do not run our binary (the build failed); report --ours-note instead")
    ap.add_argument("--json", action="store_true", help="also print both results as one JSON line")
    ap.add_argument("extra", nargs="*", help="extra options passed to both solvers (after --)")
    args = ap.parse_args(argv)

    path = os.path.abspath(args.file)
    if not os.path.isfile(path):
        print(f"error: no such file: {args.file}", file=sys.stderr)
        return 2
    common = ["--json", "--threads", str(args.threads), "--linear-solver", args.linear_solver]

    rows, failures = [], []

    # ---- ours
    if args.skip_ours:
        failures.append(("orient", "not run: " + (args.ours_note or "skipped"), []))
    elif os.access(args.ours, os.X_OK):
        r = run_measured([args.ours, "bal", path] + common + args.extra, cwd=ROOT)
        d = last_json(r["stdout"]) if r["rc"] == 0 else None
        if d is None:
            why = r["error"] or f"exit status {r['rc']}" + ("" if r["rc"] != 0 else ", no JSON line")
            failures.append(("orient", why, r["stderr"].strip().splitlines()[-8:]))
        else:
            rows.append(("orient", d, r))
    else:
        failures.append(("orient", f"binary {args.ours} not found"
                         + (f" ({args.ours_note})" if args.ours_note else ""), []))

    # ---- Ceres
    r = run_measured([args.python, os.path.join(HERE, "ceres_bal.py"), path] + common + args.extra,
                     cwd=ROOT)
    d = last_json(r["stdout"])
    if d is None:
        why = r["error"] or f"exit status {r['rc']}, no JSON line"
        failures.append(("ceres", why, r["stderr"].strip().splitlines()[-8:]))
    else:
        rows.append(("ceres", d, r))

    ceres = next((d for n, d, _ in rows if n == "ceres"), None)
    ours = next((d for n, d, _ in rows if n == "orient"), None)

    print(f"BAL file: {path}")
    print(f"options:  threads={args.threads} linear-solver={args.linear_solver}"
          + (f" extra={' '.join(args.extra)}" if args.extra else ""))
    for n, d, _ in rows:
        bits = [str(d[k]) for k in ("version",) if d.get(k)]
        if d.get("termination"):
            bits.append(f"termination {d['termination']}")
        print(f"{n}: {'; '.join(bits)}")
    print()
    hdr = ["solver", "threads", "linear solver", "initial cost", "final cost", "final rel. diff",
           "iters", "solve s", "wall s", "process s", "peak RSS MiB"]
    table = []
    for n, d, r in rows:
        rel = None
        if ceres is not None and n != "ceres" and ceres.get("final_cost"):
            rel = (d["final_cost"] - ceres["final_cost"]) / abs(ceres["final_cost"])
        table.append([
            n, str(d.get("threads", args.threads)),
            str(d.get("linear_solver", args.linear_solver)).lower().replace("_", "-"),
            fmt_e(d.get("initial_cost")), fmt_e(d.get("final_cost")),
            "(ref)" if n == "ceres" else ("-" if rel is None else f"{rel:+.2e}"),
            str(d.get("iterations", "-")), fmt_f(d.get("solve_seconds")), fmt_f(d.get("wall_seconds")),
            fmt_f(r["elapsed"]),
            fmt_rss(r)])
    widths = [max(len(h), *(len(row[i]) for row in table)) if table else len(h)
              for i, h in enumerate(hdr)]
    print("  ".join(h.ljust(w) for h, w in zip(hdr, widths)))
    print("  ".join("-" * w for w in widths))
    for row in table:
        print("  ".join(c.ljust(w) for c, w in zip(row, widths)))
    if ours is not None and ceres is not None:
        ratios = []
        for key, label in (("solve_seconds", "solve"), ("wall_seconds", "wall")):
            a, b = ceres.get(key), ours.get(key)
            ratios.append(f"{label} {a / b:.2f}x" if a and b else f"{label} -")
        po = next(r for n, _, r in rows if n == "orient")["elapsed"]
        pc = next(r for n, _, r in rows if n == "ceres")["elapsed"]
        ratios.append(f"process {pc / po:.2f}x" if po else "process -")
        print(f"\nCeres time / our time: {', '.join(ratios)}  (>1 means ours is faster)")
        notes = []
        for key in ("num_residuals", "num_parameters"):
            if ours.get(key) is not None and ceres.get(key) is not None and ours[key] != ceres[key]:
                notes.append(f"{key}: ours {ours[key]} vs Ceres {ceres[key]}")
        if notes:
            print("warning: problems differ: " + "; ".join(notes))
    if rows:
        print(f"\npeak RSS from {rows[0][2].get('rss_source')}"
              + ("; '<=' marks a figure at the launcher's floor (the program is smaller)"
                 if any(fmt_rss(r).startswith("<=") for _, _, r in rows) else "")
              + "; 'process s' is the whole process, 'wall s' the solver's own "
              "file-read-to-finish time")
    for n, why, tail in failures:
        print(f"\n{n}: FAILED ({why})")
        for line in tail:
            print(f"    {line}")
    if args.json:
        print(json.dumps({n: dict(d, process_seconds=r["elapsed"], peak_rss_kib=r["maxrss_kib"])
                          for n, d, r in rows}))
    return 0 if ceres is not None and ours is not None else 1


if __name__ == "__main__":
    sys.exit(main())
