#!/usr/bin/env bash
# One lane of a study: its runs one after another, each trained, evaluated
# and collected into the work tree before the next starts, so that a machine
# lost mid-study loses at most the run in flight. Two lanes side by side use
# both cores of these machines; every step resumes where it stopped.
#
#   deploy/study/lane.sh PLAN OUT METHOD:SEED...
#     PLAN   a plan of deploy/study/plans/ (attribution-select-k16)
#     OUT    the folder `attribution.py collect` writes into
#   RUNS_ROOT (default runs/) and BIN_DIR (default build/) as for experiments.py.
#
# Example, the two lanes of the selection at K_U = 16:
#   nohup setsid deploy/study/lane.sh attribution-select-k16 \
#     docs/results/attribution-2026-12-25/attribution-select-k16 \
#     mlp-mappo-t0:201 mlp-mappo-t0:202 > runs/lane-a.log 2>&1 &
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
if (($# < 3)); then
  sed -n '2,15p' "$0" >&2
  exit 2
fi
plan="$1" out="$2"
shift 2
runs_root="${RUNS_ROOT:-$ROOT/runs}"
bin_dir="${BIN_DIR:-$ROOT/build}"
for entry in "$@"; do
  if [[ ! "$entry" =~ ^([A-Za-z0-9-]+):([0-9]+)$ ]]; then
    echo "lane: error: '$entry' is not METHOD:SEED (for example tag-mappo-t2:201)" >&2
    exit 2
  fi
done

for entry in "$@"; do
  method="${entry%%:*}" seed="${entry##*:}"
  echo "[lane] $(date -u +%FT%TZ) $method seed $seed: train and evaluate"
  # A non-learning baseline is only flown in the evaluation tasks: its
  # 5000 training episodes would teach it nothing (greedy: hours at K_U = 16).
  if PYTHONPATH="$ROOT/deploy" /usr/bin/python3 -c \
    "import sys; from tagtools.methods import BASELINES; sys.exit(0 if sys.argv[1] in BASELINES else 1)" \
    "$method"; then
    echo "[lane] $method is a baseline: no training"
  else
    /usr/bin/python3 "$ROOT/deploy/study/experiments.py" run "$plan" --jobs 1 \
      --methods "$method" --seeds "$seed" --stage train --runs-root "$runs_root" --bin-dir "$bin_dir"
  fi
  /usr/bin/python3 "$ROOT/deploy/study/experiments.py" run "$plan" --jobs 1 \
    --methods "$method" --seeds "$seed" --stage evaluation --runs-root "$runs_root" --bin-dir "$bin_dir"
  /usr/bin/python3 "$ROOT/deploy/study/attribution.py" collect "$plan" \
    --runs-root "$runs_root" --out "$out"
  echo "[lane] $(date -u +%FT%TZ) $method seed $seed: done"
done
