#!/usr/bin/env bash
# The one entry point on a fresh Debian 12 machine (as root):
#   bash deploy/setup.sh run    install, build, run the main job
#   bash deploy/setup.sh test   install, build, run every test (what CI runs)
#   bash deploy/setup.sh build  install and build only
#   bash deploy/setup.sh packages build|test|runtime   install one package set
#   bash deploy/setup.sh services   build the four services only (the image)
# Installing is idempotent and quiet when every package is already there.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BUILD="${TAG_BUILD_DIR:-$ROOT/build}"
JOBS="${TAG_JOBS:-$(nproc)}"

# The Debian packages to build the project and run its jobs and figures ...
BUILD_PACKAGES=(
  build-essential cmake ninja-build ccache lld pkg-config git
  libeigen3-dev libyaml-cpp-dev nlohmann-json3-dev libcli11-dev libspdlog-dev libfmt-dev
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  libprotobuf-dev protobuf-compiler
  libtorch-dev libopenblas0-pthread
  libgtest-dev libgmock-dev libbenchmark-dev libboost-dev
  python3 python3-dev pybind11-dev python3-numpy python3-scipy python3-matplotlib python3-yaml python3-optuna python3-sklearn
)
# ... what only the tests add: fuzzers (clang), namespaces, DDS Security
# certificates, the live view's client and browser, containers (podman with
# runc, a debootstrapped base image), tagenv's pip install and wheel ...
TEST_PACKAGES=(
  clang libclang-rt-14-dev
  iproute2 iptables procps openssl
  python3-torch python3-websockets chromium chromium-driver python3-selenium
  podman runc debootstrap catatonit
  python3-venv python3-pip python3-setuptools python3-wheel python3-build
)
# ... and what the services need at run time, without compilers (the
# container image's final stage: deploy/containers/Dockerfile).
RUNTIME_PACKAGES=(
  libtorch1.13 libopenblas0-pthread libfastrtps2.9 libfastcdr1 fastdds-tools
  libprotobuf32 libyaml-cpp0.7 libspdlog1.10 libfmt9 python3 procps
)

install_packages() {  # package...
  local missing=()
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if ((${#missing[@]})); then
    echo "setup: installing ${#missing[@]} Debian package(s): ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
  fi
}

# kubectl (kustomize) checks deploy/kubernetes; Debian's kubernetes-client
# unless the machine has a kubectl of its own (it would clash with it).
install_kubectl() {
  command -v kubectl >/dev/null || install_packages kubernetes-client
}

build() {  # [cmake --build arguments...]
  if [[ ! -f "$BUILD/build.ninja" ]]; then
    cmake -S "$ROOT" -B "$BUILD" -G Ninja -DCMAKE_BUILD_TYPE=Release ${TAG_CMAKE_ARGS:-} >/dev/null
  fi
  cmake --build "$BUILD" -j "$JOBS" "$@"
}

cmd="${1:-run}"
shift || true
case "$cmd" in
  build)
    install_packages "${BUILD_PACKAGES[@]}" "${TEST_PACKAGES[@]}"; build ;;
  packages)
    # One set only: build, test or runtime (the container image's stages).
    case "${1:-}" in
      build) install_packages "${BUILD_PACKAGES[@]}" ;;
      test) install_packages "${BUILD_PACKAGES[@]}" "${TEST_PACKAGES[@]}"; install_kubectl ;;
      runtime) install_packages "${RUNTIME_PACKAGES[@]}" ;;
      *) echo "usage: bash deploy/setup.sh packages build|test|runtime" >&2; exit 2 ;;
    esac ;;
  services)
    # The four services only, no tests or benchmarks (the image's build stage).
    install_packages "${BUILD_PACKAGES[@]}"
    TAG_CMAKE_ARGS="-DTAG_BUILD_TESTS=OFF -DTAG_BUILD_BENCHMARKS=OFF" \
      build --target learner envsim_node actor monitor ;;
  test)
    install_packages "${BUILD_PACKAGES[@]}" "${TEST_PACKAGES[@]}"; install_kubectl; build
    cd "$BUILD" && ctest --output-on-failure -j "$JOBS" "$@" ;;
  run)
    install_packages "${BUILD_PACKAGES[@]}"; build
    cd "$ROOT"
    # The main job: TAG-MAPPO trained by the distributed service on this
    # machine (learner + envsim + 4 actors over DDS on loopback / shared
    # memory), the paper's 5000 episodes, recorded under runs/.
    /usr/bin/python3 "$ROOT/deploy/run_local.py" --bin-dir "$BUILD" "$@" ;;
  *)
    echo "usage: bash deploy/setup.sh [run|test|build|packages|services] [args...]" >&2; exit 2 ;;
esac
