#!/usr/bin/env bash
# Prints the workspace's target directory as cargo sees it (CARGO_TARGET_DIR, a
# .cargo/config.toml build.target-dir, or ./target): the one place every suite finds the
# binaries it builds (target/release/amca is wrong with a shared target folder).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo metadata --format-version 1 --no-deps |
    python3 -c 'import json, sys; print(json.load(sys.stdin)["target_directory"])'
