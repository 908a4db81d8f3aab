#!/usr/bin/env bash
# Speed-up of MPI evaluation of trial points: the seed's test function with
# 20 ms of CPU work added to every evaluation, searched by globex for 800
# trial points, serially (one thread) and on 1 + 2 MPI ranks (rank 0 runs the
# searcher; 2 workers). Prints both wall times, the speed-up, and whether the
# two results are identical. Needs a build with `--features mpi`.
# Usage: scripts/bench-mpi.sh [EVALS] [BUSY_MS] [SEARCHER] [SETTING=VALUE ...]
# (for example `scripts/bench-mpi.sh 800 20 globex polisher=1`: compass polishing)
set -euo pipefail
cd "$(dirname "$0")/.."
evals=${1:-800}
busy=${2:-20}
searcher=${3:-globex}
shift $(( $# < 3 ? $# : 3 ))
sets=(); for kv in "$@"; do sets+=(--set "$kv"); done
cargo build --release --features mpi --quiet
bin=target/release/imita
args=(--no-db search --function paper --extremes 4 --seed 0 --max-evals "$evals" --busy-ms "$busy" --searcher "$searcher" "${sets[@]}" --json)
if [ "$(id -u)" = 0 ]; then export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1; fi
t0=$(date +%s.%N); "$bin" "${args[@]}" --threads 1 > /tmp/imita-bench-serial.json; t1=$(date +%s.%N)
mpirun --oversubscribe -n 3 "$bin" --mpi "${args[@]}" > /tmp/imita-bench-mpi.json; t2=$(date +%s.%N)
serial=$(echo "$t1 - $t0" | bc -l); farmed=$(echo "$t2 - $t1" | bc -l)
printf 'serial (1 thread): %.2f s\nmpirun -n 3 (1 + 2 ranks): %.2f s\nspeed-up: %.2fx\n' "$serial" "$farmed" "$(echo "$serial / $farmed" | bc -l)"
if cmp -s /tmp/imita-bench-serial.json /tmp/imita-bench-mpi.json; then echo "results: identical"; else echo "results: DIFFER"; exit 1; fi
