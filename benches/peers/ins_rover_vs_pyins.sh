#!/usr/bin/env bash
# GNSS outages on real rover data: `orient ins` (forward and smoothed) and pyins (python-ins)
# on the same files with the same fixes withheld; the horizontal antenna error at the withheld
# fixes printed side by side.
#
#   benches/peers/ins_rover_vs_pyins.sh [--data DIR] [--config YAML] [--outage A:B]...
#       [--out DIR] [--json] [-- ORIENT_INS_ARGS...]
#
# DIR (default ../shared/data/rover-utias beside the repository, or $ORIENT_SHARED_DATA/
# rover-utias) holds config.yaml, imu.txt and the GNSS file; the outages (s from the first IMU
# epoch processed, as `orient ins --gnss-outage` counts them; default 60:85 150:175 260:285,
# 25 s each while the rover moves at 0.3-0.4 m/s) are given to both sides, and so is the
# configuration (--config, default DIR/config.yaml; e.g. docs/examples/rover-utias.yaml, the
# tuned MEMS noise with non-holonomic constraints, which pyins does not have); arguments after
# -- go to both orient ins runs (e.g. -- --nhc). On first use it
# creates target/peers-venv-ins/ (the pins of ins_vs_pyins.sh, PyPI only), builds
# target/release/orient, runs `orient ins --config DIR/config.yaml --gnss-outage ...` once
# forward and once with --smooth, runs pyins' feedback EKF (ins_rover_pyins.py run; pyins has
# no smoother) and prints `peer | withheld RMS | max | per outage | used-fix RMS` and the two
# ratios the issue asks for (forward / pyins <= 1.5, smoothed / forward < 1). Results go to
# --out (default target/peers-ins-rover). Exit 0 when every side produced figures, 1 otherwise,
# 2 on a usage error. See benches/peers/README.md.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
VENV="$ROOT/target/peers-venv-ins"
export PYTHONDONTWRITEBYTECODE=1
PINS=(python-ins==1.0.1 numpy==2.4.6 scipy==1.17.1 pandas==3.1.2 numba==0.68.1)

usage() { sed -n '2,22p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }

DATA="${ORIENT_SHARED_DATA:-$ROOT/../shared/data}/rover-utias"
OUT="$ROOT/target/peers-ins-rover"
OUTAGES=()
JSON=0
CONFIG=""
EXTRA=()
while [ $# -gt 0 ]; do
  case "$1" in
    --data) DATA="${2:?}"; shift ;;
    --outage) OUTAGES+=("${2:?}"); shift ;;
    --out) OUT="${2:?}"; shift ;;
    --config) CONFIG="${2:?}"; shift ;;
    --json) JSON=1 ;;
    --) shift; EXTRA=("$@"); break ;;
    -h|--help) usage ;;
    *) echo "unknown option: $1" >&2; usage ;;
  esac
  shift
done
[ ${#OUTAGES[@]} -gt 0 ] || OUTAGES=(60:85 150:175 260:285)
say() { echo "$@" >&2; }
[ -n "$CONFIG" ] || CONFIG="$DATA/config.yaml"
[ -f "$CONFIG" ] || { say "$CONFIG not found"; exit 2; }
CONFIG="$(cd "$(dirname "$CONFIG")" && pwd)/$(basename "$CONFIG")"

source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
peer_venv "$VENV" "pyins, numba, pandas, scipy" "${PINS[@]}"
PEER="$HERE/ins_rover_pyins.py"
ORIENT="$ROOT/target/release/orient"

say "building target/release/orient ..."
(cd "$ROOT" && cargo build --release --quiet --bin orient) >"$VENV/.cargo-build.log" 2>&1 \
  || { say "cargo build failed, see $VENV/.cargo-build.log"; exit 1; }

mkdir -p "$OUT"
OUTAGE_ARGS=()
for o in "${OUTAGES[@]}"; do OUTAGE_ARGS+=(--gnss-outage "$o"); done
PEER_OUTAGES=()
for o in "${OUTAGES[@]}"; do PEER_OUTAGES+=(--outage "$o"); done

note() {   # KIND JSON: one line from a side's JSON summary
  "$PYTHON" - "$@" <<'PY'
import json, sys
kind, d = sys.argv[1], json.load(open(sys.argv[2]))
if kind == "orient":
    w = d["withheld"]
    f = lambda v: "-" if v is None else f"{v:.3f} m"
    print(f"{w['fixes']} fixes withheld, horizontal RMS at them forward "
          f"{f(w['forward_horizontal_rms_m'])}, smoothed {f(w['smoothed_horizontal_rms_m'])}")
else:
    print(f"pyins-{d['version']} {d['solution']}, covariance step {d['time_step']:g} s, "
          f"IMU model from {d['sensor_model_source']}, filter {d['filter_seconds']:.1f} s")
PY
}
STATUS=0
SIDES=()
for mode in forward smoothed; do
  dir="$OUT/orient-$mode"
  extra=()
  [ "$mode" = forward ] || extra=(--smooth)
  say "running orient ins ${extra[*]} ${OUTAGE_ARGS[*]} ${EXTRA[*]+${EXTRA[*]}} ..."
  if "$ORIENT" ins --config "$CONFIG" --imu "$DATA/imu.txt" --gnss "$DATA/gnss_rtk.txt" \
       "${OUTAGE_ARGS[@]}" "${extra[@]}" ${EXTRA[@]+"${EXTRA[@]}"} \
       --out "$dir" --json -q >"$OUT/orient-$mode.json" 2>"$OUT/orient-$mode.stderr"; then
    SIDES+=(--side "orient $mode" "$dir/navresult.nav"
      "orient ins ${extra[*]:-(forward filter)}; its own figures: $(note orient "$OUT/orient-$mode.json")")
  else
    SIDES+=(--side "orient $mode" "" "orient ins failed: $(tail -n 2 "$OUT/orient-$mode.stderr" | tr '\n' ' ')")
    STATUS=1
  fi
done

say "running pyins (about 1-2 min) ..."
if "$PYTHON" "$PEER" run "$DATA" --config "$CONFIG" "${PEER_OUTAGES[@]}" --out "$OUT/pyins.nav" \
     --summary "$OUT/pyins.json" >/dev/null 2>"$OUT/pyins.stderr"; then
  SIDES+=(--side pyins "$OUT/pyins.nav" "$(note pyins "$OUT/pyins.json")")
else
  SIDES+=(--side pyins "" "pyins failed: $(tail -n 2 "$OUT/pyins.stderr" | tr '\n' ' ')")
  STATUS=1
fi

JSON_ARG=()
[ "$JSON" = 0 ] || JSON_ARG=(--json)
"$PYTHON" "$PEER" table "$DATA" --config "$CONFIG" "${PEER_OUTAGES[@]}" "${SIDES[@]}" "${JSON_ARG[@]}" || STATUS=1
exit "$STATUS"
