#!/usr/bin/env bash
# The README's MPI scale table: `dpmm mpi-fit` (slice sampler, cargo feature
# `mpi`) on M simulated trajectories (scale_input.py: 5 attractor behaviours,
# 23 2-D points = 44 rows each; --features poly:3, p = 10) on 1..R ranks:
# seconds per sweep, bytes rank 0 sends per sweep, peak RSS per rank, and a
# byte-for-byte check that every rank count wrote the same trace and labels.
# Usage: dpmm-cli/tests/mpi_scale.sh [M] [SWEEPS] [MAX_RANKS]
set -euo pipefail
M=${1:-100000}; SWEEPS=${2:-20}; R=${3:-3}
cd "$(dirname "$0")/../.."
cargo build --release -p dpmm-cli --features mpi
BIN=${CARGO_TARGET_DIR:-target}/release/dpmm
W=$(mktemp -d)
python3 dpmm-cli/tests/scale_input.py "$M" "$W/in.csv"
for n in $(seq 1 "$R"); do
  mpirun --allow-run-as-root --oversubscribe -np "$n" /usr/bin/time -f "peak_kb %M" \
    "$BIN" mpi-fit "$W/in.csv" --features poly:3 --out "$W/r$n" --sweeps "$SWEEPS" --seed 5 \
    2> "$W/time$n"
  peak=$(grep -o 'peak_kb [0-9]*' "$W/time$n" | awk '{ if ($2 > m) m = $2 } END { print m }')
  echo "ranks $n: $(cat "$W/r$n/comm.json") max peak RSS per rank ${peak} KB"
  cmp "$W/r1/trace.csv" "$W/r$n/trace.csv"
  cmp "$W/r1/labels.csv" "$W/r$n/labels.csv"
done
echo "all rank counts wrote the same trace.csv and labels.csv"
rm -rf "$W"
