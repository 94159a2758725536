#!/usr/bin/env bash
# Scripted timing of the `dpmm` binary (issue 5, "Speed"): parse time of a
# `linear` file of 474 trajectories x 71 features (44 rows each, 20,856 rows,
# about 30 MB) and end-to-end `dpmm fit` with 200 sweeps of the exact sampler
# (Algorithm 8, m_aux = 3) started from one cluster.
#
# Usage: dpmm-cli/scripts/timing.sh [RUNS]   (from the workspace root; needs python3)
# Uses hyperfine when installed, else bash `time`.
set -euo pipefail
cd "$(dirname "$0")/../.."
runs=${1:-3}
cargo build --release -p dpmm-cli >/dev/null
bin=target/release/dpmm
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 - "$work/big.csv" <<'PY'
import random, sys
random.seed(1)
m, p, n, K = 474, 71, 44, 30
betas = [[random.gauss(0, 1) if random.random() < 0.3 else 0.0 for _ in range(p)] for _ in range(K)]
with open(sys.argv[1], "w") as f:
    f.write("trajectory,y," + ",".join(f"x{j+1}" for j in range(p)) + "\n")
    for i in range(m):
        b = betas[i % K]
        for r in range(n):
            x = [random.gauss(0, 1) for _ in range(p)]
            y = sum(a * c for a, c in zip(x, b)) + random.gauss(0, 0.1)
            f.write(f"traj{i},{y!r}," + ",".join(repr(v) for v in x) + "\n")
PY
ls -l "$work/big.csv"
parse="$bin check $work/big.csv"
fit="$bin fit $work/big.csv --out $work/run --force --samples 200 --burn-in 0 --chains 1 --init one --no-plots -q"
if command -v hyperfine >/dev/null; then
  hyperfine --runs "$runs" "$parse" "$fit"
else
  for cmd in "$parse" "$fit"; do
    echo "== $cmd"
    for _ in $(seq "$runs"); do /usr/bin/time -f "%e s elapsed, %U s user, %M KB" $cmd; done
  done
fi
python3 -c "import json,sys; s=json.load(open(sys.argv[1])); print('posterior of K over the 200 sweeps:', s['posterior_k'], 'wall', round(s['wall_time_seconds'],2), 's')" "$work/run/summary.json"
