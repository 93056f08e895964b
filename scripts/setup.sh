#!/usr/bin/env bash
# Sets lexibench up on a fresh machine: the system Vulkan driver (scripts/install-system.sh),
# then a virtual environment in .venv with the pinned CPU torch and lexibench (editable)
# with its built-in plugins. Idempotent: a stamp of pyproject.toml skips a repeat install.
set -euo pipefail
cd "$(dirname "$0")/.."
say() { echo "[setup] $*"; }
pip_install() {
    # pip's warnings about this machine's unused local index paths are noise; its errors are not.
    local log rc=0
    log=$(mktemp)
    .venv/bin/pip install -q --disable-pip-version-check "$@" >"$log" 2>&1 || rc=$?
    grep -v "is ignored: it is neither a file nor a directory" "$log" || true
    rm -f "$log"
    return $rc
}

bash scripts/install-system.sh

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    say "creating .venv with $($PY --version)"
    $PY -m venv .venv
fi
stamp=.venv/.lexibench-installed
want=$(cat pyproject.toml setup.py | sha256sum | cut -d' ' -f1)
if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    say ".venv is up to date with pyproject.toml"
    exit 0
fi
say "installing torch 2.13.0 (CPU wheel; pinned first so nothing pulls a CUDA build)"
pip_install "torch==2.13.0"
say "installing lexibench and its plugins (editable, with the test and Ray extras)"
pip_install -e ".[dev,ray]"
echo "$want" > "$stamp"
say "done"
