#!/usr/bin/env bash
# bench/mpi_balance.sh — does a 2-rank campaign finish in (summed run time) / 2 when its runs differ
# 10x in length? Runs bench/campaigns/sls-mpi-balance.json (SLS figure-8 at 2000 Hz and 100 Hz,
# alternating: the adversarial case for handing runs out by index) in one process and under
# `mpirun -n 2` (one thread per rank), and prints each job's wall time, the runs and summed run
# time per rank (the campaign JSON's timing section) and wall / (summed run time / ranks).
#   bash bench/mpi_balance.sh [BUILD_DIR]        (default: build)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
build="$(cd "${1:-$here/../build}" && pwd)"
spec="$here/campaigns/sls-mpi-balance.json"
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
export OMP_NUM_THREADS=1 OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
"$build/verify" --model sls --campaign "$spec" --threads 1 --quiet --out "$out/one" >/dev/null 2>&1 || true
mpirun --oversubscribe -n 2 -x OMP_NUM_THREADS "$build/verify" --model sls --campaign "$spec" --threads 1 --quiet \
  --out "$out/two" >/dev/null 2>&1 || true
for job in one two; do
  python3 - "$out/$job/sls-mpi-balance.campaign.json" "$job" <<'PY'
import json, sys
t = json.load(open(sys.argv[1]))["timing"]
busy, ranks = t["busy_s_per_rank"], t["ranks"]
print(f"{sys.argv[2]}: {ranks} rank(s), wall {t['wall_s']:.2f} s, runs per rank {t['runs_per_rank']}, "
      f"run time per rank {[round(b, 2) for b in busy]} s, wall / (sum / ranks) = {t['wall_s'] / (sum(busy) / ranks):.3f}")
PY
done
