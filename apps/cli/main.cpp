// bvhforge: command-line entry point.
#include <cstdio>
#include <cstring>
#include <exception>
#include <new>
#include <string>

#include "bvhforge/error.h"
#include "cli/args.h"
#include "cli/commands.h"

namespace {

const char* kUsage = R"(usage: bvhforge <command> [options]

commands:
  render [SCENE]   build a BVH and write face_ids.png, ao.png, face_ids.npy, ao.npy
  bench SCENE...   build and trace timings (median of repeated runs) as a table and JSON
  info SCENE...    counts, bounds, degenerate triangles, load time
  overlaps SCENE   self-overlapping pairs of a mesh's triangle boxes (pairs sharing a vertex
                   dropped) or of random boxes ("boxes:1M[,overlaps=10,seed=1]"), counted and timed

SCENE is a mesh file (.obj, .ply, optionally .gz), a procedural spec
("procedural", "procedural:triangles=10M,seed=2"; the default), or a name of the
standard workload (gnome, sponza, bunny, sanfrancisco, dragon, dragon9,
procedural-10M, procedural-30M), read from the shared folder with its camera.

common options:
  --device cpu|cuda|cuda:N|auto  where to build and trace (auto: the GPU when present)
  --builder lbvh|hploc|sah|sweep  tree builder (default hploc; sah: binned, sweep: full sweep, the
                             quality reference; bench: a list, default lbvh,hploc,sah; a name may
                             end in +trbvh and/or +split, as hploc+trbvh+split)
  --morton 30|63             Morton code bits of the LBVH and H-PLOC (default 30)
  --morton-layout auto|course|cubic  the point each triangle sorts by and the cells:
                             course = centroid, each axis scaled alone (lbvh's default);
                             cubic = box centre, cubic cells (hploc's default)
  --sah-bins N, --max-leaf N binned-SAH builder settings (defaults 32, 8)
  --treelet-rounds N         rounds of treelet restructuring after the build (TRBVH, Karras and
                             Aila 2013; 0..8, default 0; bench: the rounds of "+trbvh" builders)
  --split-budget B           triangle splitting before the build (Karras and Aila 2013): up to
                             B * N extra references, 0..4, default 0; bench: the
                             budget of "+split" builders (0.3 where not given)
  --hploc-kernel K           GPU H-PLOC kernel variant for comparisons: standard (default),
                             shared-counter, key64, block256
  --layout auto|bvh2|wide8|simd8  what rays traverse: the binary tree, the compressed 8-wide
                             BVH made from it, or the CPU's SIMD 8-wide BVH (auto: simd8 on
                             the CPU, bvh2 on GPUs, where wide8 is slower today)
  --frame-tile WxH           GPU pixels per thread block of the frame kernel (default 16x8)
  --frame-schedule S         GPU frame schedule: fused (default), persistent, separate-ao, sorted-ao
  --test watertight|moller-trumbore   triangle test (default watertight)
  --ao-samples N             AO rays per hit pixel and frame (default 8, as the course; up to 65536)
  --ao-radius R              AO rays end at distance R (default inf: the course's unbounded rays)
  --denoise                  edge-aware filtering of the AO (SVGF's a-trous filter; render: ao.png
                             is the filtered AO, ao_noisy.png the frame before it; bench: its time)
  --camera FILE              MeshLab camera file (ViewState XML)
  --look-at ex,ey,ez,tx,ty,tz[,ux,uy,uz]  look-at camera; --fov DEG (vertical, 45)
  --up x|y|z                 up axis of the automatic camera (default y)
  --width W --height H       viewport (rescales a camera file; default 1920x1080)
  --shared DIR               the shared data folder (default ../shared, or $BVHF_SHARED_DIR)
  --max-decompressed SIZE    most a gzip mesh may inflate to (default 4G; 512M, 8G, bytes)

render:  --out DIR (default out), --save-camera FILE, --timings (the wall time of each stage:
         options, load, device set-up beyond the load it overlaps, build with upload, tree statistics,
         frame, outputs), --spp N (progressive AO: frames of --ao-samples accumulated to N samples
         per pixel, the first 8 the course's; also writes ao_variance.npy, the variance of each
         pixel's mean)
bench:   --builds N, --frames N (default 10 each; --frames 0 skips tracing), --ao-radius R and
         --denoise (rows keep the course's frame and add the frame with the radius, its mean AO,
         and the denoiser's time beside the frame's),
         --standard (every scene of the standard workload), --json FILE,
         --brute-force (also time brute-force frames: the oracle's speed),
         --collapse (SAH leaf collapsing to --max-leaf triangles after each build, on the
         build's device, timed as part of the build; frames then trace the collapsed tree),
         --quality (SAH with collapsed leaves and as BVH4/BVH8, and a table relative to
         the binned-SAH tree when sah is among the builders; with --device cuda, the
         GPU's BVH4/BVH8 conversion is timed too)
overlaps: --margin M (pairs closer than M also count), --out pairs.npy (uint32, (pairs, 2)),
         --max-pairs N (more is an error, exit 4; it also bounds the memory the query holds),
         --keep-adjacent (keep pairs of triangles that share a vertex), --repeat N (medians),
         --json FILE

limits: coordinates (vertices, camera centres) within +-2^40 (1.1e12), where float32 ray
        tests stop overflowing; at most 2^30 - 1 triangles and 2^32 - 1 vertices; viewports up
        to 2^20 pixels a side and 2^32 pixels in all. Outputs are written whole or not at all
        (to a temporary file beside each, renamed into place), and every output path is
        checked before any work starts.

exit codes:
  0  success
  1  the input cannot be used: a mesh, camera or scene (the message names the file and line
     or element), a value out of range, or an unavailable device
  2  usage: an unknown command or option, a missing or malformed option value
  3  an output could not be written (the message names the file and the system's reason)
  4  overlaps: more pairs than --max-pairs
  5  out of memory (host or GPU; the message says how much was asked for)
  70 internal error (a bug in bvhforge: please report it with the command line)
)";

/// The exit codes of the table above.
enum ExitCode : int {
    kExitOk = 0,
    kExitInput = 1,
    kExitUsage = 2,
    kExitWrite = 3,
    kExitOutOfMemory = 5,
    kExitInternal = 70,
};

}  // namespace

int main(int argc, char** argv) {
    using namespace bvhforge;
    if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h") || !std::strcmp(argv[1], "help")) {
        std::fputs(kUsage, argc < 2 ? stderr : stdout);
        return argc < 2 ? kExitUsage : kExitOk;
    }
    const std::string command = argv[1];
    try {
        cli::Args args(argc, argv, 2);
        if (command == "render") return cli::run_render(args);
        if (command == "bench") return cli::run_bench(args);
        if (command == "info") return cli::run_info(args);
        if (command == "overlaps") return cli::run_overlaps(args);
        throw cli::UsageError("unknown command '" + command + "'");
    } catch (const cli::UsageError& e) {
        std::fprintf(stderr, "bvhforge: %s\n(bvhforge --help lists the commands, options and exit codes)\n", e.what());
        return kExitUsage;
    } catch (const WriteError& e) {
        std::fprintf(stderr, "bvhforge: error: %s\n", e.what());
        return kExitWrite;
    } catch (const OutOfMemory& e) {
        std::fprintf(stderr, "bvhforge: error: %s\n", e.what());
        return kExitOutOfMemory;
    } catch (const Error& e) {
        std::fprintf(stderr, "bvhforge: error: %s\n", e.what());
        return kExitInput;
    } catch (const std::bad_alloc&) {
        std::fprintf(stderr, "bvhforge: error: out of host memory\n");
        return kExitOutOfMemory;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "bvhforge: internal error: %s\n", e.what());
        return kExitInternal;
    }
}
