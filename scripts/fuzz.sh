#!/bin/bash
# Builds the libFuzzer targets with clang (build-fuzz/) and runs each for SECONDS (default 25) from
# a copy of its seed corpus in fuzz/corpus/<name>. Exit non-zero if any target finds a crash; the
# input that crashed is left in build-fuzz/findings/ (make it a regression test).
set -euo pipefail
seconds=${1:-25}
root=$(cd "$(dirname "$0")/.." && pwd)
build=$root/build-fuzz
log=$build/build.log
mkdir -p "$build"
export CCACHE_BASEDIR=${CCACHE_BASEDIR:-$(dirname "$root")}
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release -DCMAKE_CXX_COMPILER=clang++ -DHEXFORGE_FUZZ=ON > "$log" 2>&1 \
  || { cat "$log"; exit 1; }
cmake --build "$build" -j1 --target fuzz_surface fuzz_hex_mesh >> "$log" 2>&1 || { tail -30 "$log"; exit 1; }
mkdir -p "$build/findings"
status=0
for target in fuzz_surface fuzz_hex_mesh; do
  work=$build/corpus/$target
  rm -rf "$work" && mkdir -p "$work" && cp "$root/fuzz/corpus/${target#fuzz_}"/* "$work/"
  start=$(date +%s)
  if ! (cd "$build/findings" && "$build/fuzz/$target" -max_total_time="$seconds" -max_len=65536 -rss_limit_mb=2048 \
        -timeout=10 "$work" > "$build/$target.log" 2>&1); then
    echo "$target: FOUND A CRASH (see $build/$target.log, inputs in $build/findings)"; status=1
  fi
  echo "$target: $(grep -o 'Done [0-9]* runs' "$build/$target.log" || echo '?') in $(( $(date +%s) - start )) s"
done
exit $status
