#!/usr/bin/env bash
# fuzz/smoke.sh: a bounded (~60 s of fuzzing, plus the build) run of the `config` fuzz target.
#
# Exits 0 with a note when cargo-fuzz or the toolchain's support for it (sanitizer flags via
# RUSTC_BOOTSTRAP=1 on stable) is unavailable, so CI can call it unconditionally; exits non-zero
# when the fuzzer finds a crash (the input is kept in fuzz/artifacts/config/ and printed) or the
# target does not compile.
#
# Environment: FUZZ_SECONDS (default 60), FUZZ_SANITIZER (default address; none is faster).
set -uo pipefail
cd "$(dirname "$0")/.."

seconds="${FUZZ_SECONDS:-60}"
sanitizer="${FUZZ_SANITIZER:-address}"

note() { echo "fuzz/smoke.sh: $*"; }

if ! command -v cargo >/dev/null 2>&1; then
    note "cargo is not installed; skipping the fuzz smoke run"
    exit 0
fi
if ! command -v cargo-fuzz >/dev/null 2>&1; then
    note "cargo-fuzz is not installed (cargo install cargo-fuzz); skipping the fuzz smoke run"
    exit 0
fi

# cargo-fuzz passes nightly-only flags (-Zsanitizer, -Cpasses=sancov-module...); on a stable
# toolchain RUSTC_BOOTSTRAP=1 lets rustc accept them. Harmless on nightly.
export RUSTC_BOOTSTRAP=1

work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
mkdir -p "$work/corpus" fuzz/artifacts/config

if ! cargo fuzz build -s "$sanitizer" config >"$work/build.log" 2>&1; then
    if grep -qE '^error(\[E[0-9]+\])?: .*(could not compile|mismatched|cannot find|expected)' "$work/build.log" \
        && ! grep -qiE 'only accepted on the nightly|unstable|sanitizer|-Z ' "$work/build.log"; then
        tail -n 40 "$work/build.log"
        note "the fuzz target does not compile"
        exit 1
    fi
    tail -n 15 "$work/build.log"
    note "this toolchain cannot build the fuzz target (no sanitizer/coverage support); skipping"
    exit 0
fi

note "fuzzing the config target for ${seconds}s (sanitizer: $sanitizer)"
cargo fuzz run -s "$sanitizer" config "$work/corpus" fuzz/corpus/config fuzz/regressions -- \
    -dict=fuzz/config.dict -max_total_time="$seconds" -max_len=8192 -timeout=10 \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix=fuzz/artifacts/config/ \
    >"$work/run.log" 2>&1
status=$?
grep -E '^#[0-9]+[[:space:]]+DONE|^stat::number_of_executed_units|^stat::average_exec_per_sec|^stat::new_units_added' "$work/run.log"
if [ "$status" -ne 0 ]; then
    grep -E 'panicked|ERROR|SUMMARY|Test unit written' "$work/run.log" | head -n 20
    for f in fuzz/artifacts/config/*; do
        [ -f "$f" ] || continue
        note "crash input $f:"
        head -c 2000 "$f" | od -c | head -n 40
    done
    note "the fuzzer found a problem (exit $status); reproduce with: RUSTC_BOOTSTRAP=1 cargo fuzz run config <artifact>"
    exit 1
fi
note "no crashes"
