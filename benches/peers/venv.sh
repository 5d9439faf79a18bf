# Sourced by the peer harnesses: `peer_venv VENV IMPORTS PIN...` makes (or reuses) the Python
# virtual environment VENV with exactly the pinned packages PIN... (pip, from PyPI), checks that
# `import IMPORTS` works in it, and sets PYTHON to its interpreter. It is rebuilt when the pins
# change (stamp file `VENV/.peers-pins`). Exits 1 with a Debian hint when python3 or venv is
# missing.
peer_venv() {
  local venv="$1" imports="$2"
  shift 2
  local stamp="$venv/.peers-pins"
  if [ ! -x "$venv/bin/python" ] || [ "$(cat "$stamp" 2>/dev/null)" != "$*" ] \
     || ! "$venv/bin/python" -c "import $imports" >/dev/null 2>&1; then
    echo "setting up $venv ($*) ..." >&2
    local py
    py="$(command -v python3 || true)"
    [ -n "$py" ] || { echo "python3 is needed (Debian: apt-get install python3 python3-venv)" >&2; exit 1; }
    mkdir -p "$(dirname "$venv")"
    [ -x "$venv/bin/python" ] || "$py" -m venv "$venv" \
      || { echo "python3 -m venv failed (Debian: apt-get install python3-venv)" >&2; exit 1; }
    "$venv/bin/python" -m pip install --quiet --disable-pip-version-check "$@" >&2
    echo "$*" > "$stamp"
  fi
  PYTHON="$venv/bin/python"
}
