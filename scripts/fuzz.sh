#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, AddressSanitizer + UndefinedBehaviorSanitizer) and runs each
# for SECONDS_PER_TARGET (default 60), one after the other on one core, from seeds generated into
# the build folder. Prints the executions per target; crashing inputs are kept in fuzz/findings/
# (git ignores it): turn each into a regression test in tests/io.
#   scripts/fuzz.sh [SECONDS_PER_TARGET] [TARGET...]   targets: obj ply gzip camera spec gltf (default all)
# Environment: BVHF_FUZZ_BUILD_DIR (default /tmp/b-fuzz), BVHF_FUZZ_JOBS (build jobs, default 2),
# BVHF_FUZZ_RSS_MB (default 2048), BVHF_FUZZ_RUNS (stop each target after this many executions,
# SECONDS_PER_TARGET still the cap). Exit status 1 when any target found something.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
root="$(pwd)"
seconds="${1:-60}"
[[ $# -gt 0 ]] && shift
targets=("$@")
[[ ${#targets[@]} -eq 0 ]] && targets=(obj ply gzip camera spec gltf)
build="${BVHF_FUZZ_BUILD_DIR:-/tmp/b-fuzz}"
findings="$root/fuzz/findings"

# Longest input per target: a few KiB covers every header and body path of the text parsers;
# gzip needs room for a compressed mesh.
max_len() {
  case "$1" in
    obj) echo 16384 ;;
    ply) echo 4096 ;;  # headers and small bodies of every format; longer inputs only slow it down
    gzip) echo 65536 ;;
    camera) echo 8192 ;;
    spec) echo 256 ;;
    gltf) echo 8192 ;;
    *) echo "unknown fuzz target '$1' (obj ply gzip camera spec gltf)" >&2; exit 2 ;;
  esac
}
for t in "${targets[@]}"; do max_len "$t" >/dev/null; done

if [[ ! -f "$build/build.ninja" ]]; then
  cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_C_COMPILER=clang -DBVHF_CUDA=OFF -DBVHF_PYTHON=OFF \
    -DBVHF_BUILD_TESTS=OFF -DBVHF_BUILD_CLI=OFF -DBVHF_INSTALL=OFF -DBVHF_FUZZ=ON >/dev/null
fi
# glTF is fuzzed where the build reads it (tinygltf, nlohmann-json, meshoptimizer found).
if ! grep -q "fuzz_gltf" "$build/build.ninja"; then
  kept=()
  for t in "${targets[@]}"; do
    if [[ "$t" == gltf ]]; then echo "fuzz: no glTF in this build (scripts/install-deps.sh); skipping gltf" >&2; else kept+=("$t"); fi
  done
  targets=("${kept[@]}")
fi
build_targets=(fuzz_make_seeds)
for t in "${targets[@]}"; do build_targets+=("fuzz_$t"); done
nice cmake --build "$build" -j"${BVHF_FUZZ_JOBS:-2}" --target "${build_targets[@]}"

corpus="$build/corpus"
"$build/fuzz/fuzz_make_seeds" "$corpus"
# The benchmark cameras are small real inputs for the camera reader, where the shared folder is.
shared="${BVHF_SHARED_DIR:-$root/../shared}"
if compgen -G "$shared/bench/cameras/*.xml" >/dev/null; then cp "$shared"/bench/cameras/*.xml "$corpus/fuzz_camera/"; fi

mkdir -p "$findings"
status=0
printf '%-8s %12s %8s  %s\n' target executions seconds result
for t in "${targets[@]}"; do
  log="$build/fuzz_$t.log"
  mkdir -p "$findings/$t"
  set +e
  ASAN_OPTIONS=detect_leaks=1:abort_on_error=0 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    nice "$build/fuzz/fuzz_$t" "$corpus/fuzz_$t" -max_total_time="$seconds" -rss_limit_mb="${BVHF_FUZZ_RSS_MB:-2048}" \
    -max_len="$(max_len "$t")" ${BVHF_FUZZ_RUNS:+-runs="$BVHF_FUZZ_RUNS"} -timeout=10 -print_final_stats=1 -artifact_prefix="$findings/$t/" >"$log" 2>&1
  rc=$?
  set -e
  runs="$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)"
  took="$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)"
  if [[ $rc -eq 0 ]]; then
    result="ok"
  else
    result="FOUND: $(ls -t "$findings/$t" | head -1) (see $log)"
    status=1
  fi
  printf '%-8s %12s %8s  %s\n' "$t" "${runs:-?}" "$seconds" "$result  (${took:-?} exec/s)"
done
exit $status
