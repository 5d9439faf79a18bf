#!/usr/bin/env bash
# Calibrate OpenCV's real chessboard images (../shared/data/opencv-chess: 13 views, 640 x 480,
# 9 x 6 inner corners) with orient and with OpenCV, print both side by side from one run.
#
#   benches/peers/chess_vs_opencv.sh [--data DIR] [--json]
#
# Works from any directory. On first use it creates target/peers-venv-calib/ (shared with
# calib_vs_opencv.sh, same pins) and installs opencv-python-headless and numpy into it (PyPI
# only). Then `cargo build --release --bin orient` and
#   target/release/orient calibrate --target chessboard:9x6:1 --json DIR/*.jpg
# (square = 1: lengths in squares, pixel units) and `orient detect` (our corners as CSV, for
# OpenCV's calibration on our corners), and benches/peers/chess_opencv.py runs
# cv2.findChessboardCorners + cv2.cornerSubPix + cv2.calibrateCameraExtended on the same
# images and prints the table (conventions: its docstring).
# --data: the image folder (default $ORIENT_SHARED_DATA/opencv-chess or ../shared/data/...);
# --json: one JSON object instead of the table.
# Exit 0 when both sides produced figures and every must-show holds (all boards found by both,
# fx cx cy within 3 combined sigma, our RMS <= OpenCV's), 1 when not, 2 on a usage error.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
VENV="$ROOT/target/peers-venv-calib"
export PYTHONDONTWRITEBYTECODE=1   # no __pycache__ in benches/peers
# opencv-python-headless 5.1.0.95 (OpenCV 5.1.0) and numpy as resolved for it (as calib_vs_opencv.sh).
PINS=(opencv-python-headless==5.1.0.95 numpy==2.4.6)

usage() {
  sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

DATA="${ORIENT_SHARED_DATA:-$ROOT/../shared/data}/opencv-chess"
JSON=0
while [ $# -gt 0 ]; do
  case "$1" in
    --data) DATA="${2:?}"; shift ;;
    --data=*) DATA="${1#*=}" ;;
    --json) JSON=1 ;;
    -h|--help) usage ;;
    *) echo "unknown option: $1" >&2; usage ;;
  esac
  shift
done
say() { echo "$@" >&2; }
[ -d "$DATA" ] || { say "no image folder $DATA"; exit 1; }
DATA="$(cd "$DATA" && pwd)"

# (a) the Python environment with OpenCV
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
peer_venv "$VENV" "cv2, numpy" "${PINS[@]}"

# (b) ours
OUT="$ROOT/target/peers-chess"
mkdir -p "$OUT"
say "cargo build --release --bin orient ..."
(cd "$ROOT" && cargo build --release --quiet --bin orient) >"$OUT/build.log" 2>&1 \
  || { say "build failed, see $OUT/build.log"; tail -n 15 "$OUT/build.log" >&2; exit 1; }
IMAGES=("$DATA"/*.jpg)
if ! "$ROOT/target/release/orient" calibrate --target chessboard:9x6:1 --json "${IMAGES[@]}" \
      >"$OUT/ours.json" 2>"$OUT/ours.stderr"; then
  say "our side failed, see $OUT/ours.stderr:"
  tail -n 15 "$OUT/ours.stderr" >&2 || true
  exit 1
fi

if ! "$ROOT/target/release/orient" detect --target chessboard:9x6 --overwrite --out "$OUT/corners" \
      "${IMAGES[@]}" 2>>"$OUT/ours.stderr"; then
  say "orient detect failed, see $OUT/ours.stderr"
  exit 1
fi

# (c) the peer, and both from this one run
ARGS=(--corners "$OUT/corners" "$OUT/ours.json" "${IMAGES[@]}")
[ "$JSON" = 0 ] || ARGS=(--json "${ARGS[@]}")
"$PYTHON" "$HERE/chess_opencv.py" "${ARGS[@]}"
