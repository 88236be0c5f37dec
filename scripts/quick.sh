#!/usr/bin/env bash
# quatvk quick start: installs what is missing (Debian 12 packages), builds, then
#   scripts/quick.sh demo            runs `quatvk demo`: a built-in motion-capture session on the GPU, with a report
#                                    (builds the CLI and the Python module, importable with PYTHONPATH=build/python)
#   scripts/quick.sh test            runs the whole test suite (CTest, lavapipe, validation layer)
#   scripts/quick.sh sanitize        builds the tests with ASan + UBSan and runs them
#   scripts/quick.sh tsan            builds the tests with ThreadSanitizer (build-tsan) and runs the
#                                    concurrency tests ("threads:" names; lavapipe under TSan is
#                                    slow) and the CLI's threaded CSV reader/formatter/writer tests
#   scripts/quick.sh <cmd> [args]    runs `quatvk <cmd> [args]`
# Environment: BUILD_DIR (default build, or build-asan for sanitize, build-tsan for tsan), JOBS
# (default nproc), QUATVK_THREAD_SECONDS (tsan: seconds of the 8-thread test, default 4).
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(build-essential cmake ninja-build pkg-config
          libvulkan-dev libvulkan-volk-dev mesa-vulkan-drivers vulkan-validationlayers
          glslang-tools libglm-dev catch2 libeigen3-dev
          pybind11-dev python3-dev python3-numpy python3-scipy python3-pytest python3-dask python3-distributed
          python3-pip python3-setuptools python3-wheel python3-venv python3-transforms3d
          nlohmann-json3-dev libfast-float-dev zlib1g-dev libxml2-utils chromium assimp-testmodels)

source scripts/install_packages.sh

build() {  # build DIR TARGET [cmake args...]   (TARGET "all" = everything)
    local dir=$1 target=$2; shift 2
    cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
    cmake --build "$dir" -j "${JOBS:-$(nproc)}" --target "$target"
}

run_tests() {  # run_tests DIR [ctest arguments]
    # One lavapipe thread per test process: ctest runs as many processes as there are cores.
    # In CI a missing Vulkan device is a failure, never a skip.
    if [[ "${CI:-}" == true ]]; then export QUATVK_REQUIRE_DEVICE=1; fi
    export LP_NUM_THREADS=1
    # The tests run on lavapipe (Mesa's software Vulkan), also on machines that have a GPU.
    local icd
    icd=$(ls /usr/share/vulkan/icd.d/lvp_icd.*.json 2>/dev/null | head -n 1 || true)
    if [[ -n $icd ]]; then export VK_ICD_FILENAMES=$icd VK_DRIVER_FILES=$icd; fi
    local dir=$1; shift
    (cd "$dir" && ctest -j "${JOBS:-$(nproc)}" --output-on-failure --timeout 600 --no-tests=error "$@")
}

# The sanitizer builds: -O1 (what the sanitizers' documentation advises) and line tables only (-g1:
# file and line in every report, no variable info). Against -O2 -g this halves their compile time
# (an ASan + UBSan test file: 39 s -> 19 s; docs/contributing.md, "Where CI's time goes").
SANITIZED_BUILD=(-DCMAKE_BUILD_TYPE=RelWithDebInfo "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG"
    "-DCMAKE_C_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG")

cmd=${1:-demo}
[[ $# -gt 0 ]] && shift
install_packages quatvk "${PACKAGES[@]}"
case "$cmd" in
    test)
        build "${BUILD_DIR:-build}" all -DQUATVK_BUILD_TESTS=ON -DQUATVK_SANITIZE=OFF
        run_tests "${BUILD_DIR:-build}"
        ;;
    sanitize)
        build "${BUILD_DIR:-build-asan}" all -DQUATVK_SANITIZE=ON -DQUATVK_BUILD_TESTS=ON -DQUATVK_BUILD_BENCH=OFF \
            "${SANITIZED_BUILD[@]}"
        # lavapipe and the validation layer are not built with ASan: leak checks would report
        # their allocations, so only errors in quatvk's own code stop the run.
        # The "syncval:" copies of the GPU tests run the same quatvk code as the plain ones, only the
        # validation layer differs; the plain build runs both, this one the plain ones under ASan.
        # The report's rendering in headless Chromium is the browser's work, not quatvk's: the demo's
        # other tests run its code under ASan, the plain build checks the rendering.
        ASAN_OPTIONS=detect_leaks=0 UBSAN_OPTIONS=print_stacktrace=1 run_tests "${BUILD_DIR:-build-asan}" \
            -E '^(syncval|python-syncval):|renders in headless Chromium'
        ;;
    tsan)
        build "${BUILD_DIR:-build-tsan}" quatvk_tests -DQUATVK_SANITIZE=thread -DQUATVK_BUILD_TESTS=ON -DQUATVK_BUILD_BENCH=OFF \
            "${SANITIZED_BUILD[@]}"
        # Reports from inside lavapipe, the loader and the validation layer (not built with TSan,
        # so their own locking is invisible to it) are suppressed by tests/tsan.supp; a report in
        # quatvk's code fails the run (halt_on_error, exitcode 66).
        export TSAN_OPTIONS="suppressions=$PWD/tests/tsan.supp halt_on_error=1 exitcode=66 second_deadlock_stack=1"
        export QUATVK_THREAD_SECONDS=${QUATVK_THREAD_SECONDS:-4}
        # plus the CLI's CSV reader, formatter and writer threads (in-process tests of host/cli/io/)
        run_tests "${BUILD_DIR:-build-tsan}" -R "^threads:|^table reader: CSV|^table writer: CSV|^csv parse:"
        ;;
    *)
        build "${BUILD_DIR:-build}" quatvk_cli -DQUATVK_SANITIZE=OFF
        if [[ $cmd == demo ]] && grep -q '^QUATVK_BUILD_PYTHON:BOOL=ON' "${BUILD_DIR:-build}/CMakeCache.txt"; then
            # the Python module too: the README's next example imports it from build/python
            cmake --build "${BUILD_DIR:-build}" -j "${JOBS:-$(nproc)}" --target quatvk_python
        fi
        exec "${BUILD_DIR:-build}/quatvk" "$cmd" "$@"
        ;;
esac
