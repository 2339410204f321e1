#!/usr/bin/env bash
# Container entry point: writes this host's Fast DDS profile from the
# environment, then runs one role.
#   TAG_DISCOVERY_SERVER=ADDR:PORT   discovery through a Fast DDS Discovery Server
#   TAG_PEERS=ADDR,ADDR,...          or unicast initial peers
#   role: learner ARGS | envsim ARGS | actors [K_U] | discovery-server ADDR PORT
set -euo pipefail
BIN=/opt/tag/build/services
PROFILE=/tmp/tag_profile.xml
role=${1:?role: learner, envsim, actors or discovery-server}
shift
if [[ $role == discovery-server ]]; then
  exec fast-discovery-server -i 0 -l "${1:?address}" -p "${2:?port}"
fi
if [[ -n ${TAG_DISCOVERY_SERVER:-} ]]; then
  /usr/bin/python3 /opt/tag/deploy/make_profile.py --discovery-server "$TAG_DISCOVERY_SERVER" -o "$PROFILE"
elif [[ -n ${TAG_PEERS:-} ]]; then
  /usr/bin/python3 /opt/tag/deploy/make_profile.py --peers "$TAG_PEERS" -o "$PROFILE"
else
  echo "container_entry: set TAG_DISCOVERY_SERVER or TAG_PEERS" >&2
  exit 2
fi
case $role in
  learner) exec "$BIN/learner/learner" --profile "$PROFILE" "$@" ;;
  envsim) exec "$BIN/envsim/envsim_node" --profile "$PROFILE" "$@" ;;
  actors)
    # All UAV actors of a host in one container, as the namespace test runs them;
    # SIGTERM reaches every one.
    n=${1:-4}
    pids=()
    for ((k = 0; k < n; k++)); do "$BIN/actor/actor" --agent "$k" --agents "$n" --profile "$PROFILE" & pids+=($!); done
    trap 'kill "${pids[@]}" 2>/dev/null' TERM INT
    wait ;;
  *) echo "container_entry: unknown role '$role'" >&2; exit 2 ;;
esac
