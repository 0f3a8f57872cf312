#!/usr/bin/env bash
# The GPU round of the wide8 layout (issue 12), most important first, in one device call:
# build (sm_90; the OptiX peer too where .carry/optix/include holds the OptiX 9.0 headers), the
# wide8 and CUDA tests, compute-sanitizer on the conversion and traversal kernels, then the
# standard workload with the bvh2 and wide8 layouts in one run, and OptiX on the same card.
#   device run: scripts/device_wide8_round.sh [quick]     (carry .carry; BVHF_COMMIT=<hash>)
# JSON and logs land in $OUT.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
out="${OUT:-$root/device-out}"
mkdir -p "$out"
mode="${1:-full}"
build="$root/build-gpu"
[ -d "$root/.carry/shared" ] && export BVHF_SHARED_DIR="$root/.carry/shared"
log() { echo "== $*" | tee -a "$out/round.log"; }

log "machine, commit ${BVHF_COMMIT:-?}"
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee -a "$out/round.log"
optix=()
[ -f "$root/.carry/optix/include/optix.h" ] && optix=(-DBVHF_OPTIX_INCLUDE="$root/.carry/optix/include")
"$root/scripts/device_configure.sh" "$build" "$out/configure.log" "${optix[@]}" || exit 1
targets=(bvhforge test_accel test_cuda)
[ ${#optix[@]} -gt 0 ] && targets+=(optix_bench)
start=$(date +%s)
cmake --build "$build" -j"$(nproc)" --target "${targets[@]}" > "$out/build.log" 2>&1 ||
  { grep -E "error" "$out/build.log" | head -30; exit 1; }
echo "built in $(( $(date +%s) - start )) s"
cli="$build/bvhforge"
# Registers and local memory of the traversal and conversion kernels.
cuobjdump --dump-resource-usage "$build/libbvhforge.a" 2>/dev/null | grep -A1 -E "frame_kernel|cwbvh_kernel" |
  grep -oE "Function [^ ]{0,70}|REG:[0-9]+|STACK:[0-9]+|LOCAL:[0-9]+" | paste -sd' ' | sed 's/ Function/\nFunction/g' > "$out/resources.txt"
head -12 "$out/resources.txt"

log "tests: wide8 and CUDA"
"$build/tests/test_accel" --gtest_filter='*Wide8*:*cuda*' > "$out/test_accel.log" 2>&1
echo "test_accel rc=$? $(grep -E '^\[  (PASSED|FAILED)' "$out/test_accel.log" | tr '\n' ' ')"
grep -E "Failure|FAILED  \]|Expected|Which is|differing" "$out/test_accel.log" | head -20
timeout 400 "$build/tests/test_cuda" > "$out/test_cuda.log" 2>&1
echo "test_cuda rc=$? $(grep -E '^\[  (PASSED|FAILED)' "$out/test_cuda.log" | tr '\n' ' ')"
grep -E "FAILED  \]|Failure" "$out/test_cuda.log" | head -20

log "compute-sanitizer: wide8 conversion and traversal"
san=(render bunny --device cuda --layout wide8 --width 160 --height 90 --out /tmp/bvhf-sanitize)
for tool in memcheck racecheck synccheck; do
  timeout 120 compute-sanitizer --tool "$tool" --error-exitcode 9 "$cli" "${san[@]}" > "$out/sanitize-$tool.log" 2>&1
  echo "$tool rc=$? $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' "$out/sanitize-$tool.log" | tail -1)"
done
[ "$mode" = "quick" ] && exit 0

log "standard workload: bvh2 and wide8 layouts, H-PLOC trees, in one run"
scenes=(sponza bunny sanfrancisco dragon dragon9)
for layout in bvh2 wide8; do
  timeout 300 "$cli" bench "${scenes[@]}" --device cuda --builder hploc --layout "$layout" --builds 10 --frames 10 --quality \
    --json "$out/bench-$layout.json" > "$out/bench-$layout.log" 2>&1
  echo "-- $layout (rc=$?)"
  sed -n '/^scene  /,$p' "$out/bench-$layout.log"
  grep -E "layout|phases" "$out/bench-$layout.log" | head -10
done
timeout 120 "$cli" bench procedural-10M --device cuda --builder hploc --layout wide8 --builds 10 --frames 0 \
  --json "$out/bench-p10m.json" > "$out/bench-p10m.log" 2>&1
grep -E "phases|layout|^procedural" "$out/bench-p10m.log" | head -5

if [ -x "$build/bench/peers/optix/optix_bench" ]; then
  log "OptiX 9.0 on the same card"
  timeout 300 "$build/bench/peers/optix/optix_bench" --shared "$BVHF_SHARED_DIR" --json "$out/optix.json" "${scenes[@]}" > "$out/optix.log" 2>&1
  echo "optix rc=$?"
  tail -25 "$out/optix.log"
fi
