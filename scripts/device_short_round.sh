#!/usr/bin/env bash
# A short GPU round for when device time is scarce (about 5 minutes): build, the GPU tests,
# compute-sanitizer on the H-PLOC, wide-conversion and overlap kernels, the build/frame bench on
# the large and the architectural scenes, the overlap benchmarks and the GPU conversion times.
# Everything prints to stdout in short lines.   device run: scripts/device_short_round.sh
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
[ -d "$root/.carry/shared" ] && export BVHF_SHARED_DIR="$root/.carry/shared"
export BVHF_TESTS='Cuda' BVHF_BENCH='dragon9 procedural-10M sponza sanfrancisco --builder lbvh,hploc --builds 10 --frames 3'
scripts/device_round.sh focus 2>&1 | grep -vE "^wrote|camera 1920"
cli=build-gpu/bvhforge
for tool in memcheck racecheck synccheck; do
  for args in "render bunny --device cuda --builder hploc --width 160 --height 90 --out /tmp/s" \
              "bench gnome --device cuda --builder hploc --builds 1 --frames 0 --quality" \
              "overlaps boxes:20K --device cuda --builder hploc"; do
    # shellcheck disable=SC2086
    timeout 120 compute-sanitizer --tool "$tool" --error-exitcode 9 $cli $args > /tmp/san.log 2>&1
    echo "$tool rc=$? ${args%% --*}: $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' /tmp/san.log | tail -1)"
  done
done
for spec in boxes:1M boxes:10M dragon; do
  for b in lbvh hploc; do
    echo "overlaps $spec $b: $(timeout 120 $cli overlaps "$spec" --device cuda --builder "$b" --repeat 10 2>&1 | grep -E '^pairs|^build' | tr '\n' ' ')"
  done
done
$cli bench dragon sanfrancisco --device cuda --builder hploc --builds 5 --frames 0 --quality 2>&1 | grep -E "conversion"
