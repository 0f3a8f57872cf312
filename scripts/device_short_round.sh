#!/usr/bin/env bash
# A short GPU round for when device time is scarce (about 4 minutes), most important first:
# build, compute-sanitizer on the wide-conversion, overlap and H-PLOC kernels, the overlap
# benchmarks, the GPU conversion times, the build/frame bench, then the GPU tests.
# Everything prints to stdout in short lines.   device run: scripts/device_short_round.sh
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
[ -d "$root/.carry/shared" ] && export BVHF_SHARED_DIR="$root/.carry/shared"
BVHF_TESTS='^$' scripts/device_round.sh focus 2>&1 | grep -E "^(==|NVIDIA|commit)|error" | grep -v "focus tests"
cli=build-gpu/bvhforge
for args in "bench gnome --device cuda --builder hploc --builds 1 --frames 0 --quality" \
            "overlaps boxes:20K --device cuda --builder hploc" \
            "render bunny --device cuda --builder hploc --width 160 --height 90 --out /tmp/s"; do
  for tool in memcheck racecheck synccheck; do
    # shellcheck disable=SC2086
    timeout 60 compute-sanitizer --tool "$tool" --error-exitcode 9 $cli $args > /tmp/san.log 2>&1
    echo "$tool rc=$? ${args%% --*}: $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' /tmp/san.log | tail -1)"
  done
done
for run in "dragon lbvh" "boxes:1M lbvh" "boxes:1M hploc" "boxes:10M lbvh"; do
  set -- $run
  echo "overlaps $1 $2: $(timeout 60 $cli overlaps "$1" --device cuda --builder "$2" --repeat 10 2>&1 | grep -E '^pairs|^build' | tr '\n' ' ')"
done
$cli bench dragon sanfrancisco sponza --device cuda --builder lbvh,hploc --builds 5 --frames 0 --quality 2>&1 | grep -E "conversion|^(dragon|sanfr|sponza) "
ctest --test-dir build-gpu -R "Cuda" -j4 --timeout 200 2>&1 | grep -E "tests passed|tests failed|Failed"
