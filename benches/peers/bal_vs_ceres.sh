#!/usr/bin/env bash
# Solve one BAL file with `orient bal` and with Ceres (through pycolmap), print both side by side.
#
#   benches/peers/bal_vs_ceres.sh FILE [--threads N] [--linear-solver sparse-schur|dense-schur]
#                                      [--json] [-- EXTRA OPTIONS FOR BOTH SOLVERS]
#
# Works from any directory. On first use it creates .venv-peers/ at the project root and
# installs the pinned Python packages below into it (PyPI only); it then builds
# target/release/orient with cargo. If our binary cannot be built or fails, Ceres's side
# is still printed, and the exit status is 1 (0 when both sides produced figures).
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/../.." && pwd)"
VENV="$ROOT/.venv-peers"
# Pinned: pycolmap 4.2.1 embeds Ceres 2.2.0; pyceres 2.6 (Ceres 2.2.0) shares its pybind11 types.
PINS=(pycolmap==4.2.1 pyceres==2.6 numpy==2.4.6)

usage() {
  sed -n '2,5p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

[ $# -ge 1 ] || usage
case "$1" in -h|--help) usage ;; esac
FILE="$1"; shift
THREADS=1
LINSOLVER=sparse-schur
PASS=()
EXTRA=()
while [ $# -gt 0 ]; do
  case "$1" in
    --threads) [ $# -ge 2 ] || usage; THREADS="$2"; shift 2 ;;
    --threads=*) THREADS="${1#*=}"; shift ;;
    --linear-solver) [ $# -ge 2 ] || usage; LINSOLVER="$2"; shift 2 ;;
    --linear-solver=*) LINSOLVER="${1#*=}"; shift ;;
    --json) PASS+=(--json); shift ;;
    --) shift; EXTRA=("$@"); break ;;
    -h|--help) usage ;;
    *) echo "unknown option: $1" >&2; usage ;;
  esac
done
case "$LINSOLVER" in sparse-schur|dense-schur) ;; *) echo "bad --linear-solver: $LINSOLVER" >&2; usage ;; esac
case "$THREADS" in ''|*[!0-9]*) echo "bad --threads: $THREADS" >&2; usage ;; esac
if [ ! -f "$FILE" ]; then echo "no such file: $FILE" >&2; exit 2; fi
FILE="$(cd "$(dirname "$FILE")" && pwd)/$(basename "$FILE")"

# (a) the Python environment with Ceres
STAMP="$VENV/.peers-pins"
if [ ! -x "$VENV/bin/python" ] || [ "$(cat "$STAMP" 2>/dev/null)" != "${PINS[*]}" ] \
   || ! "$VENV/bin/python" -c "import numpy, pycolmap, pyceres" >/dev/null 2>&1; then
  echo "setting up $VENV (${PINS[*]}) ..." >&2
  [ -x "$VENV/bin/python" ] || python3 -m venv "$VENV"
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "${PINS[@]}" >&2
  echo "${PINS[*]}" > "$STAMP"
fi

# (b) our binary
NOTE=""
if [ -f "$ROOT/src/main.rs" ] && command -v cargo >/dev/null 2>&1; then
  if ! (cd "$ROOT" && cargo build --release --quiet --bin orient) >"$VENV/.cargo-build.log" 2>&1; then
    NOTE="cargo build failed, see $VENV/.cargo-build.log"
    echo "warning: $NOTE" >&2
    tail -n 15 "$VENV/.cargo-build.log" >&2 || true
  fi
else
  NOTE="no src/main.rs or no cargo"
fi
# Do not silently compare against an old binary when the build failed.
SKIP=()
[ -z "$NOTE" ] || SKIP=(--skip-ours)

# (c)+(d) run both, measure, print
exec "$VENV/bin/python" "$HERE/compare.py" "$FILE" --threads "$THREADS" --linear-solver "$LINSOLVER" \
  --python "$VENV/bin/python" --ours "$ROOT/target/release/orient" --ours-note "$NOTE" \
  ${SKIP[@]+"${SKIP[@]}"} ${PASS[@]+"${PASS[@]}"} \
  ${EXTRA[@]+-- "${EXTRA[@]}"}
