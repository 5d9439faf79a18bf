#!/usr/bin/env bash
# Run `orient ins` and pyins (python-ins) on one simulated IMU + GNSS data set, print both
# position and attitude RMS against the truth side by side.
#
#   benches/peers/ins_vs_pyins.sh [--minutes M] [--seed S] [--out DIR] [--time-step S]
#       [--rate HZ] [--init-sd brief|config] [--check] [--pyins-only] [--json]
#
# Works from any directory. On first use it creates target/peers-venv-ins/ and installs the
# pinned Python packages below into it (PyPI only); then builds target/release/orient with
# cargo, simulates with `orient simulate --minutes M --grade navigation --rate 200 --seed S`
# (defaults 30 and 1) into DIR (default target/peers-ins/mM-sS, made anew), runs
# `orient ins --config DIR/config.yaml --smooth --json` when this build has the subcommand,
# and once more forward only (--states kf-gins), runs pyins' feedback Kalman filter with the
# same IMU model, GNSS sigma and lever arm, and prints
# `peer | pos RMS N E D [m] | roll pitch heading RMS [arcsec] | wall time [s]`.
# --time-step: pyins' covariance propagation step (default 1.0 s); --rate: comparison epochs
# (default 10 Hz; 0 = every epoch of the solution); --init-sd: pyins' initial sigma, config =
# config.yaml's, as orient uses them (default), brief = 1 cm, 1 mm/s, 10 arcsec; --check:
# first run the convention check (pyins' own simulator and strapdown against the data);
# --pyins-only: no orient ins run; --json: one JSON object instead of the table.
# Exit 0 when every side asked for produced figures, 1 when one did not (the other is still
# printed), 2 on a usage error.
# See benches/peers/README.md.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
VENV="$ROOT/target/peers-venv-ins"
export PYTHONDONTWRITEBYTECODE=1   # no __pycache__ in benches/peers
# python-ins 1.0.1 (the latest on PyPI, 2024-02) and its dependencies as resolved for it.
PINS=(python-ins==1.0.1 numpy==2.4.6 scipy==1.17.1 pandas==3.1.2 numba==0.68.1)

usage() {
  sed -n '2,23p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

MINUTES=30
SEED=1
OUT=""
TIME_STEP=1.0
RATE=10
INIT_SD=config
CHECK=0
PYINS_ONLY=0
JSON=0
while [ $# -gt 0 ]; do
  case "$1" in
    --minutes) MINUTES="${2:?}"; shift ;;
    --seed) SEED="${2:?}"; shift ;;
    --out) OUT="${2:?}"; shift ;;
    --time-step) TIME_STEP="${2:?}"; shift ;;
    --rate) RATE="${2:?}"; shift ;;
    --init-sd) INIT_SD="${2:?}"; shift ;;
    --init-sd=*) INIT_SD="${1#*=}" ;;
    --minutes=*) MINUTES="${1#*=}" ;;
    --seed=*) SEED="${1#*=}" ;;
    --out=*) OUT="${1#*=}" ;;
    --time-step=*) TIME_STEP="${1#*=}" ;;
    --rate=*) RATE="${1#*=}" ;;
    --check) CHECK=1 ;;
    --pyins-only) PYINS_ONLY=1 ;;
    --json) JSON=1 ;;
    -h|--help) usage ;;
    *) echo "unknown option: $1" >&2; usage ;;
  esac
  shift
done
[ -n "$OUT" ] || OUT="$ROOT/target/peers-ins/m${MINUTES}-s${SEED}"
mkdir -p "$(dirname "$OUT")"
OUT="$(cd "$(dirname "$OUT")" && pwd)/$(basename "$OUT")"
say() { echo "$@" >&2; }
now() { date +%s.%N; }
elapsed() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.3f", b - a }'; }
# DIR is replaced only when it is empty or an earlier data set.
if [ -e "$OUT" ] && [ -n "$(ls -A "$OUT" 2>/dev/null)" ] && [ ! -f "$OUT/truth.nav" ]; then
  say "$OUT exists and holds no earlier data set (truth.nav): not replaced"
  exit 2
fi

# (a) the Python environment with pyins
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
peer_venv "$VENV" "pyins, numba, pandas, scipy" "${PINS[@]}"
PEER="$HERE/ins_pyins.py"

# (b) our binary: simulate needs it; `orient ins` is only compared from a fresh build
ORIENT="$ROOT/target/release/orient"
BUILD_OK=1
say "building target/release/orient ..."
if ! (cd "$ROOT" && cargo build --release --quiet --bin orient) >"$VENV/.cargo-build.log" 2>&1; then
  BUILD_OK=0
  say "warning: cargo build --release --bin orient failed, see $VENV/.cargo-build.log"
  tail -n 15 "$VENV/.cargo-build.log" >&2 || true
  [ -x "$ORIENT" ] || { say "no target/release/orient to simulate with"; exit 1; }
  say "simulating with the old binary; orient ins is not run"
fi

# (c) the data set
rm -rf "$OUT"
"$ORIENT" simulate --out "$OUT" --minutes "$MINUTES" --grade navigation --rate 200 \
  --seed "$SEED" >&2
[ "$CHECK" = 0 ] || "$PYTHON" "$PEER" check "$OUT" >&2 || say "warning: the convention check failed"

# (d) ours: the RTS-smoothed solution (default error states), and the forward filter alone
# with --states kf-gins (biases and scale factors, the 21 states pyins gets), the like of
# pyins' forward-only EKF. Each run's wall time is the whole process, reading and writing
# navresult.nav / sbet.out / smrmsg.out included.
STATUS=0
ORIENT_SIDES=()
WHY=""
if [ "$PYINS_ONLY" = 1 ]; then
  WHY="not run (--pyins-only)"
elif [ "$BUILD_OK" = 0 ]; then
  WHY="not run: cargo build failed (see $VENV/.cargo-build.log)"
  STATUS=1
elif ! "$ORIENT" ins --help >/dev/null 2>&1; then
  WHY="orient ins: not available in this build"
  say "$WHY"
elif [ ! -f "$OUT/config.yaml" ]; then
  WHY="orient ins: orient simulate wrote no config.yaml"
  say "$WHY"
  STATUS=1
fi
run_orient() {   # NAME SUBDIR NOTE ARGS...
  local name="$1" dir="$OUT/$2" note="$3" t0 rc nav="" f
  shift 3
  mkdir -p "$dir"
  say "running orient ins $* ..."
  t0="$(now)"
  if "$ORIENT" ins --config "$OUT/config.yaml" "$@" --out "$dir" --json \
       >"$dir/summary.json" 2>"$dir/stderr.txt"; then
    local wall
    wall="$(elapsed "$t0")"
    for f in nav.txt navresult.nav; do
      if [ -f "$dir/$f" ]; then nav="$dir/$f"; break; fi
    done
    if [ -n "$nav" ]; then
      note="$note$("$PYTHON" - "$dir/summary.json" <<'EOF' 2>/dev/null || true
import json, sys
s = json.load(open(sys.argv[1])).get("seconds", {})
if s:
    print(" (its own figures: " + ", ".join(f"{k} {v:.2f} s" for k, v in s.items()) + ")")
EOF
)"
      ORIENT_SIDES+=(--side "$name" "$nav" "$wall" "$note")
    else
      ORIENT_SIDES+=(--side "$name" "" "$wall" "orient ins wrote no nav.txt / navresult.nav")
      STATUS=1
    fi
  else
    rc=$?
    ORIENT_SIDES+=(--side "$name" "" "-"
      "orient ins $* failed (exit $rc): $(tail -n 3 "$dir/stderr.txt" | tr '\n' ' ')")
    say "orient ins $* failed (exit $rc), see $dir/stderr.txt"
    STATUS=1
  fi
}
if [ -z "$WHY" ]; then
  run_orient "orient" orient \
    "RTS-smoothed (orient ins --smooth, default states); whole process" --smooth
  run_orient "orient forward" orient-forward \
    "forward filter only (orient ins --states kf-gins: biases + scale factors); whole process" \
    --states kf-gins
else
  ORIENT_SIDES=(--side orient "" "-" "$WHY")
fi

# (e) the peer
say "running pyins ..."
PYINS_NAV=""
PYINS_WALL="-"
PYINS_NAME="pyins"
mkdir -p "$OUT/pyins"
if "$PYTHON" "$PEER" run "$OUT" --out "$OUT/pyins/nav.txt" --summary "$OUT/pyins/summary.json" \
     --time-step "$TIME_STEP" --init-sd "$INIT_SD" >/dev/null 2>"$OUT/pyins/stderr.txt"; then
  PYINS_NAV="$OUT/pyins/nav.txt"
  read -r PYINS_NAME PYINS_WALL PYINS_NOTE < <("$PYTHON" - "$OUT/pyins/summary.json" <<'EOF'
import json, sys
d = json.load(open(sys.argv[1]))
s = d["initial_sd"]
note = (f"{d['solution']}, {d['states']} states, covariance step {d['time_step']:g} s, "
        f"initial sigma {100 * s['position_m']:g} cm / {1000 * s['velocity_m_per_s']:g} mm/s / "
        f"{s['level_arcsec']:g}\" level / {s['azimuth_arcsec']:g}\" azimuth, "
        f"IMU model from {d['sensor_model_source']}; time from reading to the written "
        f"solution (imports {d['import_seconds_excluded']:.1f} s and numba JIT "
        f"{d['numba_jit_seconds_excluded']:.1f} s excluded)")
print(f"pyins-{d['version']}", f"{d['wall_seconds']:.3f}", note)
EOF
)
else
  PYINS_NOTE="pyins failed: $(tail -n 3 "$OUT/pyins/stderr.txt" | tr '\n' ' ')"
  say "$PYINS_NOTE"
  STATUS=1
fi

# (f) both, from this one run
TABLE_ARGS=(table "$OUT" --rate "$RATE"
  --side "$PYINS_NAME" "$PYINS_NAV" "$PYINS_WALL" "$PYINS_NOTE"
  "${ORIENT_SIDES[@]}")
[ "$JSON" = 0 ] || TABLE_ARGS+=(--json)
[ "$JSON" = 1 ] || echo "data: $OUT ($MINUTES min, seed $SEED, navigation grade, 200 Hz IMU, 1 Hz GNSS)"
"$PYTHON" "$PEER" "${TABLE_ARGS[@]}" || STATUS=1
exit "$STATUS"
