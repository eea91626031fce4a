#!/usr/bin/env bash
# Installs nhwmm with its test dependencies and runs every check: clippy (warnings are errors),
# the Rust API docs (warnings are errors), the Rust tests (nhwmm_core) and the Python tests.
# The Rust tests build in the `ci-test` profile (Cargo.toml: release's optimization without
# link-time optimization or debug info; the same results, built from scratch in 202 s against
# release's 501 s on the 2-core machine: `cargo test --no-run` into an empty target directory).
# pytest runs on every CPU (pytest-xdist `-n auto`: 257 s against 440 s on one, 2 CPUs).
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m pip install --quiet -e ".[test]"
cargo clippy --all-targets -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps -p nhwmm_core --quiet   # the Rust API docs build clean
cargo test --profile ci-test -p nhwmm_core
python3 -m pytest -q -n auto
