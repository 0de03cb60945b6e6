#!/usr/bin/env bash
# tests/browser/run.sh [--install]: the `amca view` pages in a real browser.
#
# Builds the CLI, runs the paper scenario and the calibration sweep into a temporary
# folder, writes their pages with `amca view`, then drives Debian's chromium with
# playwright-core (node's built-in test runner, view.test.mjs). Screenshots go to
# target/browser/. Needs: node >= 18 with npm (Debian bookworm has 18), /usr/bin/chromium (apt `chromium`), and
# tests/browser/node_modules (`npm ci`); --install installs whatever is missing.
set -euo pipefail
cd "$(dirname "$0")/../.."
ROOT=$(pwd)
SUITE=browser
INSTALL=0
for a in "$@"; do
  case "$a" in
    --install) INSTALL=1 ;;
    *) echo "usage: tests/browser/run.sh [--install]" >&2; exit 2 ;;
  esac
done

missing=()
command -v node >/dev/null 2>&1 || missing+=(nodejs)
command -v npm >/dev/null 2>&1 || missing+=(npm)
[[ -x /usr/bin/chromium ]] || missing+=(chromium)
if ((${#missing[@]})); then
  if ((INSTALL)); then
    export DEBIAN_FRONTEND=noninteractive
    timeout 900 apt-get -o DPkg::Lock::Timeout=600 update
    timeout 1800 apt-get -o DPkg::Lock::Timeout=600 install -y "${missing[@]}"
  else
    echo "SKIP $SUITE: missing ${missing[*]}; rerun with --install"
    exit 77
  fi
fi
if [[ ! -f tests/browser/node_modules/playwright-core/package.json ]]; then
  if ((INSTALL)); then
    (cd tests/browser && timeout 600 npm ci --ignore-scripts --no-audit --no-fund)
  else
    echo "SKIP $SUITE: missing tests/browser/node_modules (npm ci); rerun with --install"
    exit 77
  fi
fi

WORK=$(mktemp -d "${TMPDIR:-/tmp}/amca-browser.XXXXXX")
cleanup() { rm -rf "$WORK"; }
trap cleanup EXIT

echo "[$SUITE] building the CLI"
timeout 1800 cargo build --release --quiet -p amca-cli
AMCA="$(bash tests/target-dir.sh)/release/amca"
echo "[$SUITE] running scenarios/paper.toml (also with a 0.01 px tolerance), scenarios/ideal-camera.toml and sweeps/calibration.toml"
timeout 300 "$AMCA" run scenarios/paper.toml --out "$WORK/paper" >/dev/null
timeout 300 "$AMCA" run scenarios/ideal-camera.toml --out "$WORK/ideal" >/dev/null
timeout 300 "$AMCA" sweep sweeps/calibration.toml --out "$WORK/sweep" >/dev/null
# The paper run held to a 0.01 px tolerance: its verdict fails (reached).
timeout 300 "$AMCA" run scenarios/paper.toml --set verdict.tolerance=0.01 --out "$WORK/tight" >/dev/null
timeout 120 "$AMCA" view "$WORK/paper" --out "$WORK/paper.html"
timeout 120 "$AMCA" view "$WORK/paper" "$WORK/ideal" --out "$WORK/two.html"
timeout 120 "$AMCA" view "$WORK/sweep" --out "$WORK/sweep.html"
timeout 120 "$AMCA" view "$WORK/paper" "$WORK/tight" --out "$WORK/verdict.html"
# Hostile names (issue #23's viewer findings): a placeholder plus markup, and a comment
# opener before a script tag, as run folder names; the page must treat them as text.
HOSTILE_A="$WORK/{{DATA}}<img src=x onerror=window.__pwned=1>"
HOSTILE_B="$WORK/<!--<script>"
cp -r "$WORK/paper" "$HOSTILE_A"
cp -r "$WORK/ideal" "$HOSTILE_B"
timeout 120 "$AMCA" view "$HOSTILE_A" "$HOSTILE_B" --out "$WORK/hostile.html"

mkdir -p target/browser
export AMCA_PAGE="$WORK/paper.html"
export AMCA_RUN_CSV="$WORK/paper/run.csv"
export AMCA_TWO_PAGE="$WORK/two.html"
export AMCA_SWEEP_PAGE="$WORK/sweep.html"
export AMCA_SWEEP_CSV="$WORK/sweep/runs.csv"
export AMCA_HOSTILE_PAGE="$WORK/hostile.html"
export AMCA_VERDICT_PAGE="$WORK/verdict.html"
export AMCA_TIGHT_DIR="$WORK/tight"
export AMCA_SHOTS="$ROOT/target/browser"
export AMCA_CHROMIUM=/usr/bin/chromium

echo "[$SUITE] testing in $(/usr/bin/chromium --version 2>/dev/null | head -1)"
set +e
(cd tests/browser && timeout 600 node --test --test-concurrency=1 --test-timeout=120000 \
  --test-reporter=tap view.test.mjs) | tee "$WORK/tap.txt"
status=${PIPESTATUS[0]}
set -e
passed=$(grep -E '^# pass ' "$WORK/tap.txt" | awk '{print $3}' | tail -1)
failed=$(grep -E '^# fail ' "$WORK/tap.txt" | awk '{print $3}' | tail -1)
passed=${passed:-0}
failed=${failed:-0}
if ((status != 0 && failed == 0)); then failed=1; fi
echo "screenshots: target/browser/"
echo "$SUITE: $passed passed, $failed failed"
((status == 0 && failed == 0))
