#!/usr/bin/env bash
# The GPU round of the wide8 layout (issue 12) in one device call, most important first, each
# stage skipped once the time budget (BVHF_ROUND_S seconds, default 540) would be overrun:
#   1 build (sm_90; the OptiX peer too where .carry/optix/include holds the OptiX 9.0 headers)
#   2 the wide8 and CUDA tests of test_accel
#   3 the standard workload with the bvh2 and wide8 layouts (H-PLOC trees) in one run
#   9 the frame schedules through wide8 on Sponza, San Francisco and dragon9
#   4 OptiX 9.0 on the same card and scenes
#   5 compute-sanitizer memcheck, racecheck and synccheck over the wide8 conversion and traversal
#   6 test_cuda, and a wide8 build of procedural-10M
#   7 closest points and signed distances, 1M and 16M points (accel_bench --points-only; issue 13)
#   8 instances: 1K and 100K dragons (accel_bench --instances-only), and the sanitizers over the
#     instance and signed-distance tests (stage 6 runs last)
#   p the Python tests on the GPU (closest points, instances, framework arrays; issue 13)
#   n Nsight Compute on the frame kernel, bvh2 against wide8, on BVHF_PROFILE_SCENES (dragon sponza)
#   t time to the first frame: render --timings of dragon9 and procedural-30M (issue 14, item 5)
#   r treelet restructuring and triangle splitting (issue 16): the GPU trees against the CPU
#     twin, frames, sanitizers (BVHF_TREELET_SANITIZERS, default all three)
#   q the quality table of LBVH and H-PLOC with and without treelet restructuring beside the
#     sweep-SAH reference (BVHF_TREELET_SCENES)
#   a AO beyond the course (issue 17): sample ranges, radius, normals and the denoiser against the
#     CPU (test_cuda, test_accel), the sanitizers over them, the denoiser's cost beside the frame
#     (bench --denoise --ao-radius) and bench/ao_quality.py (errors against 4096 samples, PNGs)
#   device run: scripts/device_wide8_round.sh [stages, e.g. 1235]     (carry .carry; BVHF_COMMIT=<hash>)
# round.log and the tables land in $OUT; every other log and JSON file in $OUT/round.tgz.
set -uo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"
OUT="${OUT:-$root/device-out}"
mkdir -p "$OUT"
out=/tmp/bvhf-round
rm -rf "$out" && mkdir -p "$out"
stages="${1:-12p3n945786}"
start=$(date +%s)
deadline=$((start + ${BVHF_ROUND_S:-540}))
build="$root/build-gpu"
[ -d "$root/.carry/shared" ] && export BVHF_SHARED_DIR="$root/.carry/shared"
log() { echo "== $* (t=$(( $(date +%s) - start )) s)" | tee -a "$OUT/round.log"; }
say() { tee -a "$OUT/round.log"; }
# has STAGE SECONDS: the stage was asked for and that much time is left.
has() {
  [[ "$stages" == *"$1"* ]] || return 1
  local left=$((deadline - $(date +%s)))
  if [ "$left" -lt "$2" ]; then echo "-- stage $1 skipped: ${left} s left, needs $2" | say; return 1; fi
}
finish() { tar czf "$OUT/round.tgz" -C "$out" . 2>/dev/null; log "done"; exit "${1:-0}"; }

log "machine, commit ${BVHF_COMMIT:-?}"
nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | say
optix=()
[ -f "$root/.carry/optix/include/optix.h" ] && optix=(-DBVHF_OPTIX_INCLUDE="$root/.carry/optix/include")
python=()
# Stage a's quality study (BVHF_AO_QUALITY=0 skips it) needs the Python module too.
[[ "$stages" == *p* || ( "$stages" == *a* && "${BVHF_AO_QUALITY:-1}" != 0 ) ]] &&
  python=(-DBVHF_PYTHON=ON -DPython_EXECUTABLE="$(command -v python3)")
"$root/scripts/device_configure.sh" "$build" "$out/configure.log" "${optix[@]}" "${python[@]}" || finish 1
targets=(bvhforge test_accel)
[[ "$stages" == *6* || "$stages" == *r* || "$stages" == *a* ]] && targets+=(test_cuda)
[[ "$stages" == *7* || "$stages" == *8* ]] && targets+=(accel_bench)
[ ${#optix[@]} -gt 0 ] && [[ "$stages" == *4* ]] && targets+=(optix_bench)
[ ${#python[@]} -gt 0 ] && targets+=(_core)
if ! cmake --build "$build" -j"$(nproc)" --target "${targets[@]}" > "$out/build.log" 2>&1; then
  # libdeflate from .carry is new on the device: without it the build must still come.
  grep -E "error" "$out/build.log" | head -10 | say
  echo "-- build failed; once more without libdeflate" | say
  "$root/scripts/device_configure.sh" "$build" "$out/configure.log" "${optix[@]}" "${python[@]}" -DBVHF_LIBDEFLATE=OFF || finish 1
  cmake --build "$build" -j"$(nproc)" --target "${targets[@]}" > "$out/build.log" 2>&1 ||
    { grep -E "error" "$out/build.log" | head -30 | say; finish 1; }
fi
grep -E "bvhforge: libdeflate" "$out/configure.log" | say
log "built"
cli="$build/bvhforge"
# Registers and local memory of the traversal and conversion kernels.
cuobjdump --dump-resource-usage "$build/libbvhforge.a" 2>/dev/null | grep -A1 -E "frame_kernel|cwbvh_kernel" |
  grep -oE "Function [^ ]{0,70}|REG:[0-9]+|STACK:[0-9]+|LOCAL:[0-9]+" | paste -sd' ' | sed 's/ Function/\nFunction/g' > "$out/resources.txt"
head -8 "$out/resources.txt" | cut -c1-160 | say

if has 2 60; then
  log "test_accel: the GPU instances (wide8, frame schedules, closest points, and the rest)"
  timeout 150 "$build/tests/test_accel" --gtest_filter="${BVHF_GTEST_FILTER:-*/cuda:Wide8Encoding*}" > "$out/test_accel.log" 2>&1
  echo "test_accel rc=$? $(grep -E '^\[  (PASSED|FAILED)' "$out/test_accel.log" | tr '\n' ' ')" | say
  grep -E "Failure|FAILED  \]|Expected|Which is|differing" "$out/test_accel.log" | head -20 | say
fi

if has r 120; then
  log "treelet restructuring and triangle splitting: GPU trees against the CPU twin, frames"
  timeout 260 "$build/tests/test_cuda" --gtest_filter='Cuda.Treelet*:Cuda.Split*' > "$out/test_cuda_treelet.log" 2>&1
  echo "test_cuda treelet+split rc=$? $(grep -E '^\[  (PASSED|FAILED)' "$out/test_cuda_treelet.log" | tr '\n' ' ')" | say
  grep -E "Failure|FAILED  \]|Expected|Which is|node [0-9]" "$out/test_cuda_treelet.log" | head -20 | say
  for tool in ${BVHF_TREELET_SANITIZERS:-memcheck racecheck synccheck}; do
    has r 40 || break
    timeout 120 compute-sanitizer --tool "$tool" --error-exitcode 9 "$cli" render gnome --device cuda --treelet-rounds 3 \
      --width 160 --height 90 --out /tmp/bvhf-sanitize > "$out/sanitize-$tool-treelet.log" 2>&1
    echo "treelet $tool rc=$? $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' "$out/sanitize-$tool-treelet.log" | tail -1)" | say
    has r 40 || break
    timeout 120 compute-sanitizer --tool "$tool" --error-exitcode 9 "$cli" render gnome --device cuda --builder lbvh \
      --split-budget 0.5 --width 160 --height 90 --out /tmp/bvhf-sanitize > "$out/sanitize-$tool-split.log" 2>&1
    echo "split $tool rc=$? $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' "$out/sanitize-$tool-split.log" | tail -1)" | say
  done
fi

if has a 60; then
  log "AO beyond the course: ranges, radius, normals, denoiser against the CPU; sanitizers; costs; quality"
  timeout 200 "$build/tests/test_cuda" --gtest_filter='Cuda.AoRanges*' > "$out/test_cuda_ao.log" 2>&1
  echo "test_cuda AO rc=$? $(grep -E '^\[  (PASSED|FAILED)' "$out/test_cuda_ao.log" | tr '\n' ' ')" | say
  grep -E "Failure|FAILED  \]|Expected|Which is|differ" "$out/test_cuda_ao.log" | head -12 | say
  timeout 120 "$build/tests/test_accel" --gtest_filter='*AoOn*/cuda' > "$out/test_accel_ao.log" 2>&1
  echo "test_accel AO rc=$? $(grep -E '^\[  (PASSED|FAILED)' "$out/test_accel_ao.log" | tr '\n' ' ')" | say
  grep -E "Failure|FAILED  \]|Expected|Which is" "$out/test_accel_ao.log" | head -12 | say
  for tool in ${BVHF_AO_SANITIZERS:-memcheck racecheck synccheck}; do
    has a 40 || break
    timeout 120 compute-sanitizer --tool "$tool" --error-exitcode 9 "$cli" render gnome --device cuda --spp 16 --denoise \
      --ao-radius 0.5 --frame-schedule separate-ao --width 160 --height 90 --out /tmp/bvhf-sanitize > "$out/sanitize-$tool-ao.log" 2>&1
    echo "ao $tool rc=$? $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' "$out/sanitize-$tool-ao.log" | tail -1)" | say
  done
  if has a 60; then
    timeout 150 "$cli" bench sponza sanfrancisco dragon --device cuda --builder hploc --builds 2 --frames 20 --denoise \
      --ao-radius 1 --json "$out/bench-ao.json" > "$out/bench-ao.log" 2>&1
    echo "-- bench --denoise --ao-radius 1 (rc=$?)" | say
    grep -E "^  [a-z+]+ +build " "$out/bench-ao.log" | sed 's/.*frame/frame/' | cut -c1-220 | say
  fi
  if [ "${BVHF_AO_QUALITY:-1}" != 0 ] && has a 90; then
    mkdir -p "$OUT/ao-quality"
    (cd "$root" && PYTHONPATH="$build/python" timeout $((deadline - $(date +%s) - 15)) python3 bench/ao_quality.py \
       --shared "$BVHF_SHARED_DIR" --device cuda --out "$OUT/ao-quality" > "$out/ao-quality.log" 2>&1; echo "ao_quality rc=$?") | say
    cut -c1-160 "$out/ao-quality.log" | say
  fi
fi

if has p 60; then
  log "the Python tests on the GPU (cuda:0 instances of test_accel.py, test_gpu.py)"
  export XLA_PYTHON_CLIENT_PREALLOCATE=false
  (cd "$root/tests/python" && PYTHONPATH="$build/python" BVHF_CLI="$cli" timeout 200 python3 -m pytest -q -rs \
     -p no:cacheprovider test_accel.py test_gpu.py > "$out/pytest.log" 2>&1; echo "pytest rc=$?")  | say
  grep -E "passed|failed|SKIPPED|Error" "$out/pytest.log" | tail -12 | cut -c1-200 | say
  grep -cE "cuda:0\]? PASSED|cuda" "$out/pytest.log" > /dev/null
  (cd "$root/tests/python" && PYTHONPATH="$build/python" timeout 100 python3 -m pytest -q -p no:cacheprovider \
     test_accel.py -k "cuda" --collect-only 2>/dev/null | tail -1 | sed 's/^/cuda-parametrised tests: /') | say
fi

if has q 90; then
  log "quality: LBVH and H-PLOC with and without treelet restructuring, beside the sweep-SAH tree"
  timeout $((deadline - $(date +%s) - 20)) "$cli" bench ${BVHF_TREELET_SCENES:-sponza sanfrancisco bunny dragon dragon9 $BVHF_SHARED_DIR/data/meshes/architectural/japanese-temple.ply} --device cuda \
    --builder lbvh,lbvh+split,lbvh+trbvh,lbvh+trbvh+split,hploc,hploc+split,hploc+trbvh,sweep --quality --builds 5 --frames 10 \
    --json "$out/bench-treelet.json" > "$out/bench-treelet.log" 2>&1
  echo "-- treelet quality (rc=$?)" | say
  grep -E "^[a-z].*triangles, camera|^  [a-z+]+ +build |^ +phases" "$out/bench-treelet.log" | cut -c1-200 | say
  sed -n '/^scene  *triangles/,$p' "$out/bench-treelet.log" | cut -c1-200 | say
fi

if has n 90 && command -v ncu > /dev/null; then
  log "Nsight Compute: the frame kernel, bvh2 against wide8"
  for scene in ${BVHF_PROFILE_SCENES:-dragon sponza}; do
    for layout in bvh2 wide8 wide8:cwbvh_kernel; do
      has n 30 || break
      kernel=frame_kernel
      [[ "$layout" == *:* ]] && kernel=${layout#*:} layout=${layout%%:*}
      rep="$out/ncu-$scene-$layout-$kernel"
      timeout 120 ncu --clock-control none -k "regex:$kernel" -c 1 --import-source yes --section SpeedOfLight \
        --section WarpStateStats --section Occupancy --section MemoryWorkloadAnalysis --section InstructionStats \
        --section SchedulerStats --section LaunchStats --section SourceCounters -f -o "$rep" \
        "$cli" bench "$scene" --device cuda --builder hploc --layout "$layout" --builds 1 --frames 1 > "$rep.log" 2>&1
      echo "-- $scene $layout $kernel (rc=$?)" | say
      ncu --import "$rep.ncu-rep" --page details 2>/dev/null > "$rep.txt"
      grep -E "Duration|Registers Per|Achieved Occupancy|Compute \(SM\) Throughput|Memory Throughput|L1/TEX Hit|L2 Hit|DRAM Throughput|Executed Ipc A|Issue Slots Busy|Warp Cycles Per Issued|Executed Instructions  |No Eligible|Local Memory|Branch Instructions Ratio|Avg. Divergent" \
        "$rep.txt" | sed 's/  \+/ /g' | cut -c1-110 | say
      ncu --import "$rep.ncu-rep" --page raw --csv --metrics smsp__average_warp_latency_issue_stalled_long_scoreboard,smsp__average_warp_latency_issue_stalled_wait,smsp__average_warp_latency_issue_stalled_math_pipe_throttle,smsp__average_warp_latency_issue_stalled_short_scoreboard,smsp__average_warp_latency_issue_stalled_no_instruction,smsp__average_warp_latency_issue_stalled_lg_throttle,smsp__inst_executed_pipe_xu.sum,smsp__inst_executed_pipe_fma.sum,smsp__inst_executed_pipe_alu.sum,smsp__inst_executed_pipe_lsu.sum,smsp__thread_inst_executed_per_inst_executed.ratio \
        2>/dev/null | tail -2 > "$rep.raw.csv"
      python3 - "$rep.raw.csv" <<'PY' | say
import csv, sys
rows = list(csv.reader(open(sys.argv[1])))
if len(rows) == 2:
    for h, v in zip(*rows):
        if h.startswith("smsp__"):
            print(f"   {h.replace('smsp__', '').replace('average_warp_latency_issue_stalled_', 'stall_')}: {v}")
PY
    done
  done
fi

if has t 40; then
  log "time to the first frame (render --timings, whole process)"
  for scene in dragon9 procedural-30M; do
    t0=$(date +%s.%N)
    timeout 60 "$cli" render "$scene" --device cuda --timings --out /tmp/bvhf-first > "$out/render-$scene.log" 2>&1
    python3 -c "import sys, time; print(f\"process wall {time.time() - float(sys.argv[1]):.2f} s\")" "$t0" >> "$out/render-$scene.log"
    grep -E "^(scene|build|timings)|process wall" "$out/render-$scene.log" | cut -c1-250 | say
  done
fi

read -r -a scenes <<< "${BVHF_SCENES:-sponza bunny sanfrancisco dragon dragon9}"
quality="${BVHF_QUALITY---quality}"
if has 3 150; then
  log "standard workload: bvh2 and wide8 layouts, H-PLOC trees, in one run"
  for layout in bvh2 wide8; do
    timeout 200 "$cli" bench "${scenes[@]}" --device cuda --builder hploc --layout "$layout" --builds 10 --frames 10 $quality \
      --json "$out/bench-$layout.json" > "$out/bench-$layout.log" 2>&1
    echo "-- $layout (rc=$?)" | say
    grep -vE '^(scene  +[a-z0-9-]+:|build  +)' "$out/bench-$layout.log" | cut -c1-300 | say
  done
fi

if has 9 100; then
  log "frame schedules (item 3) through wide8: persistent threads, separate AO pass"
  for schedule in persistent separate-ao sorted-ao; do
    timeout 100 "$cli" bench sponza sanfrancisco dragon9 --device cuda --builder hploc --layout wide8 --builds 2 --frames 10 \
      --frame-schedule "$schedule" --json "$out/bench-wide8-$schedule.json" > "$out/bench-wide8-$schedule.log" 2>&1
    echo "-- wide8 $schedule (rc=$?)" | say
    sed -n '/^scene  /,/^$/p' "$out/bench-wide8-$schedule.log" | cut -c1-200 | say
  done
fi

if has 4 120 && [ -x "$build/bench/peers/optix/optix_bench" ]; then
  log "OptiX 9.0 on the same card"
  timeout 200 "$build/bench/peers/optix/optix_bench" --shared "$BVHF_SHARED_DIR" --json "$out/optix.json" "${scenes[@]}" > "$out/optix.log" 2>&1
  echo "optix rc=$?" | say
  tail -20 "$out/optix.log" | say
fi

if has 5 60; then
  log "compute-sanitizer: wide8 conversion and traversal"
  # memcheck over every schedule; racecheck and synccheck where shared memory, warp shuffles or
  # CUB's sort come in.
  for run in memcheck:fused memcheck:persistent memcheck:separate-ao memcheck:sorted-ao racecheck:fused racecheck:sorted-ao \
             synccheck:persistent synccheck:sorted-ao; do
    tool=${run%%:*} schedule=${run#*:}
    has 5 25 || break
    san=(render bunny --device cuda --layout wide8 --frame-schedule "$schedule" --width 160 --height 90 --out /tmp/bvhf-sanitize)
    timeout 120 compute-sanitizer --tool "$tool" --error-exitcode 9 "$cli" "${san[@]}" > "$out/sanitize-$tool-$schedule.log" 2>&1
    echo "$schedule $tool rc=$? $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' "$out/sanitize-$tool-$schedule.log" | tail -1)" | say
  done
fi

if has 7 60; then
  log "closest points and signed distances (issue 13)"
  timeout $((deadline - $(date +%s) - 5)) "$build/bench/accel_bench" --points-only --shared "$BVHF_SHARED_DIR" \
    --json "$out/points.json" > "$out/points.log" 2>&1
  echo "accel_bench rc=$?" | say
  sed -n '/^points /,$p' "$out/points.log" | say
fi
if has 8 45; then
  log "instances of the dragon: top-level builds, primary rays (issue 13)"
  timeout 120 "$build/bench/accel_bench" --instances-only --shared "$BVHF_SHARED_DIR" \
    --json "$out/instances.json" > "$out/instances.log" 2>&1
  echo "accel_bench rc=$?" | say
  sed -n '/^instances /,$p' "$out/instances.log" | say
  has 8 40 && for tool in memcheck racecheck; do
    timeout 90 compute-sanitizer --tool "$tool" --error-exitcode 9 "$build/tests/test_accel" \
      --gtest_filter='*InstancesOn.Hits*/cuda:*ClosestPointOn.Signs*/cuda' > "$out/sanitize-$tool-instances.log" 2>&1
    echo "instances+signs $tool rc=$? $(grep -E 'ERROR SUMMARY|RACECHECK SUMMARY' "$out/sanitize-$tool-instances.log" | tail -1)" | say
  done
fi
if has 6 60; then
  log "procedural-10M: bvh2 and wide8 builds"
  for layout in bvh2 wide8; do
    timeout 30 "$cli" bench procedural-10M --device cuda --builder hploc --layout "$layout" --builds 10 --frames 0 \
      --json "$out/bench-p10m-$layout.json" > "$out/bench-p10m-$layout.log" 2>&1
    sed -n '/^scene  /,$p' "$out/bench-p10m-$layout.log" | cut -c1-250 | say
  done
  log "test_cuda"
  left=$((deadline - $(date +%s) - 10))
  timeout "$((left < 150 ? left : 150))" "$build/tests/test_cuda" > "$out/test_cuda.log" 2>&1
  echo "test_cuda rc=$? $(grep -E '^\[  (PASSED|FAILED)' "$out/test_cuda.log" | tr '\n' ' ')" | say
  grep -E "FAILED  \]|Failure" "$out/test_cuda.log" | head -20 | say
fi
finish 0
