#!/usr/bin/env bash
# Memory-mapped .npy input on vs off (QUATVK_NPY_MMAP=1 / 0): 2,000,000 float32 quaternions ->
# rotation matrices, .npy -> .npy, end to end (process start to exit), paired interleaved runs
# (on, off, on, off, ...; the order alternates each round), min and median of each. Also the
# user + system CPU time of each run and the maximum resident set of one run each
# (/usr/bin/time, Debian package time).
#
#   bench/npy_mmap.sh [QUATVK_BINARY] [ROUNDS] [N]
#   defaults: build/quatvk, 9 rounds, 2000000 rows. QUATVK_DEVICE (e.g. auto, cpu) adds --device.
set -euo pipefail
QVK=${1:-build/quatvk}
ROUNDS=${2:-9}
N=${3:-2000000}
DIR=${BENCH_DIR:-$(mktemp -d /tmp/npy_mmap.XXXXXX)}
DEV=${QUATVK_DEVICE:+--device $QUATVK_DEVICE}
[ -x /usr/bin/time ] || { echo "needs /usr/bin/time (apt-get install time)" >&2; exit 2; }
[ -x "$QVK" ] || { echo "no quatvk binary at $QVK (build first)" >&2; exit 2; }
if [ ! -f "$DIR/q.npy" ]; then
  /usr/bin/python3 - "$DIR" "$N" <<'PYEOF'
import sys, numpy as np
d, n = sys.argv[1], int(sys.argv[2])
np.save(d + "/q.npy", np.random.default_rng(12).normal(size=(n, 4)).astype(np.float32))
PYEOF
fi
now() { date +%s.%N; }
declare -A T
declare -A C
one() {  # mmap(0|1)
  local t0 t1 cpu
  t0=$(now)
  cpu=$( { QUATVK_NPY_MMAP=$1 /usr/bin/time -f '%U %S' "$QVK" convert --from quat --to matrix $DEV -i "$DIR/q.npy" \
           -o "$DIR/out_$1.npy" >/dev/null; } 2>&1 | tail -1)
  t1=$(now)
  T[$1]+="$(awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.3f", b - a}') "
  C[$1]+="$(echo "$cpu" | awk '{printf "%.2f", $1 + $2}') "
}
one 1; one 0; T=(); C=()  # warm-up (page cache, shader cache), not counted
for ((r = 0; r < ROUNDS; r++)); do
  if ((r % 2)); then one 0; one 1; else one 1; one 0; fi
done
cmp "$DIR/out_0.npy" "$DIR/out_1.npy" && echo "outputs identical"
stats() { tr ' ' '\n' | sed '/^$/d' | sort -g | awk '{a[NR]=$1} END {printf "min %.3f s  median %.3f s", a[1], (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
echo "npy_mmap: $N quaternions -> matrices (.npy -> .npy), $ROUNDS paired rounds; quatvk ${DEV:-default device}; load $(cut -d' ' -f1-3 /proc/loadavg)"
for k in 1 0; do printf 'QUATVK_NPY_MMAP=%s  wall %s   (all: %s)\n' "$k" "$(echo "${T[$k]}" | stats)" "${T[$k]}"; done
for k in 1 0; do printf 'QUATVK_NPY_MMAP=%s  user+sys CPU %s   (all: %s)\n' "$k" "$(echo "${C[$k]}" | stats)" "${C[$k]}"; done
for k in 1 0; do
    printf 'QUATVK_NPY_MMAP=%s  max RSS ' "$k"
    QUATVK_NPY_MMAP=$k /usr/bin/time -f '%M KiB' "$QVK" convert --from quat --to matrix $DEV -i "$DIR/q.npy" -o "$DIR/out_$k.npy" 2>&1 | tail -1
done
