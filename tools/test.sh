#!/usr/bin/env bash
# Quick start, part two: set up what is missing, then check formatting and lints and run
# every test (on lavapipe unless another Vulkan device is present).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
cargo fmt --all -- --check
cargo clippy --all-targets --quiet -- -D warnings
# Release: the CPU reference traces millions of photons in the accuracy tests.
cargo test --release
