#!/usr/bin/env bash
# Set up texgraph in ./.venv on a Debian-like machine.
#
#   tools/bootstrap.sh          what `texgraph render` needs (Python >= 3.10 with venv)
#   tools/bootstrap.sh --test   also the test extras and what the GL tests need: Mesa's EGL and
#                               llvmpipe, libGL (glcontext loads it beside libEGL), the GLSL
#                               validator (glslang-tools), Neovim (tests/test_neovim.py) and
#                               Chromium (WebGL2 for tests/test_hosts.py and test_preview.py)
#
# Missing Debian packages are installed with apt-get when run as root; otherwise the script says
# what to install and exits 1.  The venv is reused: pip runs only when pyproject.toml, the mode or
# the Python changed since the last successful install (a stamp in .venv).  The install is editable,
# so the venv always runs this checkout's code (tests/test_packaging.py checks a built wheel).
#
# Environment: PYTHON (default python3); DRY_RUN=1 prints the commands instead of running them.
set -euo pipefail

usage() { echo "usage: $0 [--test]" >&2; exit 2; }
mode=main
case "${1-}" in
  "") ;;
  --test) mode=test ;;
  -h|--help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
  *) usage ;;
esac
[ $# -le 1 ] || usage

cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
if [ "$PYTHON" != python3 ] && ! command -v "$PYTHON" >/dev/null 2>&1; then
  echo "bootstrap: PYTHON=$PYTHON is not a command" >&2
  exit 1
fi
VENV=.venv
STAMP=$VENV/.texgraph-stamp
dry=${DRY_RUN:-}

say() { echo "bootstrap: $*" >&2; }
run() {
  echo "+ $*" >&2
  [ -n "$dry" ] || "$@"
}

is_root() { [ "$(id -u)" = 0 ]; }

# Debian packages this mode needs that are not installed (checked with dpkg when there is one).
missing_packages() {
  local need=()
  if ! command -v "$PYTHON" >/dev/null 2>&1; then
    need+=(python3 python3-venv)
  elif ! "$PYTHON" -c 'import ensurepip, venv' >/dev/null 2>&1; then
    need+=(python3-venv)  # Debian keeps ensurepip, which venv needs, in this package
  fi
  if [ "$mode" = test ]; then
    local p
    for p in libegl1 libegl-mesa0 libgl1 libgl1-mesa-dri glslang-tools neovim chromium; do
      if command -v dpkg-query >/dev/null 2>&1; then
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || need+=("$p")
      elif [ "$p" = glslang-tools ]; then
        command -v glslangValidator >/dev/null 2>&1 || need+=("$p")
      elif [ "$p" = neovim ]; then
        command -v nvim >/dev/null 2>&1 || need+=("$p")
      elif [ "$p" = chromium ]; then
        command -v chromium >/dev/null 2>&1 || need+=("$p")
      fi
    done
  fi
  echo "${need[@]}"
}

install_packages() {
  local pkgs=("$@")
  if ! is_root; then
    say "missing system packages: ${pkgs[*]}"
    say "install them as root, then run this again:"
    echo "    sudo apt-get update && sudo apt-get install -y ${pkgs[*]}" >&2
    exit 1
  fi
  if ! command -v apt-get >/dev/null 2>&1; then
    say "missing system packages (Debian names): ${pkgs[*]}; there is no apt-get here, install their equivalents"
    exit 1
  fi
  run apt-get update
  run env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${pkgs[@]}"
}

read -r -a missing <<<"$(missing_packages)"
if [ ${#missing[@]} -gt 0 ]; then
  install_packages "${missing[@]}"
fi

if ! "$PYTHON" -c 'import sys; sys.exit(sys.version_info < (3, 10))' 2>/dev/null && [ -z "$dry" ]; then
  say "texgraph needs Python >= 3.10; $PYTHON is $("$PYTHON" -V 2>&1). Set PYTHON to a newer one."
  exit 1
fi

# A venv whose interpreter no longer runs (moved checkout, removed Python) or is another Python
# than $PYTHON is made anew.
if [ -d "$VENV" ] && [ "$("$VENV/bin/python" -V 2>&1)" != "$("$PYTHON" -V 2>&1)" ]; then
  run rm -rf "$VENV"
fi
[ -x "$VENV/bin/python" ] || run "$PYTHON" -m venv "$VENV"

extras=.
[ "$mode" = test ] && extras='.[test]'
want="$(sha256sum pyproject.toml | cut -d' ' -f1) $mode $("$PYTHON" -V 2>&1)"
have=$(cat "$STAMP" 2>/dev/null || true)
# A test install also serves the main job.
if [ "$have" = "$want" ] || { [ "$mode" = main ] && [ "$have" = "${want/ main / test }" ]; }; then
  exit 0
fi
run rm -f "$STAMP"
run "$VENV/bin/python" -m pip install --disable-pip-version-check -q -e "$extras"
if [ -z "$dry" ]; then echo "$want" >"$STAMP"; fi
say "ready: $VENV ($mode)"
