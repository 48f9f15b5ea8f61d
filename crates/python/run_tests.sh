#!/usr/bin/env bash
# The Python package's tests: builds the `kinecon` wheel with maturin (release profile, the
# workspace's target dir, so that the crates `cargo test --workspace --release` built are
# reused where their features agree) into target/wheels, installs it into the venv
# target/python-venv (created if missing; maturin, numpy, pytest and pandas installed once,
# then found there offline) and runs pytest on crates/python/tests. The tests compare with
# the `kinecon` binary of target/release (built here if missing).
set -euo pipefail
cd "$(dirname "$0")/../.."
venv=target/python-venv
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
# already-satisfied requirements are not looked up again (no network once installed)
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check \
    "maturin>=1.9,<2" numpy pytest pandas "distributed>=2024.1"
start=$(date +%s)
rm -f target/wheels/kinecon-*.whl
"$venv/bin/maturin" build --release --quiet --manifest-path crates/python/Cargo.toml \
    --out target/wheels --interpreter "$venv/bin/python"
"$venv/bin/python" -m pip install --quiet --disable-pip-version-check --force-reinstall \
    --no-deps target/wheels/kinecon-*-abi3-*.whl
echo "python wheel built and installed in $(( $(date +%s) - start )) s"
if [ ! -x target/release/kinecon ]; then
    cargo build --release --quiet -p cli --bin kinecon
fi
"$venv/bin/python" -m pytest -q crates/python/tests "$@"
