#!/usr/bin/env bash
# Idempotent install of everything sphpetsc needs on Debian 12:
#   1. the Debian packages (apt-get only when one is missing),
#   2. a venv .venv on /usr/bin/python3 with --system-site-packages,
#   3. an editable install of sphpetsc into it (only when needed).
# Re-running it when everything is present is a fast no-op.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

VENV="${VENV:-$ROOT/.venv}"
STAMP="$VENV/.sphpetsc-installed"
SYS_PYTHON=/usr/bin/python3

PACKAGES=(
    python3-petsc4py python3-mpi4py python3-h5py-mpi python3-meshio
    openmpi-bin python3-scipy python3-matplotlib python3-pytest python3-pytest-xdist
    python3-hypothesis python3-venv python3-numpy python3-jsonschema
)

say() { printf 'bootstrap: %s\n' "$*"; }

# --- 1. Debian packages -----------------------------------------------------
missing=()
for pkg in "${PACKAGES[@]}"; do
    status="$(dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null || true)"
    if [[ "$status" != "install ok installed" ]]; then
        missing+=("$pkg")
    fi
done

if ((${#missing[@]})); then
    say "installing Debian packages: ${missing[*]}"
    if [[ "$(id -u)" -eq 0 ]]; then
        SUDO=()
    elif command -v sudo >/dev/null 2>&1; then
        SUDO=(sudo)
    else
        say "error: not root and no sudo; install as root: ${missing[*]}" >&2
        exit 1
    fi
    "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get update -q
    "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive \
        apt-get install -y -q --no-install-recommends "${missing[@]}"
else
    say "Debian packages present"
fi

# --- PETSC_DIR (Debian's petsc4py needs it unless /usr/lib/petsc exists) ----
if [[ -z "${PETSC_DIR:-}" && ! -e /usr/lib/petsc ]]; then
    for d in /usr/lib/petscdir/petsc*/x86_64-linux-gnu-real; do
        if [[ -d "$d" ]]; then PETSC_DIR="$d"; fi
    done
    if [[ -n "${PETSC_DIR:-}" ]]; then export PETSC_DIR; fi
fi

# --- 2. venv -----------------------------------------------------------------
# A venv made from another interpreter (e.g. pyenv's python3) cannot see the
# Debian packages: recreate it.
if [[ -d "$VENV" ]] && ! grep -qE "^home = /usr/bin/?$" "$VENV/pyvenv.cfg" 2>/dev/null; then
    say "$VENV was not made from $SYS_PYTHON: recreating it"
    rm -rf "$VENV"
fi
if [[ ! -x "$VENV/bin/python" ]]; then
    say "creating $VENV ($SYS_PYTHON, --system-site-packages)"
    "$SYS_PYTHON" -m venv --system-site-packages "$VENV"
    rm -f "$STAMP"
else
    say "venv present: $VENV"
fi

# --- 3. editable install of sphpetsc ----------------------------------------
# Importable from this checkout (run outside the tree so the cwd does not count)?
importable() {
    (cd / && "$VENV/bin/python" -c '
import os, sys
import sphpetsc
sys.exit(0 if os.path.dirname(os.path.dirname(os.path.realpath(sphpetsc.__file__))) == os.path.realpath(sys.argv[1]) else 1)
' "$ROOT") >/dev/null 2>&1
}

if [[ ! -f "$STAMP" || setup.py -nt "$STAMP" ]] || ! importable; then
    say "pip install --no-deps --no-build-isolation -e ."
    PIP_DISABLE_PIP_VERSION_CHECK=1 "$VENV/bin/python" -m pip install -q \
        --no-deps --no-build-isolation -e .
    (cd / && "$VENV/bin/python" -c 'import sphpetsc, mpi4py, petsc4py, h5py, meshio, scipy, matplotlib, numpy') || {
        say "error: the venv cannot import the stack (PETSC_DIR=${PETSC_DIR:-unset})" >&2
        exit 1
    }
    touch "$STAMP"
    say "sphpetsc installed (editable)"
else
    say "sphpetsc installed (editable), up to date"
fi
