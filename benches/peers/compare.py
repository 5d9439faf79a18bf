#!/usr/bin/env python3
"""Run `orient bal` and the Ceres peer (ceres_bal.py) on one BAL file with the same options,
measure each process (wall time, peak RSS), and print the figures side by side.

Normally started by bal_vs_ceres.sh, which prepares the virtual environment and the binary:

    compare.py FILE [--threads N] [--linear-solver sparse-schur|dense-schur] [--repeat K]
                    [--ceres-only] [--formulation colmap|snavely] [--verify] [--json]
                    [--function-tolerance 1e-6] [--gradient-tolerance 1e-10]
                    [--parameter-tolerance 1e-8] [--max-iterations 100]
                    [--ours BIN] [--python PY] [--skip-ours] [--ours-note TEXT]

With --repeat K each side runs K times, alternately (ours, Ceres, Ceres, ours, ours, ...),
and times and peak RSS are the medians over the K runs; costs, iterations and termination
come from the first run, and any run that disagrees is reported.
Peak RSS comes from /usr/bin/time -v when it exists, else from os.wait4() on the child.
Exit status: 0 when every side asked for produced figures, 1 when one did not (ours missing
or failing: Ceres's side is still printed), 2 on a usage error.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
GNU_TIME = os.environ.get("PEERS_GNU_TIME", "/usr/bin/time")   # set to "" to force os.wait4

TIMED = ("wall_seconds", "solve_seconds", "process_seconds", "peak_rss_mib",
         "linear_solver_seconds", "residual_evaluation_seconds", "jacobian_evaluation_seconds",
         "read_seconds", "setup_seconds", "others_cpu_share")
FIXED = ("initial_cost", "final_cost", "iterations", "successful_iterations", "termination",
         "termination_reason", "num_residuals", "num_parameters", "threads", "linear_solver")


# ----------------------------------------------------------------------------------------
# running and measuring one process
# ----------------------------------------------------------------------------------------

def cpu_busy_seconds() -> float | None:
    """System-wide busy CPU time so far (all CPUs), from /proc/stat."""
    try:
        with open("/proc/stat") as f:
            v = [int(x) for x in f.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    idle = v[3] + (v[4] if len(v) > 4 else 0)
    return (sum(v[:8]) - idle) / os.sysconf("SC_CLK_TCK")


def run_measured(cmd: list[str], cwd: str) -> dict:
    """Runs cmd; returns rc, stdout, stderr, elapsed seconds, peak RSS in KiB (or None), and
    the CPU time that other processes used meanwhile (others_cpu_seconds: system-wide busy
    time minus the child's own user+system time; a noise indicator on a shared machine)."""
    res = {"cmd": cmd, "rc": None, "stdout": "", "stderr": "", "elapsed": None,
           "maxrss_kib": None, "error": None}
    use_time = bool(GNU_TIME) and os.access(GNU_TIME, os.X_OK)
    tfile = None
    full = cmd
    if use_time:
        fd, tfile = tempfile.mkstemp(prefix="peers-time-")
        os.close(fd)
        full = [GNU_TIME, "-v", "-o", tfile] + cmd
    out_f = tempfile.TemporaryFile()
    err_f = tempfile.TemporaryFile()
    busy0 = cpu_busy_seconds()
    t0 = time.perf_counter()
    try:
        p = subprocess.Popen(full, cwd=cwd, stdout=out_f, stderr=err_f, stdin=subprocess.DEVNULL)
    except OSError as e:
        res["error"] = f"cannot start {cmd[0]}: {e}"
        if tfile:
            os.unlink(tfile)
        return res
    _, status, ru = os.wait4(p.pid, 0)
    res["elapsed"] = time.perf_counter() - t0
    busy1 = cpu_busy_seconds()
    if busy0 is not None and busy1 is not None:
        res["others_cpu_seconds"] = max(0.0, busy1 - busy0 - ru.ru_utime - ru.ru_stime)
    p.returncode = os.waitstatus_to_exitcode(status)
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
                    elif line.startswith("Command exited with non-zero status"):
                        res["rc"] = int(line.split()[-1])
        finally:
            os.unlink(tfile)
        if res["rc"] is not None and p.returncode != 0 and res["rc"] == 0:
            res["rc"] = p.returncode
        res["rss_source"] = "/usr/bin/time -v"
    else:
        # KiB on Linux. The kernel's figure is max(peak of the program, resident size of the
        # launching process at exec time), so a program smaller than this launcher reads as
        # the launcher's size; rss_floor_kib tells that floor.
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


def tail(text: str, n=12) -> list[str]:
    return text.strip().splitlines()[-n:] if text.strip() else []


def one_run(name: str, cmd: list[str]) -> tuple[dict | None, str | None, list[str]]:
    """(record, None, []) or (None, why, stderr tail)."""
    r = run_measured(cmd, cwd=ROOT)
    if r["error"]:
        return None, r["error"], []
    d = last_json(r["stdout"])
    if r["rc"] != 0 or d is None:
        why = f"exit status {r['rc']}" + (", no JSON object on stdout" if d is None else "")
        return None, why, tail(r["stderr"]) or tail(r["stdout"])
    rec = dict(d)
    rec["process_seconds"] = r["elapsed"]
    rec["peak_rss_mib"] = None if r["maxrss_kib"] is None else r["maxrss_kib"] / 1024.0
    rec["rss_source"] = r.get("rss_source")
    if r.get("others_cpu_seconds") is not None and r["elapsed"]:
        rec["others_cpu_share"] = r["others_cpu_seconds"] / (r["elapsed"] * (os.cpu_count() or 1))
    if r.get("rss_floor_kib") is not None:
        rec["rss_floor_mib"] = r["rss_floor_kib"] / 1024.0
    rec.pop("trace", None)
    return rec, None, []


def summarize(runs: list[dict]) -> dict:
    first = runs[0]
    s = {k: first.get(k) for k in FIXED if k in first}
    for k in ("version", "formulation", "schur_structure", "message", "rss_source",
              "rss_after_imports_mib"):
        if k in first:
            s[k] = first[k]
    for k in TIMED:
        vals = [r[k] for r in runs if isinstance(r.get(k), (int, float))]
        if vals:
            s[k] = statistics.median(vals)
            s[k + "_all"] = vals
    disagree = {}
    for k in ("initial_cost", "final_cost", "iterations", "termination"):
        vals = [r.get(k) for r in runs]
        if any(v != vals[0] for v in vals):
            disagree[k] = vals
    if disagree:
        s["runs_disagree"] = disagree
    s["runs"] = len(runs)
    return s


# ----------------------------------------------------------------------------------------
# printing
# ----------------------------------------------------------------------------------------

def fe(x, d=10):
    return "-" if x is None else f"{x:.{d}e}"


def ff(x, nd=3):
    return "-" if x is None else f"{x:.{nd}f}"


def print_table(rows, header):
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    print("  ".join(h.ljust(w) for h, w in zip(header, widths)))
    print("  ".join("-" * w for w in widths))
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)))


def machine_info() -> dict:
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    return {"cpu": cpu, "cpus": os.cpu_count(), "loadavg_at_start": load,
            "python": platform.python_version(), "kernel": platform.release()}


def sha256(path: str) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("file")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--linear-solver", choices=["sparse-schur", "dense-schur"],
                    default="sparse-schur")
    ap.add_argument("--function-tolerance", default="1e-6")
    ap.add_argument("--gradient-tolerance", default="1e-10")
    ap.add_argument("--parameter-tolerance", default="1e-8")
    ap.add_argument("--max-iterations", default="100")
    ap.add_argument("--repeat", type=int, default=1, help="runs per side; medians are reported")
    ap.add_argument("--ceres-only", action="store_true", help="do not run our binary")
    ap.add_argument("--formulation", choices=["colmap", "snavely", "cxx"], default="colmap",
                    help="how Ceres is given the problem (see README.md); default colmap")
    ap.add_argument("--cxx", default=os.path.join(ROOT, ".venv-peers", "bin", "ceres_bal_cxx"),
                    help="the built ceres_bal.cc (formulation cxx)")
    ap.add_argument("--verify", action="store_true",
                    help="first run ceres_bal.py --verify once (untimed) and print its checks")
    ap.add_argument("--json", action="store_true",
                    help="print one JSON object (all runs, medians, ratios) instead of the table")
    ap.add_argument("--ours", default=os.path.join(ROOT, "target", "release", "orient"))
    ap.add_argument("--python", default=sys.executable, help="Python with pycolmap and pyceres")
    ap.add_argument("--ours-note", default="", help="why our side may be missing (from the build)")
    ap.add_argument("--skip-ours", action="store_true",
                    help="do not run our binary (its build failed); report --ours-note instead")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        ap.error("--repeat must be >= 1")
    if args.threads < 1:
        ap.error("--threads must be >= 1")

    path = os.path.abspath(args.file)
    if not os.path.isfile(path):
        print(f"error: no such file: {args.file}", file=sys.stderr)
        return 2
    common = ["--threads", str(args.threads), "--linear-solver", args.linear_solver,
              "--function-tolerance", args.function_tolerance,
              "--gradient-tolerance", args.gradient_tolerance,
              "--parameter-tolerance", args.parameter_tolerance,
              "--max-iterations", args.max_iterations, "--json"]
    ours_cmd = [args.ours, "bal", path] + common
    if args.formulation == "cxx":
        ceres_cmd = [args.cxx, path] + common
    else:
        ceres_cmd = [args.python, os.path.join(HERE, "ceres_bal.py"), path] + common + \
            ["--formulation", args.formulation]
    info = machine_info()

    verify = None
    if args.verify:
        print("verify: running ceres_bal.py --verify (untimed) ...", file=sys.stderr)
        if args.formulation == "cxx":
            fd, sol = tempfile.mkstemp(prefix="peers-solution-")
            os.close(fd)
            try:
                r = run_measured(ceres_cmd + ["--write-final", sol], cwd=ROOT)
                d = last_json(r["stdout"])
                if d is not None:
                    r = run_measured([args.python, os.path.join(HERE, "ceres_bal.py"), path,
                                      "--check-solution", sol,
                                      "--claimed-initial-cost", repr(d["initial_cost"]),
                                      "--claimed-final-cost", repr(d["final_cost"])], cwd=ROOT)
            finally:
                os.unlink(sol)
        else:
            r = run_measured(ceres_cmd + ["--verify"], cwd=ROOT)
        d = last_json(r["stdout"])   # exit status 3 = a check failed, the JSON is still there
        verify = d.get("verify") if d and "verify" in d else \
            {"failed": [r["error"] or f"exit status {r['rc']}"] + tail(r["stderr"])}

    want_ours = not args.ceres_only
    ours_error = None
    ours_tail: list[str] = []
    if want_ours and args.skip_ours:
        ours_error = "not run: " + (args.ours_note or "skipped")
    elif want_ours and not os.access(args.ours, os.X_OK):
        ours_error = f"binary {args.ours} not found" + \
            (f" ({args.ours_note})" if args.ours_note else "")
    ceres_error = None
    ceres_tail: list[str] = []
    runs = {"orient": [], "ceres": []}
    for k in range(args.repeat):
        order = ["orient", "ceres"] if k % 2 == 0 else ["ceres", "orient"]
        for side in order:
            if side == "orient" and (not want_ours or ours_error):
                continue
            if side == "ceres" and ceres_error:
                continue
            print(f"run {k + 1}/{args.repeat}: {side} ...", file=sys.stderr)
            rec, why, err = one_run(side, ours_cmd if side == "orient" else ceres_cmd)
            if rec is None:
                if side == "orient":
                    ours_error, ours_tail = why, err
                else:
                    ceres_error, ceres_tail = why, err
            else:
                runs[side].append(rec)

    ceres = summarize(runs["ceres"]) if runs["ceres"] else None
    ours = summarize(runs["orient"]) if runs["orient"] else None

    ratios = {}
    rel = None
    if ours and ceres:
        for key in ("wall_seconds", "solve_seconds", "process_seconds", "peak_rss_mib"):
            a, b = ours.get(key), ceres.get(key)
            ratios[key] = a / b if a is not None and b else None
        if ceres.get("final_cost"):
            rel = (ours["final_cost"] - ceres["final_cost"]) / abs(ceres["final_cost"])
    notes = []
    if ours and ceres:
        for key in ("num_residuals", "num_parameters"):
            if ours.get(key) is not None and ceres.get(key) is not None and ours[key] != ceres[key]:
                notes.append(f"problems differ: {key}: ours {ours[key]} vs Ceres {ceres[key]}")
        if ours.get("initial_cost") and ceres.get("initial_cost"):
            ri = abs(ours["initial_cost"] - ceres["initial_cost"]) / abs(ceres["initial_cost"])
            if ri > 1e-9:
                notes.append(f"initial costs differ by {ri:.1e} (relative): not the same model "
                             "or behind-camera rule")

    ok = ceres is not None and (ours is not None or not want_ours) \
        and not (verify is not None and verify.get("failed"))
    if args.json:
        out = {
            "file": path, "sha256": sha256(path),
            "options": {"threads": args.threads, "linear_solver": args.linear_solver,
                        "function_tolerance": float(args.function_tolerance),
                        "gradient_tolerance": float(args.gradient_tolerance),
                        "parameter_tolerance": float(args.parameter_tolerance),
                        "max_iterations": int(args.max_iterations),
                        "initial_trust_region_radius": 1e4, "repeat": args.repeat,
                        "ceres_formulation": args.formulation},
            "machine": info,
            "commands": {"ours": None if not want_ours else ours_cmd, "ceres": ceres_cmd},
            "ceres": ceres, "ceres_runs": runs["ceres"], "ceres_error": ceres_error,
            "ours": ours, "ours_runs": runs["orient"],
            "ours_error": ours_error if want_ours else "not asked (--ceres-only)",
            "ratios_ours_over_ceres": ratios or None,
            "final_cost_rel_diff_ours_vs_ceres": rel,
            "notes": notes,
        }
        if verify is not None:
            out["verify"] = verify
        print(json.dumps(out))
        return 0 if ok else 1

    print(f"BAL file: {path}")
    print(f"options:  threads={args.threads} linear-solver={args.linear_solver} "
          f"function-tol={args.function_tolerance} gradient-tol={args.gradient_tolerance} "
          f"parameter-tol={args.parameter_tolerance} max-iterations={args.max_iterations} "
          f"(LM, initial radius 1e4, behind-camera residuals zeroed)")
    print(f"machine:  {info['cpu']}, {info['cpus']} CPUs, load average at start "
          + (" ".join(f"{x:.2f}" for x in info["loadavg_at_start"])
             if info["loadavg_at_start"] else "-"))
    print(f"repeat:   {args.repeat} run(s) per side, alternating; times and RSS are medians")
    if ceres:
        print(f"ceres:    {ceres.get('version')}, formulation {ceres.get('formulation')}, "
              f"Schur structure {ceres.get('schur_structure')}")
    if ours:
        print(f"ours:     {args.ours}")
    print()
    header = ["side", "final cost", "initial cost", "iters", "termination", "wall s",
              "solve s", "process s", "peak RSS MiB"]
    rows = []
    for name, s in (("orient", ours), ("ceres", ceres)):
        if s is None:
            continue
        rows.append([name, fe(s.get("final_cost")), fe(s.get("initial_cost")),
                     str(s.get("iterations", "-")),
                     str(s.get("termination", "-")) + (f"/{s['termination_reason']}"
                                                       if s.get("termination_reason") else ""),
                     ff(s.get("wall_seconds")), ff(s.get("solve_seconds")),
                     ff(s.get("process_seconds")),
                     ff(s.get("peak_rss_mib"), 1)])
    if rows:
        print_table(rows, header)
    if ours and ceres:
        def rt(key):
            v = ratios.get(key)
            return "-" if v is None else f"{v:.2f}"
        print(f"\nours / Ceres: wall {rt('wall_seconds')}, solve {rt('solve_seconds')}, "
              f"process {rt('process_seconds')}, peak RSS {rt('peak_rss_mib')}  "
              "(< 1: ours is faster / smaller)")
        print(f"final cost, (ours - Ceres) / Ceres: {rel:+.3e}" if rel is not None else "")
    if ceres:
        print(f"\nCeres breakdown (medians): linear solver {ff(ceres.get('linear_solver_seconds'))} s, "
              f"residual evaluation {ff(ceres.get('residual_evaluation_seconds'))} s, "
              f"Jacobian evaluation {ff(ceres.get('jacobian_evaluation_seconds'))} s, "
              f"read {ff(ceres.get('read_seconds'))} s, problem setup "
              f"{ff(ceres.get('setup_seconds'))} s"
              + (f"; RSS after Python imports {ff(ceres.get('rss_after_imports_mib'), 1)} MiB"
                 if ceres.get("rss_after_imports_mib") is not None else ""))
        if ceres.get("formulation") == "colmap":
            print("  (colmap formulation: quaternion poses on a manifold, pose and intrinsics as "
                  "two blocks; an angle-axis solver's iterates differ: on problem-49 the final "
                  "cost by 6.5e-9 relative, on shrink-1800 by 8.1e-7 and 8 vs 9 iterations. "
                  "Judge costs and iterations with --formulation snavely or cxx)")
        if ceres.get("formulation") == "snavely":
            print("  (snavely formulation: residuals and Jacobians are evaluated in Python, so "
                  "Ceres's wall and solve times are not representative; its linear solver "
                  "time is)")
    busy = [(n, max(s["others_cpu_share_all"])) for n, s in (("orient", ours), ("ceres", ceres))
            if s and s.get("others_cpu_share_all")]
    if busy:
        print("other processes' share of the CPUs during the runs (max): "
              + ", ".join(f"{n} {v:.0%}" for n, v in busy)
              + ("  -- the machine was busy, times are suspect" if any(v > 0.1 for _, v in busy)
                 else ""))
    for name, s in (("orient", ours), ("ceres", ceres)):
        if s and s.get("runs_disagree"):
            print(f"note: {name}'s runs disagree: " + "; ".join(
                f"{k}: {', '.join(fe(v) if isinstance(v, float) else str(v) for v in vals)}"
                for k, vals in s["runs_disagree"].items()))
    for n in notes:
        print("warning: " + n)
    print("\nwall s: the solver's own figure (ours and Ceres cxx: whole process; Ceres colmap and "
          "snavely: file read to solution, Python start-up and imports excluded); solve s: the solver proper (Ceres: "
          "Summary::total_time_in_seconds); process s: the whole process as measured here; "
          "peak RSS: " + str((ceres or ours or {}).get("rss_source") or "-")
          + ("" if ceres and ceres.get("formulation") == "cxx" else
             " (Ceres's includes the Python interpreter, numpy and pycolmap)"))
    if verify is not None:
        print("\nverify (numpy, Snavely model):")
        for k, v in verify.items():
            if isinstance(v, dict):
                print(f"  {'OK  ' if v.get('ok') else 'FAIL'} {k}: ceres {v['ceres']:.12e}, "
                      f"numpy {v['numpy']:.12e}, rel diff {v['rel_diff']:.1e}")
            elif isinstance(v, float):
                print(f"  {k}: {v:.10e}" if "cost" in k else f"  {k}: {v}")
            elif k != "failed":
                print(f"  {k}: {v}")
        print("  verify: " + ("FAILED: " + "; ".join(map(str, verify.get("failed") or []))
                              if verify.get("failed") else "all checks passed"))
    if want_ours and ours is None:
        print(f"\norient: FAILED ({ours_error})")
        for line in ours_tail:
            print(f"    {line}")
        print("only Ceres's side is shown")
    if ceres is None:
        print(f"\nceres: FAILED ({ceres_error})")
        for line in ceres_tail:
            print(f"    {line}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
