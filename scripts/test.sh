#!/usr/bin/env bash
# Installs nhwmm with its test dependencies and runs every test: Rust (nhwmm_core) and Python.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m pip install --quiet -e ".[test]"
cargo test --release -p nhwmm_core
python3 -m pytest -q
