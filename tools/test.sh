#!/usr/bin/env bash
# Quick start, part two: set up what is missing, then check formatting and lints and run
# every test (on lavapipe unless another Vulkan device is present).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
cargo fmt --all -- --check
cargo clippy --all-targets --quiet -- -D warnings
# The API docs build without a broken link or a malformed comment.
RUSTDOCFLAGS="-D warnings" cargo doc --no-deps --quiet
# Release: the CPU reference traces millions of photons in the accuracy tests.
cargo test --release
