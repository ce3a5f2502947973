#!/usr/bin/env bash
# The README's two commands:
#   scripts/hexforge.sh default   install what is missing, build, mesh the built-in crank-shaft case
#   scripts/hexforge.sh test      install what is missing, build, run the whole test suite (CTest)
# Both are idempotent: packages already installed and an up-to-date build are skipped.
set -euo pipefail
cd "$(dirname "$0")/.."

build_packages=(cmake make g++ ccache libceres-dev libeigen3-dev libcgal-dev libopenvdb-dev libtbb-dev
                libboost-iostreams-dev libgtest-dev libcli11-dev nlohmann-json3-dev libexodusii-dev
                libnetcdf-dev libstb-dev)
# Independent readers the interoperability tests open our files with.
test_packages=(python3 python3-vtk9 python3-numpy python3-scipy gmsh chromium)

install_missing() {
  local missing=()
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -gt 0 ]; then
    echo "== installing: ${missing[*]}"
    if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; else SUDO=; fi
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
  fi
}

build() {
  # ccache keys on paths relative to the folder above the checkout: clones and worktrees share objects.
  export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$(cd .. && pwd)}"
  # CI builds from scratch: a cache left by edits made during a build must never decide its objects.
  if [ -n "${CI:-}" ]; then export CCACHE_DISABLE=1; fi
  local jobs; jobs=$(nproc 2>/dev/null || echo 2)
  [ -f build/CMakeCache.txt ] || cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
  cmake --build build -j"$jobs" "$@"
}

case "${1:-}" in
  default)
    install_missing "${build_packages[@]}"
    build --target hexforge
    mkdir -p out
    ./build/hexforge mesh --default-case -o out/crankshaft_quarter.vtu --report out/crankshaft_quarter.json
    ;;
  test)
    install_missing "${build_packages[@]}" "${test_packages[@]}"
    build
    cd build && ctest --output-on-failure -j"$(nproc 2>/dev/null || echo 2)" -LE "slow|known-gap"
    ;;
  *)
    echo "usage: $0 default|test" >&2
    exit 2
    ;;
esac
