#!/usr/bin/env bash
# The attribution study's final runs in two lanes, seed after seed (f50
# before f0 for each seed, as its protocol says): run lane A and lane B side
# by side, each a sequence of deploy/study/lane.sh calls. A run already
# collected into docs/results (on any machine) is skipped, and one cut off
# resumes from its checkpoint in RUNS_ROOT, so the same command goes on
# where a stopped one left off.
#
#   deploy/study/attribution_lanes.sh A|B FIRST_SEED LAST_SEED
#   RUNS_ROOT (default runs/): each plan's runs go to RUNS_ROOT/<plan>;
#   BIN_DIR (default build/) as for experiments.py.
#
# Example, both lanes from seed 1003 to the last:
#   nohup setsid deploy/study/attribution_lanes.sh A 1003 1010 > runs/lane-A.log 2>&1 &
#   nohup setsid deploy/study/attribution_lanes.sh B 1003 1010 > runs/lane-B.log 2>&1 &
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
if (($# != 3)) || [[ ! $1 =~ ^[AB]$ ]] || [[ ! $2 =~ ^[0-9]+$ ]] || [[ ! $3 =~ ^[0-9]+$ ]]; then
  sed -n '2,15p' "$0" >&2
  exit 2
fi
lane_name=$1 first=$2 last=$3
runs_base="${RUNS_ROOT:-$ROOT/runs}"
out="$ROOT/docs/results/attribution-2026-12-25"

lane() {  # PLAN METHOD:SEED...
  local plan=$1 entry todo=()
  shift
  for entry in "$@"; do
    if [[ -f "$out/$plan/runs/${entry%%:*}-urban-s${entry##*:}.evaluation.csv.gz" ]]; then
      echo "[lanes] $plan $entry: collected already"
    else
      todo+=("$entry")
    fi
  done
  ((${#todo[@]})) || return 0
  RUNS_ROOT="$runs_base/$plan" "$ROOT/deploy/study/lane.sh" "$plan" "$out/$plan" "${todo[@]}" ||
    echo "[lanes] lane $plan ${todo[*]} exited $?"
}

for ((s = first; s <= last; s++)); do
  # The learners split so that the two lanes take about as long; the
  # baselines only fly the evaluation tasks (seconds to a minute).
  if [[ $lane_name == A ]]; then
    lane attribution-k16-f50 tag-mappo:$s mlp-mappo:$s mlp-mappo-as-narrow:$s kmeans:$s hover:$s
    lane attribution-k16-f0 tag-mappo:$s mlp-mappo:$s mlp-mappo-as-narrow:$s kmeans:$s hover:$s
  else
    lane attribution-k16-f50 tag-mappo-mean:$s mlp-mappo-as:$s tag-mappo-frozen-critic:$s greedy:$s random:$s
    lane attribution-k16-f0 tag-mappo-mean:$s mlp-mappo-as:$s greedy:$s random:$s
  fi
done
