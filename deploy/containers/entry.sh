#!/usr/bin/env bash
# Container entry point: writes this host's Fast DDS profile from the
# environment, then runs one role.
#   TAG_DISCOVERY_SERVER=HOST:PORT   discovery through a Fast DDS Discovery Server
#                                    (HOST an address or a name, e.g. a Kubernetes Service's)
#   TAG_PEERS=ADDR,ADDR,...          or unicast initial peers
#   TAG_ARGS="..."                   more arguments for the role (a Kubernetes ConfigMap's)
#   role: learner ARGS | envsim ARGS | actors [K_U] | actor K K_U | monitor ARGS
#         | discovery-server ADDR|pod PORT   (pod: this pod's own address)
set -euo pipefail
BIN=/opt/tag/bin
PROFILE=/tmp/tag_profile.xml
role=${1:?role: learner, envsim, actors, actor, monitor or discovery-server}
shift
# shellcheck disable=SC2206  # TAG_ARGS is split on spaces, as a command line is
extra=(${TAG_ARGS:-})
set -- "$@" "${extra[@]}"

# The address of a name, waiting up to 120 s for it: a Service's or a pod's
# DNS record may come after this container starts.
resolve() {  # NAME
  local name=$1 address=""
  for ((i = 0; i < 240; i++)); do
    address=$(getent ahostsv4 "$name" | awk 'NR == 1 {print $1}')
    [[ -n $address ]] && { echo "$address"; return 0; }
    sleep 0.5
  done
  echo "entry.sh: '$name' did not resolve within 120 s" >&2
  return 1
}
if [[ $role == discovery-server ]]; then
  address=${1:?address (or pod)}
  [[ $address == pod ]] && address=$(hostname -i | awk '{print $1}')
  exec fast-discovery-server -i 0 -l "$address" -p "${2:?port}"
fi
if [[ -n ${TAG_DISCOVERY_SERVER:-} ]]; then
  host=${TAG_DISCOVERY_SERVER%:*} port=${TAG_DISCOVERY_SERVER##*:}
  [[ $host =~ ^[0-9.]+$ ]] || host=$(resolve "$host")
  /usr/bin/python3 /opt/tag/deploy/qos/make_profile.py --discovery-server "$host:$port" -o "$PROFILE"
elif [[ -n ${TAG_PEERS:-} ]]; then
  /usr/bin/python3 /opt/tag/deploy/qos/make_profile.py --peers "$TAG_PEERS" -o "$PROFILE"
else
  echo "entry.sh: set TAG_DISCOVERY_SERVER or TAG_PEERS" >&2
  exit 2
fi
# Runs a process of the service; SIGTERM or SIGINT stops it. One that exits
# 3 was frozen past its DDS lease (the others dropped it, dds::kExitFrozen):
# it is started afresh (a learner resumes from its run folder's newest
# checkpoint); any other end is the container's, an actor's its UAV's failure.
restart_when_frozen() {  # NAME COMMAND...
  local name=$1 child status
  shift
  trap 'kill -TERM "$child" 2>/dev/null; wait "$child"; exit $?' TERM INT
  while :; do
    "$@" & child=$!
    status=0
    wait "$child" || status=$?  # (set -e would end the script here)
    [ "$status" -eq 3 ] || exit "$status"
    echo "entry.sh: $name was frozen past its DDS lease; starting it afresh" >&2
  done
}
case $role in
  learner) restart_when_frozen learner "$BIN/learner" --profile "$PROFILE" "$@" ;;
  envsim) restart_when_frozen envsim "$BIN/envsim_node" --profile "$PROFILE" "$@" ;;
  # One UAV's actor (a pod of its own on Kubernetes: deleting the pod fails the UAV).
  actor) restart_when_frozen "actor ${1:?agent}" "$BIN/actor" --agent "$1" --agents "${2:?agents}" \
           --profile "$PROFILE" ;;
  # The page must be reachable from outside the container: --bind 0.0.0.0
  # and publish the port (-p 127.0.0.1:8765:8765) to keep it on the host.
  monitor) exec "$BIN/monitor" --profile "$PROFILE" --web-dir /opt/tag/web "$@" ;;
  actors)
    # All UAV actors of a host in one container, as the namespace test runs them,
    # each in a subshell of its own. SIGTERM or SIGINT reaches every one still
    # running; the container's exit code is 0 when each of those stopped
    # cleanly (one that died before, a node failure, does not count).
    n=${1:-4}
    pids=()
    for ((k = 0; k < n; k++)); do
      (restart_when_frozen "actor $k" "$BIN/actor" --agent "$k" --agents "$n" --profile "$PROFILE") &
      pids+=($!)
    done
    stop_actors() {
      local running=() status=0
      for p in "${pids[@]}"; do kill -0 "$p" 2>/dev/null && running+=("$p"); done
      kill "${running[@]}" 2>/dev/null
      for p in "${running[@]}"; do wait "$p" || status=$?; done
      exit "$status"
    }
    trap stop_actors TERM INT
    wait ;;
  *) echo "entry.sh: unknown role '$role'" >&2; exit 2 ;;
esac
