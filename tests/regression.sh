#!/usr/bin/env bash
# Numeric regression: run every built-in scenario through `verify`, then
# `report --check` against tests/regression-baseline.json (every registered model, every built-in scenario). A check failing by design (car thesis-circle,
# sls stabilize-aggressive) is recorded in the baseline as such; any change beyond tolerance,
# a flipped pass flag or a missing metric fails. Usage: regression.sh VERIFY REPORT OUTDIR
set -u
VERIFY=$1
REPORT=$2
OUT=$3
rm -rf "$OUT"
mkdir -p "$OUT/runs"
for model in $("$VERIFY" --list-models | awk '{print $1}'); do
  for sc in $("$VERIFY" --model "$model" --list | awk '{print $1}'); do
    "$VERIFY" --model "$model" --scenario "$sc" --out "$OUT/runs" --quiet > "$OUT/runs/$model-$sc.stdout"
    rc=$?
    if [ "$rc" -gt 1 ]; then
      echo "regression: verify --model $model --scenario $sc exited $rc" >&2
      exit 1
    fi
  done
done
"$REPORT" "$OUT"/runs/*.h5 --check --out "$OUT"
