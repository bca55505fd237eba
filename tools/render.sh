#!/usr/bin/env bash
# Quick start, part one: set up what is missing, then render the default scene to
# frame.png and every intermediate texture into out/ (extra arguments go to `render`).
set -euo pipefail
cd "$(dirname "$0")/.."
tools/setup.sh
cargo run --release --quiet -- render --out frame.png --dump out "$@"
