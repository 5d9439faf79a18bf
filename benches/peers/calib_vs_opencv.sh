#!/usr/bin/env bash
# Calibrate one rendered planar asymmetric circle grid (7 x 15 dots, 18 views of a 6000 x 4000
# camera without affinity) with orient and with OpenCV, print both side by side.
#
#   benches/peers/calib_vs_opencv.sh [--views N] [--seed S] [--out DIR] [--threads N]
#       [--reuse] [--json]
#
# Works from any directory. On first use it creates target/peers-venv-calib/ and installs the
# pinned Python packages below into it (PyPI only); then builds and runs
# `cargo run --release --example circle_grid_peer -- DIR --views N --seed S` (defaults 18 and
# 1; DIR default target/peers-calib/vN-sS), which renders the views to DIR/viewNN.png,
# detects and identifies the dots (orient_calib::targets, ellipse-fit centres), calibrates
# with our bundle adjustment (planar target fixed, c xp yp K1 K2 K3 P1 P2 free; a second pass
# with the perspective eccentricity removed) and writes DIR/ours.json (our parameters with σ,
# mapped to OpenCV's fx fy cx cy k1 k2 p1 p2 k3 by the refit of
# orient_calib::model_conversion with σ propagated) and DIR/image_points.json (our centres).
# Then benches/peers/calib_opencv.py runs cv2.findCirclesGrid on the PNGs and
# cv2.calibrateCamera on its own detections, on our raw and eccentricity-corrected centres and
# on the exact projections, and prints the table (conventions: its docstring).
# --threads: cv2.setNumThreads for OpenCV (default 1; ours detects on one core);
# --reuse: keep DIR's images and ours.json when they are there (no cargo run);
# --json: one JSON object instead of the table.
# Exit 0 when both sides produced figures (and OpenCV found the grid in every view), 1 when
# not, 2 on a usage error. See benches/peers/README.md for the other peers.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
VENV="$ROOT/target/peers-venv-calib"
export PYTHONDONTWRITEBYTECODE=1   # no __pycache__ in benches/peers
# opencv-python-headless 5.1.0.95 (OpenCV 5.1.0) and numpy as resolved for it.
PINS=(opencv-python-headless==5.1.0.95 numpy==2.4.6)

usage() {
  sed -n '2,24p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

VIEWS=18
SEED=1
OUT=""
THREADS=1
REUSE=0
JSON=0
while [ $# -gt 0 ]; do
  case "$1" in
    --views) VIEWS="${2:?}"; shift ;;
    --seed) SEED="${2:?}"; shift ;;
    --out) OUT="${2:?}"; shift ;;
    --threads) THREADS="${2:?}"; shift ;;
    --views=*) VIEWS="${1#*=}" ;;
    --seed=*) SEED="${1#*=}" ;;
    --out=*) OUT="${1#*=}" ;;
    --threads=*) THREADS="${1#*=}" ;;
    --reuse) REUSE=1 ;;
    --json) JSON=1 ;;
    -h|--help) usage ;;
    *) echo "unknown option: $1" >&2; usage ;;
  esac
  shift
done
[ -n "$OUT" ] || OUT="$ROOT/target/peers-calib/v${VIEWS}-s${SEED}"
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
say() { echo "$@" >&2; }

# (a) the Python environment with OpenCV
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
peer_venv "$VENV" "cv2, numpy" "${PINS[@]}"

# (b) ours: render, detect, calibrate (writes the images and the points for the peer)
if [ "$REUSE" = 1 ] && [ -f "$OUT/ours.json" ] && [ -f "$OUT/image_points.json" ]; then
  say "reusing $OUT (ours.json, image_points.json, PNGs)"
else
  say "cargo run --release --example circle_grid_peer -- $OUT --views $VIEWS --seed $SEED ..."
  if ! (cd "$ROOT" && cargo run --release --quiet --example circle_grid_peer -- \
          "$OUT" --views "$VIEWS" --seed "$SEED") >"$OUT/ours.stdout" 2>"$OUT/ours.stderr"; then
    say "our side failed, see $OUT/ours.stderr:"
    tail -n 15 "$OUT/ours.stderr" >&2 || true
    exit 1
  fi
fi

# (c) the peer, and both from this one run
ARGS=("$OUT" --threads "$THREADS")
[ "$JSON" = 0 ] || ARGS+=(--json)
[ "$JSON" = 1 ] || say "data: $OUT ($VIEWS views, seed $SEED)"
"$PYTHON" "$HERE/calib_opencv.py" "${ARGS[@]}"
