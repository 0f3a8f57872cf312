#!/usr/bin/env bash
# The GPU failure round on the lent machine (carry: [".carry"], see prepare_device_carry.sh): builds
# test_cuda only (sm_90, no Python), then
#   1 the failure tests alone, serially (tests/cuda/test_cuda_failures.cpp: out of device memory in
#     builds, ray batches, frames and overlap queries, 1,000-cycle leak checks; test_cuda_faults.cpp:
#     kernel faults named in the error, each in a death test's own process); alone because the leak
#     test reads the device's free memory, which other processes would move
#   2 ctest -L cuda (every GPU test; the leak test already ran in 1)
#   3 compute-sanitizer memcheck (with its leak check) over the out-of-memory tests (the fault tests
#     fault on purpose, and 3,000 leak cycles under memcheck would not fit the call)
#   scripts/device_fail_round.sh          1-3 (about 2 minutes on a cold H100 or H200)
#   scripts/device_fail_round.sh all      then 4: the tests must be able to fail. A copy of the tree
#                                         with two faults put in (a constructor that throws leaks its
#                                         stream, events and pinned words; fault messages name no
#                                         kernel) is built, and the leak and fault tests must fail
#                                         there (about 1 more minute)
# Logs go to $OUT (round.log, new-tests.log, ctest.log, memcheck.log, build.log, mutants.log); the
# summary comes last. Pass BVHF_COMMIT=<commit> to record what ran.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
out="${OUT:-$root/device-out}"
mkdir -p "$out"
build="${BVHF_BUILD_DIR:-/tmp/bvhf-gpufail-build}"
[ -d "$root/.carry/shared" ] && export BVHF_SHARED_DIR="$root/.carry/shared"
export PATH="$PATH:/usr/local/cuda/bin"
start=$SECONDS
log() { echo "== $* ($((SECONDS - start)) s)" | tee -a "$out/round.log"; }
summary=()

log "machine"
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee -a "$out/round.log"
echo "commit ${BVHF_COMMIT:-unknown (set BVHF_COMMIT)}" | tee -a "$out/round.log"

if [ ! -f "$build/CMakeCache.txt" ]; then
  log "configure (sm_90, no Python)"
  "$root/scripts/device_configure.sh" "$build" "$out/configure.log" -DBVHF_PYTHON=OFF || exit 1
fi
log "build test_cuda"
if ! timeout 200 cmake --build "$build" -j"$(nproc)" --target test_cuda > "$out/build.log" 2>&1; then
  grep -E "error|Error" "$out/build.log" | head -30
  exit 1
fi
tests="$build/tests/test_cuda"
new='CudaOutOfMemory.*:CudaLeaks.*:CudaFaultDeathTest.*'

log "1 the failure tests, alone"
timeout 120 "$tests" --gtest_filter="$new" > "$out/new-tests.log" 2>&1
rc_new=$?
grep -E "^\[ +(OK|FAILED|SKIPPED) +\]|Failure|Expected|Which is|: (device|heap)|new Accels|rebuilds|failed constructions" \
  "$out/new-tests.log" | head -60
summary+=("failure tests: rc=$rc_new, $(grep -c '^\[       OK \]' "$out/new-tests.log") passed, $(grep -cE '^\[  FAILED  \] [A-Za-z]+\.[A-Za-z]+ \(' "$out/new-tests.log") failed")

log "2 ctest -L cuda"
timeout 150 ctest --test-dir "$build" -L cuda -E 'CudaLeaks' --output-on-failure -j6 --timeout 140 > "$out/ctest.log" 2>&1
rc_ctest=$?
grep -E "tests passed|tests failed|\*\*\*Failed|Failed|Not Run|Timeout" "$out/ctest.log" | head -20
summary+=("ctest -L cuda: rc=$rc_ctest, $(grep -E 'tests passed' "$out/ctest.log" | tail -1)")

log "3 compute-sanitizer memcheck --leak-check full over the out-of-memory tests"
timeout 110 compute-sanitizer --tool memcheck --leak-check full --error-exitcode 9 \
  "$tests" --gtest_filter='CudaOutOfMemory.*' > "$out/memcheck.log" 2>&1
rc_mem=$?
grep -E "ERROR SUMMARY|LEAK SUMMARY|^\[  (PASSED|FAILED) " "$out/memcheck.log" | tail -5
summary+=("memcheck: rc=$rc_mem ($( [ $rc_mem -eq 124 ] && echo 'timed out' || grep -E 'ERROR SUMMARY' "$out/memcheck.log" | tail -1))")

rc_mut=0
if [ "${1:-}" = "all" ]; then
  log "4 the same tests against a tree with faults put in (they must fail)"
  mut=/tmp/bvhf-gpufail-mutant
  rm -rf "$mut" && mkdir -p "$mut" && tar -C "$root" --exclude=./.git --exclude=./.carry -cf - . | tar -C "$mut" -xf -
  ln -s "$root/.carry" "$mut/.carry"
  sed -i 's|        release_handles();  // a constructor|        // mutant: no release_handles();|' "$mut/src/cuda/cuda_backend.cu"
  sed -i 's|    if (!is_kernel_fault(code)) return "";|    return "";|' "$mut/src/cuda/cuda_runtime_support.cu"
  if grep -q "mutant: no release_handles" "$mut/src/cuda/cuda_backend.cu" && \
     grep -q '^    return "";' "$mut/src/cuda/cuda_runtime_support.cu"; then
    "$mut/scripts/device_configure.sh" /tmp/bvhf-gpufail-mutant-build "$out/mutants.log" -DBVHF_PYTHON=OFF &&
      timeout 200 cmake --build /tmp/bvhf-gpufail-mutant-build -j"$(nproc)" --target test_cuda >> "$out/mutants.log" 2>&1
    timeout 100 /tmp/bvhf-gpufail-mutant-build/tests/test_cuda \
      --gtest_filter='CudaLeaks.*:CudaOutOfMemory.TheBackendHolds*:CudaFaultDeathTest.AFault*' >> "$out/mutants.log" 2>&1
    failed=$(grep -cE '^\[  FAILED  \] [A-Za-z]+\.[A-Za-z]+ \(' "$out/mutants.log")
    grep -E '^\[  FAILED  \] [A-Z]|handles|reported:' "$out/mutants.log" | head -12
    [ "$failed" -eq 5 ] || rc_mut=1
    summary+=("mutants: $failed of 5 tests failed against the faulty tree (all 5 must)")
  else
    rc_mut=1
    summary+=("mutants: the faults could not be put in (the sources changed)")
  fi
fi

log "summary"
printf '%s\n' "${summary[@]}" | tee -a "$out/round.log"
[ $rc_new -eq 0 ] && [ $rc_ctest -eq 0 ] && [ $rc_mem -eq 0 ] && [ $rc_mut -eq 0 ]
