#!/usr/bin/env bash
# The one entry point on a fresh Debian 12 machine (as root):
#   bash deploy/setup.sh run    install, build, run the main job
#   bash deploy/setup.sh test   install, build, run every test (what CI runs)
#   bash deploy/setup.sh build  install and build only
# Installing is idempotent and quiet when every package is already there.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${TAG_BUILD_DIR:-$ROOT/build}"
JOBS="${TAG_JOBS:-$(nproc)}"

# Every Debian package the build, the tests and the figures need.
PACKAGES=(
  build-essential cmake ninja-build ccache lld pkg-config git
  libeigen3-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libspdlog-dev libfmt-dev
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  libprotobuf-dev protobuf-compiler
  libtorch-dev libopenblas0-pthread
  libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-numpy python3-scipy python3-matplotlib python3-yaml
  clang libclang-rt-14-dev
  iproute2 procps openssl
  libboost-dev python3-websockets chromium chromium-driver python3-selenium
)

install_packages() {
  local missing=()
  for p in "${PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    echo "setup: installing ${#missing[@]} Debian package(s): ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
}

build() {
  if [[ ! -f "$BUILD/build.ninja" ]]; then
    cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
  fi
  cmake --build "$BUILD" -j "$JOBS"
}

cmd="${1:-run}"
shift || true
case "$cmd" in
  build)
    install_packages; build ;;
  test)
    install_packages; build
    cd "$BUILD" && ctest --output-on-failure -j "$JOBS" "$@" ;;
  run)
    install_packages; build
    cd "$ROOT"
    # The main job: TAG-MAPPO trained by the distributed service on this
    # machine (learner + envsim + 4 actors over DDS on loopback / shared
    # memory), the paper's 5000 episodes, recorded under runs/.
    /usr/bin/python3 "$ROOT/deploy/run_local.py" --bin-dir "$BUILD" "$@" ;;
  *)
    echo "usage: bash deploy/setup.sh [run|test|build] [args...]" >&2; exit 2 ;;
esac
