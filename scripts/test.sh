#!/usr/bin/env bash
# Installs nhwmm with its test dependencies and runs every check: clippy (warnings are errors),
# the Rust API docs (warnings are errors), the Rust tests (nhwmm_core) and the Python tests.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m pip install --quiet -e ".[test]"
cargo clippy --all-targets -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps -p nhwmm_core --quiet   # the Rust API docs build clean
cargo test --release -p nhwmm_core
python3 -m pytest -q
