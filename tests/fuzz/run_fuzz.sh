#!/usr/bin/env bash
# Builds the libFuzzer targets with clang (ASan + UBSan, coverage over the
# decoders themselves) and runs each for SECONDS from its seed corpus.
#   tests/fuzz/run_fuzz.sh BUILD_DIR SOURCE_DIR [SECONDS=20] [SEED]
# CTest runs it for 20 s a target with a fixed SEED, so CI is reproducible;
# a longer, exploring run: run_fuzz.sh build . 600   (a new seed each time)
set -euo pipefail
BUILD=$(cd "$1" && pwd)
SRC=$(cd "$2" && pwd)
SECONDS_EACH=${3:-20}
SEED=${4:-0}  # 0: libFuzzer picks one
OUT=$BUILD/fuzz
mkdir -p "$OUT"
CXX=${FUZZ_CXX:-clang++}
FLAGS=(-std=c++20 -O1 -g -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
       -I"$SRC" -I"$BUILD/generated" -I"$BUILD/generated/idl" -I/usr/include/eigen3)
E=$SRC/services/envsim
build() {  # name sources... -- libs...
  local name=$1; shift
  local srcs=() libs=()
  while [[ $# -gt 0 && $1 != -- ]]; do srcs+=("$1"); shift; done
  [[ $# -gt 0 ]] && shift
  libs=("$@")
  if [[ ! -x $OUT/$name || -n $(find "${srcs[@]}" -newer "$OUT/$name" 2>/dev/null) ]]; then
    local objs=()
    for s in "${srcs[@]}"; do
      local o="$OUT/$(basename "${s%.*}").$name.o"
      local extra=()
      [[ $s == */channel_kernel.cc ]] && extra=(-ffast-math -fopenmp-simd)
      "$CXX" "${FLAGS[@]}" "${extra[@]}" -c "$s" -o "$o"
      objs+=("$o")
    done
    "$CXX" "${FLAGS[@]}" "${objs[@]}" "${libs[@]}" -o "$OUT/$name"
  fi
}
build policy_blob_fuzz "$SRC/tests/fuzz/policy_blob_fuzz.cc" "$SRC/common/policy.cc"
build config_fuzz "$SRC/tests/fuzz/config_fuzz.cc" "$E/env/sim_config.cc" "$SRC/common/config_schema.cc" \
  "$SRC/common/phases.cc" -- -lyaml-cpp
build snapshot_fuzz "$SRC/tests/fuzz/snapshot_fuzz.cc" "$E/env/snapshot.cc" "$E/env/sim_config.cc" \
  "$SRC/common/config_schema.cc" "$SRC/common/phases.cc" "$E/model/channel_model.cc" \
  "$E/model/channel_kernel.cc" "$E/model/slot_evaluator.cc" "$E/model/propulsion_model.cc" -- -lyaml-cpp
build wire_fuzz "$SRC/tests/fuzz/wire_fuzz.cc" "$SRC/common/rollout/rollout_codec.cc" \
  "$SRC/common/rollout/step_record.cc" "$SRC/common/wire_checks.cc" \
  "$SRC/common/policy.cc" "$SRC/common/phases.cc" "$SRC/services/monitor/fleet_json.cc" \
  "$BUILD/generated/idl/messages.pb.cc" -- -lprotobuf

passed=0 failed=0
for t in policy_blob snapshot config wire; do
  corpus=$OUT/corpus_$t
  mkdir -p "$corpus"
  cp -n "$SRC/tests/fuzz/corpus/$t/"* "$corpus/" 2>/dev/null || true
  log=$OUT/$t.log
  if "$OUT/${t}_fuzz" -max_total_time="$SECONDS_EACH" -seed="$SEED" -rss_limit_mb=2048 -max_len=65536 \
       -print_final_stats=1 -artifact_prefix="$OUT/crash_${t}_" "$corpus" >"$log" 2>&1; then
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
    echo "fuzz $t: $runs executions in ${SECONDS_EACH} s, 0 crashes"
    passed=$((passed + 1))
  else
    echo "fuzz $t: FAILED (crash input in $OUT/crash_${t}_*)"; tail -30 "$log"
    failed=$((failed + 1))
  fi
done
echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]
