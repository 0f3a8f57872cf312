#!/usr/bin/env bash
# The whole GPU round on the lent machine, in one call: configure and build for sm_90, run the
# GPU tests (and the CPU layers), compute-sanitizer (memcheck, racecheck, synccheck) on a small
# scene, the standard benchmark workload, and a short table last. Logs and JSON go to $OUT.
#   device run:  scripts/device_round.sh [full|quick|bench|focus]  (carry: [".carry"], see prepare_device_carry.sh)
#   focus: build, the tests matching $BVHF_TESTS (ctest regex), then `bench $BVHF_BENCH` only.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
final="${OUT:-$root/device-out}"   # only a few files come back: JSON and one log archive
out="$(mktemp -d /tmp/bvhf-round.XXXX)"
mkdir -p "$final"
trap 'cp "$out"/*.json "$final"/ 2>/dev/null; tar czf "$final/logs.tgz" -C "$out" . 2>/dev/null' EXIT
mode="${1:-full}"
build="$root/build-gpu"
[ -d "$root/.carry/shared" ] && export BVHF_SHARED_DIR="$root/.carry/shared"
log() { echo "== $*" | tee -a "$out/round.log"; }

log "machine"
nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm --format=csv,noheader | tee -a "$out/round.log"
git -C "$root" log -1 --format='commit %h %s' 2>/dev/null | tee -a "$out/round.log"

log "configure and build (sm_90)"
"$root/scripts/device_configure.sh" "$build" "$out/configure.log" || exit 1
cmake --build "$build" -j"$(nproc)" > "$out/build.log" 2>&1 || { grep -E "error" "$out/build.log" | head -30; exit 1; }
cli="$build/bvhforge"

if [ "$mode" = "focus" ]; then
  log "focus tests: ${BVHF_TESTS:-Cuda}"
  ctest --test-dir "$build" -R "${BVHF_TESTS:-Cuda}" --output-on-failure -j4 --timeout 240 > "$out/tests.log" 2>&1
  tests_rc=$?
  grep -E "tests passed|tests failed|\*\*\*Failed|Not Run|Failure|Expected|Which is" "$out/tests.log" | head -40
  if [ -n "${BVHF_BENCH:-}" ]; then
    log "bench ${BVHF_BENCH}"
    # shellcheck disable=SC2086
    timeout 300 "$cli" bench --device cuda ${BVHF_BENCH} --json "$out/bench_focus.json" > "$out/bench_focus.log" 2>&1
    sed -n '/^scene  /,$p' "$out/bench_focus.log"
  fi
  echo "tests rc=$tests_rc"
  exit $tests_rc
fi

log "tests (GPU and CPU layers)"
# BVHF_TEST_LABELS=cuda keeps a short round to the GPU tests (CI runs the CPU layers).
ctest --test-dir "$build" -L "${BVHF_TEST_LABELS:-cuda|core|cpu|render|io|scene|cli}" --output-on-failure -j4 --timeout 240 > "$out/tests.log" 2>&1
tests_rc=$?
grep -E "tests passed|tests failed|\*\*\*Failed|Not Run|SKIPPED" "$out/tests.log" | tail -25

if [ "$mode" != "bench" ]; then
  log "compute-sanitizer on gnome (build + frame kernels)"
  gnome=(render gnome --device cuda --width 272 --height 238 --out /tmp/bvhf-sanitize)
  hploc=(render bunny --device cuda --builder hploc --width 160 --height 90 --out /tmp/bvhf-sanitize)
  for tool in memcheck racecheck synccheck; do
    timeout 120 compute-sanitizer --tool "$tool" --error-exitcode 9 "$cli" "${gnome[@]}" > "$out/sanitize-$tool.log" 2>&1
    echo "$tool rc=$? $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' "$out/sanitize-$tool.log" | tail -1)"
  done
  timeout 120 compute-sanitizer --tool memcheck --error-exitcode 9 "$cli" "${gnome[@]}" --morton 63 > "$out/sanitize-memcheck63.log" 2>&1
  echo "memcheck (63-bit) rc=$? $(grep -E 'ERROR SUMMARY' "$out/sanitize-memcheck63.log" | tail -1)"
  for tool in memcheck racecheck synccheck; do
    timeout 120 compute-sanitizer --tool "$tool" --error-exitcode 9 "$cli" "${hploc[@]}" > "$out/sanitize-hploc-$tool.log" 2>&1
    echo "hploc $tool rc=$? $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' "$out/sanitize-hploc-$tool.log" | tail -1)"
  done
  # The wide conversion (bench --quality converts on the GPU) and the overlap kernels.
  wide=(bench gnome --device cuda --builder hploc --builds 1 --frames 0 --quality)
  overlaps=(overlaps boxes:20K --device cuda --builder hploc)
  for tool in memcheck racecheck synccheck; do
    timeout 120 compute-sanitizer --tool "$tool" --error-exitcode 9 "$cli" "${wide[@]}" > "$out/sanitize-wide-$tool.log" 2>&1
    echo "wide $tool rc=$? $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' "$out/sanitize-wide-$tool.log" | tail -1)"
    timeout 120 compute-sanitizer --tool "$tool" --error-exitcode 9 "$cli" "${overlaps[@]}" > "$out/sanitize-overlaps-$tool.log" 2>&1
    echo "overlaps $tool rc=$? $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' "$out/sanitize-overlaps-$tool.log" | tail -1)"
  done
fi

if [ "$mode" != "quick" ]; then
  log "benchmarks: standard workload, LBVH and H-PLOC built on the GPU"
  timeout 240 "$cli" bench --device cuda --standard --builder lbvh,hploc --json "$out/bench_lbvh.json" > "$out/bench_lbvh.log" 2>&1
  log "quality report: LBVH, H-PLOC (GPU) and the CPU-built binned-SAH tree traced on the GPU"
  timeout 200 "$cli" bench --device cuda sponza bunny sanfrancisco dragon --builder lbvh,hploc,sah --builds 3 --quality --json "$out/bench_quality.json" > "$out/bench_quality.log" 2>&1
  log "overlap queries: random boxes (about 10 overlaps per box) and the dragon's triangles"
  for spec in boxes:1M boxes:10M dragon; do
    for b in lbvh hploc; do
      tag="${spec//[:,=]/_}_$b"
      timeout 120 "$cli" overlaps "$spec" --device cuda --builder "$b" --repeat 10 --json "$out/overlaps_$tag.json" > "$out/overlaps_$tag.log" 2>&1
      echo "$spec $b: $(grep -E '^pairs|^build' "$out/overlaps_$tag.log" | tr '\n' ' ')"
    done
  done
  log "brute force on gnome"
  timeout 60 "$cli" bench --device cuda gnome --builder lbvh --brute-force --frames 3 --json "$out/bench_gnome_brute.json" > "$out/bench_gnome.log" 2>&1
  grep -E "brute force" "$out/bench_gnome.log"
  log "summary"
  sed -n '/^scene  /,$p' "$out/bench_lbvh.log"
  sed -n '/^scene  /,$p' "$out/bench_quality.log"
fi
echo "tests rc=$tests_rc"
exit $tests_rc
