#!/usr/bin/env bash
# File-to-file conversion, end to end (process start to exit): 2,000,000 quaternions -> rotation
# matrices with `quatvk convert`, .npy -> .npy and CSV -> CSV, against numpy + scipy
# (load, Rotation.from_quat(q).as_matrix(), save; Python start-up included), interleaved
# passes in the same run, medians printed. Figures are only meaningful on a quiet machine.
#
#   bench/convert_file.sh [QUATVK_BINARY] [ROUNDS] [N]
#   defaults: build/quatvk, 7 rounds, 2000000 rows. QUATVK_DEVICE (e.g. cpu) adds --device.
set -euo pipefail
QVK=${1:-build/quatvk}
ROUNDS=${2:-7}
N=${3:-2000000}
PY=/usr/bin/python3
DIR=${BENCH_DIR:-$(mktemp -d /tmp/convert_file.XXXXXX)}
DEV=${QUATVK_DEVICE:+--device $QUATVK_DEVICE}

[ -x "$QVK" ] || { echo "no quatvk binary at $QVK (build first)" >&2; exit 2; }
if [ ! -f "$DIR/q.npy" ] || [ ! -f "$DIR/q.csv" ]; then
  "$PY" - "$DIR" "$N" <<'PYEOF'
import sys, numpy as np
d, n = sys.argv[1], int(sys.argv[2])
q = np.random.default_rng(12).normal(size=(n, 4)).astype(np.float32)
np.save(d + "/q.npy", q)
np.savetxt(d + "/q.csv", q, fmt="%.9g", delimiter=",")
PYEOF
fi

cat > "$DIR/scipy_npy.py" <<'PYEOF'
import sys, numpy as np
from scipy.spatial.transform import Rotation
q = np.load(sys.argv[1])
np.save(sys.argv[2], Rotation.from_quat(q).as_matrix().reshape(-1, 9).astype(np.float32))
PYEOF
cat > "$DIR/scipy_csv.py" <<'PYEOF'
import sys, numpy as np
from scipy.spatial.transform import Rotation
q = np.loadtxt(sys.argv[1], delimiter=",", dtype=np.float64)
np.savetxt(sys.argv[2], Rotation.from_quat(q).as_matrix().reshape(-1, 9), fmt="%.9g", delimiter=",")
PYEOF

now() { date +%s.%N; }
declare -A T
run() {  # name command...
  local name=$1; shift
  local t0 t1
  t0=$(now); "$@" >/dev/null; t1=$(now)
  T[$name]+="$(awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.3f", b - a}') "
}
# One warm-up pass of each (page cache, driver shader cache), not counted.
"$QVK" convert --from quat --to matrix $DEV -i "$DIR/q.npy" -o "$DIR/out_q.npy"
"$PY" "$DIR/scipy_npy.py" "$DIR/q.npy" "$DIR/out_s.npy"
for ((r = 0; r < ROUNDS; r++)); do
  run quatvk_npy "$QVK" convert --from quat --to matrix $DEV -i "$DIR/q.npy" -o "$DIR/out_q.npy"
  run scipy_npy "$PY" "$DIR/scipy_npy.py" "$DIR/q.npy" "$DIR/out_s.npy"
  run quatvk_csv "$QVK" convert --from quat --to matrix $DEV -i "$DIR/q.csv" -o "$DIR/out_q.csv"
  run scipy_csv "$PY" "$DIR/scipy_csv.py" "$DIR/q.csv" "$DIR/out_s.csv"
done
median() { tr ' ' '\n' | sed '/^$/d' | sort -g | awk '{a[NR]=$1} END {print (NR%2 ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2)}'; }
echo "convert_file: $N quaternions -> matrices, $ROUNDS interleaved rounds, median seconds (process start to exit)"
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ //'); quatvk ${DEV:-default device}"
for k in quatvk_npy scipy_npy quatvk_csv scipy_csv; do
  printf '%-11s %8.3f s   (all: %s)\n' "$k" "$(echo "${T[$k]}" | median)" "${T[$k]}"
done
