#!/usr/bin/env bash
# Solve one BAL file with `orient bal` and with Ceres (pycolmap / pyceres), print both side by side.
#
#   benches/peers/bal_vs_ceres.sh FILE [--threads N] [--linear-solver sparse-schur|dense-schur]
#       [--repeat K] [--json] [--ceres-only] [--verify] [--formulation colmap|snavely|cxx]
#       [--function-tolerance 1e-6] [--gradient-tolerance 1e-10] [--parameter-tolerance 1e-8]
#       [--max-iterations 100]
#
# Works from any directory. On first use it creates .venv-peers/ at the project root and
# installs the pinned Python packages below into it (PyPI only); unless --ceres-only, it then
# builds target/release/orient with cargo. Both sides get the same options (LM, the
# tolerances above, initial trust region radius 1e4, N threads, the linear solver); --repeat K
# runs each side K times alternately and reports medians. If our binary cannot be built, is
# missing or fails, Ceres's side is still printed and the exit status is 1 (0 when every side
# asked for produced figures; 2 on a usage error). --formulation cxx also needs Debian's
# libceres-dev and g++ (installed with apt-get when missing and running as root); the C++ peer
# is built into .venv-peers/bin/ceres_bal_cxx. See benches/peers/README.md.
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
VENV="$ROOT/.venv-peers"
export PYTHONDONTWRITEBYTECODE=1   # no __pycache__ in benches/peers
# pycolmap 4.2.1 embeds Ceres 2.2.0 (the colmap formulation); pyceres 2.6 embeds its own
# Ceres 2.2.0 (the snavely formulation). numpy as resolved for them in 2026.
PINS=(pycolmap==4.2.1 pyceres==2.6 numpy==2.4.6)

usage() {
  sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

[ $# -ge 1 ] || usage
case "$1" in -h|--help) usage ;; -*) echo "the BAL file comes first" >&2; usage ;; esac
FILE="$1"; shift
CERES_ONLY=0
FORMULATION=colmap
prev=""
for a in "$@"; do
  case "$a" in
    --ceres-only) CERES_ONLY=1 ;;
    --formulation=*) FORMULATION="${a#*=}" ;;
    -h|--help) usage ;;
  esac
  [ "$prev" = "--formulation" ] && FORMULATION="$a"
  prev="$a"
done
if [ ! -f "$FILE" ]; then echo "no such file: $FILE" >&2; exit 2; fi
FILE="$(cd "$(dirname "$FILE")" && pwd)/$(basename "$FILE")"

# (a) the Python environment with Ceres
source "$(dirname "${BASH_SOURCE[0]}")/venv.sh"
peer_venv "$VENV" "numpy, pycolmap, pyceres" "${PINS[@]}"

# (a') the native Ceres peer (formulation cxx only)
CXX_ARGS=()
if [ "$FORMULATION" = cxx ]; then
  CXX_BIN="$VENV/bin/ceres_bal_cxx"
  CXXFLAGS_PEERS=(-O3 -DNDEBUG -std=c++17 -I/usr/include/eigen3)
  if [ ! -f /usr/include/ceres/ceres.h ] || ! command -v g++ >/dev/null 2>&1; then
    if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1; then
      echo "installing libceres-dev and g++ (Debian) ..." >&2
      (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq libceres-dev g++) >&2
    else
      echo "formulation cxx needs Ceres's headers and g++: apt-get install libceres-dev g++" >&2
      exit 1
    fi
  fi
  WANT="$(cat "$HERE/ceres_bal.cc" /usr/include/ceres/version.h | sha256sum | cut -c1-16) ${CXXFLAGS_PEERS[*]}"
  if [ ! -x "$CXX_BIN" ] || [ "$(cat "$CXX_BIN.stamp" 2>/dev/null)" != "$WANT" ]; then
    echo "building $CXX_BIN ..." >&2
    g++ "${CXXFLAGS_PEERS[@]}" "$HERE/ceres_bal.cc" -o "$CXX_BIN" -lceres -lglog >&2
    echo "$WANT" > "$CXX_BIN.stamp"
  fi
  CXX_ARGS=(--cxx "$CXX_BIN")
fi

# (b) our binary
NOTE=""
SKIP=()
if [ "$CERES_ONLY" = 0 ]; then
  if [ -f "$ROOT/Cargo.toml" ] && command -v cargo >/dev/null 2>&1; then
    echo "building target/release/orient ..." >&2
    if ! (cd "$ROOT" && cargo build --release --quiet --bin orient) >"$VENV/.cargo-build.log" 2>&1; then
      NOTE="cargo build --release --bin orient failed, see $VENV/.cargo-build.log"
      echo "warning: $NOTE" >&2
      tail -n 15 "$VENV/.cargo-build.log" >&2 || true
    fi
  else
    NOTE="no Cargo.toml or no cargo: not built"
  fi
  # Do not silently compare against an old binary when the build failed.
  case "$NOTE" in *failed*) SKIP=(--skip-ours) ;; esac
fi

# (c)+(d) run both, measure, print
exec "$VENV/bin/python" "$HERE/compare.py" "$FILE" \
  --python "$VENV/bin/python" --ours "$ROOT/target/release/orient" --ours-note "$NOTE" \
  ${SKIP[@]+"${SKIP[@]}"} ${CXX_ARGS[@]+"${CXX_ARGS[@]}"} "$@"
