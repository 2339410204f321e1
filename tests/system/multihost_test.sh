#!/usr/bin/env bash
# Three hosts on this machine: network namespaces this test creates (a bridge
# in a fourth namespace joins them; addresses exist only inside them) run the
# learner, the envsim and the 4 actors.  For each discovery choice (initial
# peers; a Fast DDS Discovery Server) a short training run completes, actor 2
# is SIGKILLed on its host mid-episode and its UAV fails.  With the Discovery
# Server (the containers' discovery), envsim and then the learner are also
# frozen past their DDS lease: each exits 3 and is started again as the
# containers' entry.sh would; the new envsim has never heard actor 2 (dead
# before it started) and fails its UAV at the first deadline instead of
# taking it for a wedged transport, and it cuts off the iteration the old
# learner start commanded once the resumed learner commands.  Every process
# and namespace the test made is removed at the end, whatever happens.
#   multihost_test.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
BUILD=$1
SRC=$2
[[ $(id -u) -eq 0 ]] || { echo "multihost_test: needs root (ip netns)"; exit 1; }
command -v ip >/dev/null || { echo "multihost_test: needs iproute2"; exit 1; }

TAG="tg$$"                       # unique per run: namespaces, links
HOSTS=(learner envsim actors)
ADDR=(10.231.0.1 10.231.0.2 10.231.0.3)
WORK=$(mktemp -d /tmp/tag_multihost.XXXXXX)
PIDS=()

cleanup() {
  for p in "${PIDS[@]}"; do kill -9 "$p" 2>/dev/null || true; done
  for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
  for h in "${HOSTS[@]}" sw; do ip netns del "$TAG-$h" 2>/dev/null || true; done
  if [[ ${KEEP_WORK:-0} != 1 ]]; then rm -rf "$WORK"; fi
}
trap cleanup EXIT

# The network: a bridge in namespace sw, one veth per host.
ip netns add "$TAG-sw"
ip netns exec "$TAG-sw" ip link add br0 type bridge
ip netns exec "$TAG-sw" ip link set br0 up
for i in 0 1 2; do
  ns="$TAG-${HOSTS[$i]}"
  ip netns add "$ns"
  ip link add "$TAG${i}a" type veth peer name "$TAG${i}b"
  ip link set "$TAG${i}a" netns "$ns"
  ip link set "$TAG${i}b" netns "$TAG-sw"
  ip netns exec "$TAG-sw" ip link set "$TAG${i}b" master br0 up
  ip netns exec "$ns" ip link set lo up
  ip netns exec "$ns" ip link set "$TAG${i}a" name eth0
  ip netns exec "$ns" ip addr add "${ADDR[$i]}/24" dev eth0
  ip netns exec "$ns" ip link set eth0 up
done

run_on() {  # host log cmd...: start cmd in host's namespace, remember its PID
  local host=$1 log=$2
  shift 2
  ip netns exec "$TAG-$host" "$@" >"$log" 2>&1 &
  PIDS+=($!)
  LAST_PID=$!
}

wait_for() {  # file text seconds
  local end=$((SECONDS + $3))
  while ((SECONDS < end)); do grep -q "$2" "$1" 2>/dev/null && return 0; sleep 0.1; done
  echo "multihost_test: '$2' did not appear in $1"; tail -5 "$1"; return 1
}

freeze() {  # pid: SIGSTOP 1.5 s (past the lease less an announcement), then SIGCONT;
  # the process must exit 3 (dds::kExitFrozen)
  local status=0
  kill -STOP "$1"; sleep 1.5; kill -CONT "$1"
  wait "$1" || status=$?
  [[ $status -eq 3 ]] || { echo "multihost_test: PID $1 exited $status after its freeze, expected 3"; exit 1; }
}

count() { grep -c "$2" "$1" || true; }  # file text: lines holding text

one_run() {  # mode: peers | server
  local mode=$1 dir="$WORK/$1" profile episodes=8
  [[ $mode == server ]] && episodes=200  # time for the freezes and restarts
  mkdir -p "$dir"
  profile="$dir/profile.xml"
  if [[ $mode == peers ]]; then
    /usr/bin/python3 "$SRC/deploy/qos/make_profile.py" --peers "$(IFS=,; echo "${ADDR[*]}")" -o "$profile"
  else
    /usr/bin/python3 "$SRC/deploy/qos/make_profile.py" --discovery-server "${ADDR[0]}:11811" -o "$profile"
    run_on learner "$dir/server.log" fast-discovery-server -i 0 -l "${ADDR[0]}" -p 11811
  fi
  local sim=(--set episode.slots=40 --set failure.mode=none)
  local dds=(--domain 7 --profile "$profile")
  local learner_cmd=("$BUILD/services/learner/learner" --run-dir "$dir/run" --episodes "$episodes"
                     --envs 2 "${sim[@]}" "${dds[@]}")
  run_on learner "$dir/learner.log" "${learner_cmd[@]}"
  local learner=$LAST_PID
  run_on envsim "$dir/envsim.log" "$BUILD/services/envsim/envsim_node" --envs 2 \
    --fault 2:2:10 "${sim[@]}" "${dds[@]}"
  local envsim=$LAST_PID
  declare -A actor
  for k in 0 1 2 3; do
    run_on actors "$dir/actor$k.log" "$BUILD/services/actor/actor" --agent $k "${dds[@]}"
    actor[$k]=$LAST_PID
  done
  wait_for "$dir/envsim.log" "FAULT kill-actor 2" 90
  kill -9 "${actor[2]}"
  wait_for "$dir/envsim.log" "actor 2 lost liveliness" 10
  if [[ $mode == server ]]; then
    freeze "$envsim"
    run_on envsim "$dir/envsim2.log" "$BUILD/services/envsim/envsim_node" --envs 2 "${sim[@]}" "${dds[@]}"
    # It starts the old learner's iteration and waits at slot 0 for actor 2
    # (up to 30 s): the learner is frozen meanwhile.
    wait_for "$dir/envsim2.log" "waiting for the learner" 30
    sleep 1
    freeze "$learner"
    run_on learner "$dir/learner2.log" "${learner_cmd[@]}"
    learner=$LAST_PID
  fi
  local end=$((SECONDS + 120))
  while kill -0 "$learner" 2>/dev/null && ((SECONDS < end)); do sleep 0.2; done
  if kill -0 "$learner" 2>/dev/null; then echo "multihost_test [$mode]: learner did not finish"; exit 1; fi
  wait "$learner" || { echo "multihost_test [$mode]: learner failed"; tail "$dir/learner.log"; exit 1; }
  local rows alive
  rows=$(($(wc -l <"$dir/run/metrics.csv") - 1))
  # Episodes from the killed one on: at least one ends with the UAV down
  # (a short episode may end before the 0.5 s detection; the next starts without it).
  alive=$(awk -F, 'NR>=4 && $13==3 {n++} END {print n+0}' "$dir/run/metrics.csv")
  [[ $rows -eq $episodes ]] || { echo "multihost_test [$mode]: $rows episodes, expected $episodes"; exit 1; }
  [[ $alive -ge 1 ]] || { echo "multihost_test [$mode]: no episode after the kill ended with 3 UAVs"; exit 1; }
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
  for p in "${PIDS[@]}"; do wait "$p" 2>/dev/null || true; done
  PIDS=()
  if [[ $mode == server ]]; then
    local log="$dir/envsim2.log" n
    grep -q "learner: resumed at episode" "$dir/learner2.log" || { echo "multihost_test: the learner did not resume"; exit 1; }
    n=$(count "$log" "actor 2 has not answered this envsim")
    [[ $n -eq 1 ]] || { echo "multihost_test: the new envsim failed actor 2's UAV $n times, expected once"; tail "$log"; exit 1; }
    n=$(count "$log" "FAULT replace-actor")
    [[ $n -eq 0 ]] || { echo "multihost_test: the new envsim asked for $n actor replacements, expected none"; tail "$log"; exit 1; }
    n=$(count "$log" "cut off: start")
    [[ $n -eq 1 ]] || { echo "multihost_test: $n iterations cut off, expected the old learner start's one"; tail "$log"; exit 1; }
    echo "multihost [$mode]: envsim and the learner frozen 1.5 s, exited 3 and started again; the new envsim failed the UAV of actor 2 (never heard), cut off the old learner start's iteration"
  fi
  echo "multihost [$mode]: $episodes episodes on 3 hosts; actor 2 killed on its host, its UAV failed"
}

one_run peers
one_run server
echo "2 passed, 0 failed"
