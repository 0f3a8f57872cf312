#!/usr/bin/env bash
# The GPU round of the library-API work, on the lent machine (carry: [".carry"], see
# prepare_device_carry.sh). Two parts, each well inside one call's 10 minutes; the build stays on
# a warm machine between them:
#   scripts/device_api_round.sh check   build (sm_90, with the Python module), the GPU tests (C++ and
#                                       Python), compute-sanitizer over the new kernels
#   scripts/device_api_round.sh bench   accel_bench (refit vs build, ray batches), the Python-call
#                                       overhead, the standard workload (no regression)
#   scripts/device_api_round.sh all     both, in one call (about 5 minutes on an H100 or H200)
#   scripts/device_api_round.sh calls   the Python GPU tests and the per-call figures only (C++ and
#                                       Python ray batches), for a short call
# Logs and JSON go to $OUT; a short table comes last.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
final="${OUT:-$root/device-out}"
out="$(mktemp -d /tmp/bvhf-api.XXXX)"
mkdir -p "$final"
trap 'cp "$out"/*.json "$final"/ 2>/dev/null; tar czf "$final/logs-${mode}.tgz" -C "$out" . 2>/dev/null' EXIT
mode="${1:-check}"
build="$root/build-gpu"
[ -d "$root/.carry/shared" ] && export BVHF_SHARED_DIR="$root/.carry/shared"
export XLA_PYTHON_CLIENT_PREALLOCATE=false
log() { echo "== $*" | tee -a "$out/round.log"; }

log "machine"
nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.max.sm --format=csv,noheader | tee -a "$out/round.log"
# The machine gets the working tree without its history: pass BVHF_COMMIT=<commit> (the benchmarks
# record it).
echo "commit ${BVHF_COMMIT:-unknown (set BVHF_COMMIT)}" | tee -a "$out/round.log"

if [ ! -f "$build/CMakeCache.txt" ]; then
  log "configure (sm_90, Python module)"
  "$root/scripts/device_configure.sh" "$build" "$out/configure.log" -DBVHF_PYTHON=ON \
    -DPython_EXECUTABLE="$(command -v python3)" || exit 1
fi
log "build"
targets=()
[ "$mode" = "calls" ] && targets=(--target _core _core_stub accel_bench bvhforge_cli)
cmake --build "$build" -j"$(nproc)" "${targets[@]}" > "$out/build.log" 2>&1 || { grep -E "error|Error" "$out/build.log" | head -30; exit 1; }
cli="$build/bvhforge"
bench="$build/bench/accel_bench"

if [ "$mode" = "check" ] || [ "$mode" = "all" ]; then
  log "GPU tests: C++ (cuda, accel) and Python"
  ctest --test-dir "$build" -L "cuda|accel|python" --output-on-failure -j6 --timeout 300 > "$out/tests.log" 2>&1
  tests_rc=$?
  grep -E "tests passed|tests failed|\*\*\*Failed|Failed|Not Run|Error" "$out/tests.log" | head -30
  log "the Python GPU tests, verbosely (which frameworks ran)"
  (cd "$root/tests/python" && PYTHONPATH="$build/python" BVHF_CLI="$cli" timeout 200 python3 -m pytest -q -rs \
     -p no:cacheprovider test_gpu.py 2>&1 | tail -8)
  log "compute-sanitizer: accel_bench --quick (ingest, both builds, refit, SAH, frames, ray batches), CLI kernels"
  for tool in memcheck racecheck synccheck; do
    timeout 200 compute-sanitizer --tool "$tool" --error-exitcode 9 "$bench" --quick --shared "$BVHF_SHARED_DIR" \
      > "$out/sanitize-accel-$tool.log" 2>&1
    echo "accel_bench $tool rc=$? $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' "$out/sanitize-accel-$tool.log" | tail -1)"
  done
  for args in "render bunny --device cuda --builder hploc --width 160 --height 90 --out /tmp/s" \
              "overlaps boxes:20K --device cuda --builder hploc" \
              "bench gnome --device cuda --builder lbvh,hploc --builds 1 --frames 1 --quality --collapse"; do
    for tool in memcheck racecheck; do
      # shellcheck disable=SC2086
      timeout 120 compute-sanitizer --tool "$tool" --error-exitcode 9 $cli $args > "$out/san.log" 2>&1
      echo "$tool rc=$? ${args%% --*}: $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' "$out/san.log" | tail -1)"
    done
  done
  echo "tests rc=$tests_rc"
  [ "$mode" = "check" ] && exit $tests_rc
fi

if [ "$mode" = "calls" ]; then
  log "Python GPU tests"
  (cd "$root/tests/python" && PYTHONPATH="$build/python" BVHF_CLI="$cli" timeout 200 python3 -m pytest -q -rs \
     -p no:cacheprovider test_gpu.py 2>&1 | tail -4)
  log "per-call figures: C++ ray batches, then Python"
  timeout 200 "$bench" --rays-only --shared "$BVHF_SHARED_DIR" --json "$out/accel_bench_rays.json" 2>&1 | tail -5
  PYTHONPATH="$build/python" timeout 200 python3 "$root/bench/python_overhead.py" --shared "$BVHF_SHARED_DIR" \
    --cpp "$out/accel_bench_rays.json" --json "$out/python_overhead.json" 2>&1 | tail -5
  exit 0
fi
log "accel_bench: refit vs build (dragon9, procedural-10M), ray batches from device memory"
timeout 300 "$bench" --shared "$BVHF_SHARED_DIR" --json "$out/accel_bench.json" > "$out/accel_bench.log" 2>&1
cat "$out/accel_bench.log"
log "Python-call overhead (PyTorch CUDA tensors)"
PYTHONPATH="$build/python" timeout 200 python3 "$root/bench/python_overhead.py" --shared "$BVHF_SHARED_DIR" \
  --cpp "$out/accel_bench.json" --json "$out/python_overhead.json" 2>&1 | tee "$out/python_overhead.log"
log "standard workload, LBVH and H-PLOC (against the record: no regression from the API work)"
timeout 200 "$cli" bench --device cuda --standard --builder lbvh,hploc --json "$out/bench_standard.json" > "$out/bench_standard.log" 2>&1
sed -n '/^scene  /,$p' "$out/bench_standard.log"
