#!/usr/bin/env bash
# Sets everything up in ./.venv and runs the main demo (the static-stiffness
# experiment on planar3r). `./setup.sh --no-demo` only installs.
set -euo pipefail
cd "$(dirname "$0")"
PY=${PYTHON:-$(command -v python3.11 || command -v python3)}
if [ ! -x .venv/bin/python ]; then
  echo "setup: creating .venv with $PY"
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
echo "setup: installing dic and its dependencies (eclipse-zenoh, numpy, msgpack, mujoco, pin, matplotlib, scipy, pyyaml, cryptography, foxglove-sdk, mcap, dask distributed; pytest, ruff, mypy, zenoh-cli)"
echo "setup: and the published arms the importer's tests read (example-robot-data, about 130 MB)"
if ! .venv/bin/python -m pip install --quiet -e '.[dev,arms]'; then
  echo "setup: example-robot-data could not be installed: installing without it (the tests of published arms skip)"
  .venv/bin/python -m pip install --quiet -e '.[dev]'
fi
if [ "${1:-}" = "--no-demo" ]; then
  echo "setup: \`. .venv/bin/activate\` puts dic on this shell's path (or call .venv/bin/dic)"
  exit 0
fi
echo "setup: running the demo: dic experiment static-stiffness --robot planar3r --out out/demo"
.venv/bin/dic experiment static-stiffness --robot planar3r --out out/demo
echo "setup: figure in out/demo/force_displacement.png, numbers in out/demo/results.json"
echo "setup: \`. .venv/bin/activate\` puts dic on this shell's path (or call .venv/bin/dic)"
