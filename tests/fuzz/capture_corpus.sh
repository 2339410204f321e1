#!/usr/bin/env bash
# Captures the wire fuzzer's seed corpus from a real run: a short training
# run on this machine (learner, envsim with 2 environments, 4 actors over
# loopback) with dds_probe --capture listening on every topic; writes
# tests/fuzz/corpus/wire/captured_<kind>.bin.
#   tests/fuzz/capture_corpus.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
BUILD=$(cd "$1" && pwd)
SRC=$(cd "$2" && pwd)
OUT=$SRC/tests/fuzz/corpus/wire
WORK=$(mktemp -d /tmp/tag_capture.XXXXXX)
DDS=(--domain $(($$ % 150 + 60)) --profile "$SRC/deploy/qos/local.xml")
SIM=(--set episode.slots=20)
PIDS=()
cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  rm -rf "$WORK"
}
trap cleanup EXIT
"$BUILD/tests/dds_probe" "${DDS[@]}" --capture "$WORK" --listen 15 >"$WORK/probe.log" 2>&1 &
probe=$!
"$BUILD/services/learner/learner" --run-dir "$WORK/run" --episodes 8 --envs 2 "${SIM[@]}" "${DDS[@]}" \
  >"$WORK/learner.log" 2>&1 &
PIDS+=($!)
"$BUILD/services/envsim/envsim_node" --envs 2 "${SIM[@]}" "${DDS[@]}" >"$WORK/envsim.log" 2>&1 &
PIDS+=($!)
for k in 0 1 2 3; do
  "$BUILD/services/actor/actor" --agent $k "${DDS[@]}" >"$WORK/actor$k.log" 2>&1 &
  PIDS+=($!)
done
wait "$probe"
cat "$WORK/probe.log"
mkdir -p "$OUT"
for f in "$WORK"/captured_*.bin; do cp "$f" "$OUT/"; echo "  $(basename "$f"): $(stat -c %s "$f") bytes"; done
