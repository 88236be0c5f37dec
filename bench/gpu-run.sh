#!/usr/bin/env bash
# The full `quatvk bench` on a machine with a real GPU (NVIDIA or AMD) and its Vulkan driver:
# builds the quatvk tool in Release (through scripts/quick.sh, which also installs the missing
# Debian packages), refuses to go on unless the chosen Vulkan device is a GPU, runs the full bench
# on it and writes the JSON, the SVG, the printed table and the README table (perf.md).
#
#   bash bench/gpu-run.sh [OUT_DIR]          (default OUT_DIR: bench-gpu-<date>)
# Environment: BUILD_DIR (default build-gpu), QUATVK_DEVICE (default: the best device, which is
# a discrete or integrated GPU wherever one is present), BENCH_ARGS (extra `quatvk bench` options).
# Needs: the packages of scripts/quick.sh (it installs what is missing) and the GPU's Vulkan ICD
# (NVIDIA driver, or Mesa RADV: mesa-vulkan-drivers). Budget: build ~2 min, bench < 5 min.
set -euo pipefail
cd "$(dirname "$0")/.."
out=${1:-bench-gpu-$(date -u +%Y%m%dT%H%M%SZ)}
build=${BUILD_DIR:-build-gpu}
mkdir -p "$out"

# No lavapipe here: the point is the GPU. Refuse to publish CPU-device figures as GPU ones.
unset VK_ICD_FILENAMES VK_DRIVER_FILES LP_NUM_THREADS QUATVK_VALIDATION
# scripts/quick.sh installs the missing Debian packages, builds quatvk in Release, runs `quatvk devices`.
BUILD_DIR=$build bash scripts/quick.sh devices | tee "$out/devices.txt"
type=$("$build/quatvk" devices --json | /usr/bin/python3 -c \
    'import json,sys; d=json.load(sys.stdin); print(next((x["type"] for x in d["devices"] if x["chosen"]), "none"))')
if [[ $type != discrete && $type != integrated ]]; then
    echo "gpu-run.sh: the chosen Vulkan device is '$type', not a GPU (set QUATVK_DEVICE, install the driver's ICD)" >&2
    exit 3
fi
# shellcheck disable=SC2086
timeout 600 "$build/quatvk" bench --json "$out/bench.json" --svg "$out/bench.svg" ${BENCH_ARGS:-} | tee "$out/bench.txt"
/usr/bin/python3 scripts/perf_table.py "$out/bench.json" > "$out/perf.md"
echo "gpu-run.sh: wrote $out/bench.json, $out/bench.svg, $out/bench.txt, $out/perf.md"
