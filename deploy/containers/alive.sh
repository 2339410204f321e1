#!/usr/bin/env bash
# Liveness of a role's process, for Kubernetes' exec probe: true while its
# binary runs and is not stopped (state T: SIGSTOPped, e.g. a frozen VM or a
# debugger). A process that died ends its container anyway; one frozen past
# its DDS lease exits 3 once it runs again (entry.sh starts it afresh), but
# one that never runs again is caught only here.
#   alive.sh learner|envsim|actor|discovery-server
set -euo pipefail
case ${1:?role} in
  learner) binary=learner ;;
  envsim) binary=envsim_node ;;
  actor) binary=actor ;;
  discovery-server) binary=fast-discovery- ;;  # the first 15 characters, as ps -C matches
  *) echo "alive.sh: unknown role '$1'" >&2; exit 2 ;;
esac
states=$(ps -C "$binary" -o stat= || true)
if [[ -z $states ]]; then
  echo "alive.sh: no $binary process" >&2
  exit 1
fi
if grep -q '^T' <<<"$states"; then
  echo "alive.sh: $binary is stopped" >&2
  exit 1
fi
