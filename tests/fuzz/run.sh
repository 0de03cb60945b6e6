#!/usr/bin/env bash
# The fuzz suite: builds the cargo-fuzz targets of fuzz/ (nightly, its own workspace) and
# runs each, coverage-guided, for a bounded time from its seeds, all of them within two
# minutes of fuzzing (docs/fuzzing.md).
#
#   tests/fuzz/run.sh [--install]
#
# Needs the nightly toolchain and cargo-fuzz. Without them it prints SKIP and exits 77;
# with --install it installs what is missing: nightly with rustup (minimal profile) and
# cargo-fuzz from crates.io (cargo install cargo-fuzz --locked) into the project-local
# target/tools. Builds go to fuzz/target (AMCA_FUZZ_TARGET_DIR), new inputs into a scratch
# corpus under it, crashes into fuzz/artifacts/<target>/. AMCA_FUZZ_SECONDS is the total
# fuzzing time (default 60 s, shared equally by the targets; at most 120).
# Final line: `fuzz: N passed, M failed`.
set -euo pipefail
cd "$(dirname "$0")/../.."
repo=$(pwd)

SUITE=fuzz
INSTALL=0
[[ ${1:-} == --install ]] && INSTALL=1
TOOLS=$repo/target/tools
export PATH="$TOOLS/bin:$PATH"
BUDGET=${AMCA_FUZZ_SECONDS:-60}
LIMIT=120
TARGET_DIR=${AMCA_FUZZ_TARGET_DIR:-$repo/fuzz/target}

skip() {
    echo "SKIP $SUITE: $1"
    exit 77
}

if ! [[ $BUDGET =~ ^[0-9]+$ ]] || ((BUDGET < 1 || BUDGET > LIMIT)); then
    echo "$SUITE: AMCA_FUZZ_SECONDS=$BUDGET is not in 1 ..= $LIMIT"
    exit 2
fi
command -v cargo >/dev/null 2>&1 || skip "missing cargo"

# 1. The nightly toolchain (cargo-fuzz's sanitizer flags need it).
if ! cargo +nightly --version >/dev/null 2>&1; then
    ((INSTALL)) || skip "missing the nightly toolchain (rustup toolchain install nightly); rerun with --install"
    command -v rustup >/dev/null 2>&1 || skip "missing the nightly toolchain, and rustup to install it"
    timeout 1800 rustup toolchain install nightly --profile minimal ||
        skip "rustup could not install nightly (its output is above)"
fi

# 2. cargo-fuzz, project-local.
if ! cargo fuzz --version >/dev/null 2>&1; then
    ((INSTALL)) || skip "missing cargo-fuzz (cargo install cargo-fuzz --locked); rerun with --install"
    echo "$SUITE: installing cargo-fuzz into $TOOLS"
    timeout 1800 cargo install cargo-fuzz --locked --root "$TOOLS" ||
        skip "cargo install cargo-fuzz failed (its output is above)"
fi
echo "$SUITE: $(cargo fuzz --version), $(cargo +nightly --version)"

# 3. Build every target once (release, debug assertions and overflow checks on).
cd fuzz
unset CARGO_TARGET_DIR
targets=$(cargo fuzz list)
n=$(wc -w <<<"$targets")
cargo +nightly fuzz build -O -a --target-dir "$TARGET_DIR"

# 4. Run each for its share of the budget: the committed seeds (fuzz/corpus/<target>, and
#    the project's scenario and sweep files) are read, new inputs go to a scratch corpus.
per=$((BUDGET / n))
passed=0
failed=0
fuzzing=0
for t in $targets; do
    seeds=()
    [[ -d corpus/$t ]] && seeds+=("corpus/$t")
    case $t in
        scenario) seeds+=("$repo/scenarios") ;;
        sweep) seeds+=("$repo/sweeps") ;;
        urdf) seeds+=("$repo/examples/urdf") ;;
    esac
    scratch=$TARGET_DIR/corpus-run/$t
    rm -rf "$scratch"
    mkdir -p "$scratch" "artifacts/$t"
    log=$TARGET_DIR/fuzz-$t.log
    start=$SECONDS
    # libFuzzer stops itself at -max_total_time; timeout is only a backstop.
    if timeout --kill-after=10 $((per + 60)) \
        cargo +nightly fuzz run -O -a --target-dir "$TARGET_DIR" "$t" "$scratch" "${seeds[@]}" -- \
        -max_total_time="$per" -timeout=10 -max_len=65536 -rss_limit_mb=2048 \
        -print_final_stats=1 >"$log" 2>&1; then
        result=ok
        passed=$((passed + 1))
    else
        result="not ok"
        failed=$((failed + 1))
    fi
    took=$((SECONDS - start))
    fuzzing=$((fuzzing + took))
    stat() { sed -n "s/^stat::$1: *//p" "$log" | tail -1; }
    echo "$result - $t: ${took} s, $(stat number_of_executed_units) inputs, $(stat average_exec_per_sec) /s, $(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2) edges, peak RSS $(stat peak_rss_mb) MB"
    if [[ $result != ok ]]; then
        tail -40 "$log"
        echo "(log: $log; a crash is saved under fuzz/artifacts/$t/)"
    fi
done
echo "$SUITE: ${fuzzing} s of fuzzing for $n targets (${per} s each, budget ${BUDGET} s, limit ${LIMIT} s)"
if ((fuzzing > LIMIT)); then
    echo "not ok - the fuzzing took ${fuzzing} s, above the limit of ${LIMIT} s"
    failed=$((failed + 1))
fi
echo "$SUITE: $passed passed, $failed failed"
((failed == 0))
