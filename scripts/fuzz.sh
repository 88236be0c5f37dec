#!/usr/bin/env bash
# Fuzzing: builds the libFuzzer targets (tests/fuzz: CSV reader, .npy reader, option parser) with
# clang, ASan and UBSan in a separate build dir, replays the kept regression inputs, then runs each
# target for a bounded time. Fails on any crash, leak, timeout or sanitizer report.
#   scripts/fuzz.sh                    every target, FUZZ_SECONDS each (default 60)
#   scripts/fuzz.sh csv npy            only these targets
# Environment: FUZZ_SECONDS, FUZZ_BUILD_DIR (default build-fuzz), JOBS (default nproc).
# Needs the build dependencies scripts/quick.sh installs (.ci/run runs it first); adds clang itself.
# New inputs the fuzzer finds stay in FUZZ_BUILD_DIR/corpus (the committed seeds are not touched);
# a crashing input is written to FUZZ_BUILD_DIR/artifacts/ (keep it in tests/fuzz/regressions/).
set -euo pipefail
cd "$(dirname "$0")/.."

# clang and its fuzzer runtime, on top of what scripts/quick.sh installs (only this script needs them).
PACKAGES=(clang libclang-rt-14-dev)
source scripts/install_packages.sh
install_packages fuzz "${PACKAGES[@]}"

build=${FUZZ_BUILD_DIR:-build-fuzz}
seconds=${FUZZ_SECONDS:-60}
targets=("$@")
((${#targets[@]})) || targets=(csv npy args)

CC=clang CXX=clang++ cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DQUATVK_FUZZ=ON \
    -DQUATVK_BUILD_TESTS=OFF -DQUATVK_BUILD_BENCH=OFF >/dev/null
cmake --build "$build" -j "${JOBS:-$(nproc)}" --target "${targets[@]/#/fuzz_}"

export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:allocator_may_return_null=0
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
# One target per core at a time: each fuzzer is single-threaded, so running them side by side
# gives each the same executions as running them one after another, in less wall time.
fuzz_one() {  # fuzz_one TARGET: replays the kept inputs, fuzzes; writes $build/fuzz-TARGET.summary
    local t=$1 bin=$build/fuzz_$1 log=$build/fuzz-$1.log
    mkdir -p "$build/corpus/$t" "$build/artifacts"
    rm -f "$build/fuzz-$t.summary"
    # Inputs that once crashed: each must now pass.
    local kept=()
    shopt -s nullglob
    kept=(tests/fuzz/regressions/"$t"/*)
    shopt -u nullglob
    if ((${#kept[@]})); then
        echo "fuzz: $t: replaying ${#kept[@]} regression input(s)"
        "$bin" -runs=1 "${kept[@]}" >"$build/fuzz-$t-regressions.log" 2>&1 ||
            { cat "$build/fuzz-$t-regressions.log"; echo "fuzz: $t: a regression input fails" >&2; return 1; }
    fi
    echo "fuzz: $t: running for ${seconds} s"
    if ! "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 -print_final_stats=1 \
            -artifact_prefix="$build/artifacts/$t-" "$build/corpus/$t" "tests/fuzz/corpus/$t" >"$log" 2>&1; then
        tail -n 60 "$log"
        echo "fuzz: $t: FAILED (crash, leak, timeout or sanitizer report; input in $build/artifacts/)" >&2
        return 1
    fi
    if grep -q "runtime error:\|ERROR: AddressSanitizer\|ERROR: LeakSanitizer" "$log"; then
        tail -n 60 "$log"
        echo "fuzz: $t: FAILED (sanitizer report)" >&2
        return 1
    fi
    local execs cov
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -n 1 | cut -d' ' -f2)
    echo "$t: ${execs:-?} executions in ${seconds} s, coverage ${cov:-?} edges, corpus $(ls "$build/corpus/$t" | wc -l) new inputs" \
        >"$build/fuzz-$t.summary"
}

# All targets at once by default (FUZZ_PARALLEL to change it): on a 2-core CI machine three targets
# side by side for 60 s each take 60 s of wall time instead of 120 (each still gets ~40 s of CPU).
parallel=${FUZZ_PARALLEL:-${#targets[@]}}
failed=0
for ((i = 0; i < ${#targets[@]}; i += parallel)); do
    pids=()
    for t in "${targets[@]:i:parallel}"; do
        fuzz_one "$t" &
        pids+=($!)
    done
    for pid in "${pids[@]}"; do wait "$pid" || failed=1; done
done
((failed == 0)) || exit 1
summary=()
for t in "${targets[@]}"; do summary+=("$(cat "$build/fuzz-$t.summary")"); done
printf 'fuzz: ok\n'
printf '  %s\n' "${summary[@]}"
