#!/usr/bin/env bash
# The Python suite: builds the `amca` package (crates/python, PyO3 + maturin) as a wheel
# (`cargo xtask wheel`, into dist/), installs that wheel into a project-local virtual
# environment (target/python-venv) and runs pytest on tests/python against it (the
# notebooks in examples/notebooks included, executed with nbclient).
#
#   tests/python/run.sh [--install]
#
# Installing into the project-local venv changes nothing outside target/, so it is done
# whenever the venv or a package is missing (pip needs the network: if it fails, the suite
# reports SKIP and exits 77). --install additionally installs python3 and its venv module
# with apt when they are missing. Final line: `python: N passed, M failed`.
set -euo pipefail
cd "$(dirname "$0")/../.."

SUITE=python
INSTALL=0
[[ "${1:-}" == "--install" ]] && INSTALL=1
VENV=${AMCA_PYTHON_VENV:-target/python-venv}  # override for a second, fresh venv
PY=${PYTHON:-python3}
PACKAGES=(maturin ziglang pytest pytest-timeout numpy matplotlib pandas mcap nbclient nbformat ipykernel 'pin>=3,<5' 'example-robot-data>=4.3,<7')

skip() {
    echo "SKIP $SUITE: missing $1; rerun with --install"
    exit 77
}
apt_install() {
    apt-get -o DPkg::Lock::Timeout=600 update
    apt-get -o DPkg::Lock::Timeout=600 install -y "$@"
}

# 1. A Python with venv + ensurepip (Debian splits them into python3-venv).
if ! command -v "$PY" >/dev/null 2>&1; then
    [[ $INSTALL == 1 ]] || skip python3
    apt_install python3 python3-venv python3-pip
fi
if ! "$PY" -c 'import venv, ensurepip' >/dev/null 2>&1; then
    [[ $INSTALL == 1 ]] || skip "python3 venv/ensurepip (python3-venv)"
    apt_install python3-venv
fi
command -v cargo >/dev/null 2>&1 || skip cargo

# 2. The project-local venv and its packages.
if [[ ! -x $VENV/bin/python ]]; then
    rm -rf "$VENV"
    "$PY" -m venv "$VENV"
fi
VPY=$VENV/bin/python
export PATH="$PWD/$VENV/bin:$PATH"  # the venv's python3 first
if ! "$VPY" -c 'import maturin, ziglang, pytest, pytest_timeout, numpy, matplotlib, pandas, mcap, nbclient, nbformat, ipykernel, pinocchio, importlib.metadata as m; m.distribution("example-robot-data")' >/dev/null 2>&1; then
    if ! timeout 900 "$VPY" -m pip install --disable-pip-version-check -q "${PACKAGES[@]}"; then
        echo "SKIP $SUITE: missing ${PACKAGES[*]} (pip could not install them: no network?); rerun with --install"
        exit 77
    fi
fi

# 3. Build: the CLI (the tests compare against it) and the wheel (the venv's maturin, linked
#    by its zig for manylinux2014: the one build of the Python crate), installed into the
#    venv; test_wheel.py installs the same file into a fresh venv without Rust.
cargo build --release -p amca-cli
timeout 1800 cargo xtask wheel --python "$VPY"
WHEELS=(dist/amca-*.whl)
[[ ${#WHEELS[@]} == 1 && -f ${WHEELS[0]} ]] || {
    echo "error: cargo xtask wheel left ${WHEELS[*]} in dist/, not one wheel" >&2
    exit 1
}
"$VPY" -m pip install --disable-pip-version-check -q --no-deps --force-reinstall "${WHEELS[0]}"
export AMCA_WHEEL="$PWD/${WHEELS[0]}"

# 4. pytest; each test bounded by pytest-timeout.
REPORT=target/python-tests.xml
set +e
AMCA_CLI="$(bash tests/target-dir.sh)/release/amca" timeout 1800 "$VPY" -m pytest tests/python -q \
    -p no:cacheprovider --timeout=600 --junitxml="$REPORT"
STATUS=$?
set -e
"$VPY" - "$REPORT" "$SUITE" <<'PYEOF'
import sys
import xml.etree.ElementTree as ET

try:
    root = ET.parse(sys.argv[1]).getroot()
    suite = root if root.tag == "testsuite" else root.find("testsuite")
    total = int(suite.get("tests", 0))
    bad = int(suite.get("failures", 0)) + int(suite.get("errors", 0))
    skipped = int(suite.get("skipped", 0))
except Exception:  # no report: pytest crashed before writing it
    total, bad, skipped = 0, 1, 0
print(f"{sys.argv[2]}: {total - bad - skipped} passed, {bad} failed")
PYEOF
exit $STATUS
