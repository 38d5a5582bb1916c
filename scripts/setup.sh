#!/usr/bin/env bash
# Idempotent set-up for building and testing taxel: Debian packages the crates link against,
# libtorch from the PyPI torch wheel in .libtorch/ and MuJoCo from the PyPI mujoco wheel in
# .mujoco/. Safe to run twice; does nothing when all is there.
#   TAXEL_CUDA=1 scripts/setup.sh   installs the full CUDA build (about 4.7 GB) instead.
set -euo pipefail
cd "$(dirname "$0")/.."

deb_packages=(pkg-config libhdf5-dev)
missing=()
for p in "${deb_packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing Debian packages: ${missing[*]}"
  sudo_cmd=(); [ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${missing[@]}" >/dev/null
fi

want=cpu; [ "${TAXEL_CUDA:-0}" = 1 ] && want=cuda
have=$(cat .libtorch/variant 2>/dev/null || true)
if [ ! -f .libtorch/torch/lib/libtorch_cpu.so ] || { [ "$want" = cuda ] && [ "$have" != cuda ]; }; then
  echo "setup: installing libtorch ($want) into .libtorch/"
  rm -rf .libtorch.partial
  # Only the shared libraries are used: no bytecode, no scripts (both would name machine paths).
  if [ "$want" = cuda ]; then
    # The full wheel pulls its CUDA libraries (cublas, cudnn, ...) as dependencies.
    python3 -m pip install --quiet --no-compile --target .libtorch.partial torch==2.13.0
  else
    python3 -m pip install --quiet --no-compile --no-deps --target .libtorch.partial -r requirements-libtorch.txt
  fi
  rm -rf .libtorch.partial/bin
  echo "$want" > .libtorch.partial/variant
  rm -rf .libtorch
  mv .libtorch.partial .libtorch
elif [ -z "$have" ]; then
  echo cpu > .libtorch/variant
fi
if [ -d .libtorch/bin ]; then
  # An earlier set-up kept the wheel's scripts and bytecode, which name machine paths.
  rm -rf .libtorch/bin
  find .libtorch -name __pycache__ -prune -exec rm -rf {} +
fi

# MuJoCo for the simulator (taxel-sim, through mujoco-rs) from the PyPI wheel into .mujoco/:
# mujoco-rs links against .mujoco/lib/libmujoco.so (MUJOCO_DYNAMIC_LINK_DIR in .cargo/config.toml),
# a link to the wheel's library; the binaries' rpath names the same folder, where a second link
# carries the library's own name (its soname, libmujoco.so.3.17.0), which the loader looks for.
if [ ! -f .mujoco/mujoco/libmujoco.so.3.17.0 ] || [ ! -L .mujoco/lib/libmujoco.so.3.17.0 ]; then
  echo "setup: installing MuJoCo 3.17 into .mujoco/"
  rm -rf .mujoco.partial
  python3 -m pip install --quiet --disable-pip-version-check --no-compile --no-deps --target .mujoco.partial -r requirements-mujoco.txt
  rm -rf .mujoco.partial/bin
  find .mujoco.partial -name __pycache__ -prune -exec rm -rf {} +
  mkdir -p .mujoco.partial/lib
  ln -s ../mujoco/libmujoco.so.3.17.0 .mujoco.partial/lib/libmujoco.so
  ln -s ../mujoco/libmujoco.so.3.17.0 .mujoco.partial/lib/libmujoco.so.3.17.0
  rm -rf .mujoco
  mv .mujoco.partial .mujoco
fi

# Python readers for the interoperability tests (pyarrow, pandas, polars, DuckDB) and reference
# writers, installed for the machine's python3 into .venv/site and run through .venv/bin/python
# (scripts/venv-python), not as a virtual environment: nothing in .venv/ names a machine path.
# A .venv/ left by an earlier set-up as a virtual environment is replaced.
if [ -f .venv/pyvenv.cfg ] || ! .venv/bin/python -c 'import pyarrow, pandas, polars, duckdb, datasets, PIL, rosbags, mcap, mcap_ros2, minari, gymnasium, h5py, sklearn' 2>/dev/null; then
  echo "setup: installing the Python packages of the tests into .venv/"
  rm -rf .venv.partial
  python3 -m pip install --quiet --disable-pip-version-check --no-warn-conflicts --no-compile --target .venv.partial/site -r requirements-python.txt
  # Entry-point scripts carry an absolute shebang, and SBOMs the wheel builders' paths; neither is used.
  rm -rf .venv.partial/site/bin .venv.partial/site/*.dist-info/sboms
  mkdir -p .venv.partial/bin
  cp scripts/venv-python .venv.partial/bin/python
  rm -rf .venv
  mv .venv.partial .venv
fi
