// bvhforge render | bench | info.
#include "cli/commands.h"

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <future>
#include <map>
#include <utility>
#include <optional>

#include "bvhf_git_version.h"
#include "bvhforge/accel.h"
#include "bvhforge/error.h"
#include "bvhforge/tools/camera_io.h"
#include "bvhforge/tools/image.h"
#include "bvhforge/tools/output_files.h"
#include "bvhforge/tools/scene.h"
#include "cli/progress.h"
#include "cli/scene_setup.h"
#include "report/json.h"
#include "util/timer.h"

namespace bvhforge::cli {
namespace {

double median(std::vector<double> v) {
    if (v.empty()) return 0;
    std::sort(v.begin(), v.end());
    const size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/// parse(text), with its Error (an unknown name) turned into a usage error of `option`.
template <class Parse>
auto parse_option(const std::string& option, const std::string& text, Parse&& parse) {
    try {
        return parse(text);
    } catch (const Error& e) {
        throw UsageError(option + ": " + e.what());
    }
}

/// The treelet rounds of a "+trbvh" builder when --treelet-rounds does not say: rounds after the
/// third lowered the bunny's SAH cost by less than 0.3% (docs/performance.md).
constexpr uint32_t kDefaultTreeletRounds = 3;

/// The split budget of a "+split" builder when --split-budget does not say: Karras and Aila's
/// 30% more references (section 5).
constexpr float kDefaultSplitBudget = 0.3f;

/// A CLI builder name: a builder's name ("hploc"), then optionally "+trbvh" (treelet
/// restructuring) and "+split" (triangle splitting), in any order ("hploc+trbvh+split").
struct BuilderName {
    std::string builder;
    bool trbvh = false, split = false;
};
BuilderName parse_builder_name(const std::string& name) {
    BuilderName out;
    out.builder = name;
    for (bool found = true; found;) {
        found = false;
        for (const char* suffix : {"+trbvh", "+split"}) {
            const size_t n = std::strlen(suffix);
            const std::string& b = out.builder;
            if (b.size() > n && b.compare(b.size() - n, n, suffix) == 0) {
                (suffix[1] == 't' ? out.trbvh : out.split) = true;
                out.builder.resize(b.size() - n);
                found = true;
            }
        }
    }
    return out;
}

/// `o` with the builder a CLI name gives; a "+trbvh" builder restructures for --treelet-rounds
/// rounds, 3 where it is not given; a "+split" builder splits with --split-budget, 0.3 where it is
/// not given.
BuildOptions with_builder(BuildOptions o, const std::string& name) {
    const BuilderName n = parse_builder_name(name);
    o.builder = parse_option("--builder", n.builder, parse_builder);
    if (n.trbvh && o.treelet_rounds == 0) o.treelet_rounds = kDefaultTreeletRounds;
    if (n.split && o.split_budget == 0) o.split_budget = kDefaultSplitBudget;
    return o;
}

BuildOptions build_options_from(Args& args, const std::string& builder) {
    BuildOptions o;
    const std::string morton = args.option_or("--morton", "30");
    if (morton == "30") o.morton = MortonBits::bits30;
    else if (morton == "63") o.morton = MortonBits::bits63;
    else throw UsageError("--morton must be 30 or 63");
    const std::string layout = args.option_or("--morton-layout", "auto");
    if (layout == "auto") o.morton_layout = MortonLayout::automatic;
    else if (layout == "course") o.morton_layout = MortonLayout::course;
    else if (layout == "cubic") o.morton_layout = MortonLayout::cubic;
    else throw UsageError("--morton-layout must be auto, course or cubic");
    o.sah_bins = static_cast<uint32_t>(args.uint_option("--sah-bins", 2, 64).value_or(o.sah_bins));
    o.max_leaf_size = static_cast<uint32_t>(args.uint_option("--max-leaf", 1, 64).value_or(o.max_leaf_size));
    o.hploc_kernel = parse_option("--hploc-kernel", args.option_or("--hploc-kernel", "standard"), parse_hploc_kernel);
    o.layout = parse_option("--layout", args.option_or("--layout", "auto"), parse_trace_layout);
    o.treelet_rounds = static_cast<uint32_t>(args.uint_option("--treelet-rounds", 0, 8).value_or(o.treelet_rounds));
    o.split_budget = static_cast<float>(args.real_option("--split-budget", 0.0, kMaxSplitBudget).value_or(o.split_budget));
    return with_builder(o, builder);
}

/// Checks --device's spelling (a usage error) before any work; the device itself is opened later.
void check_device_name(const std::string& device) {
    const bool known = device == "cpu" || device == "auto" || device == "cuda" || device.rfind("cuda:", 0) == 0;
    if (!known) throw UsageError("--device must be cpu, cuda, cuda:N or auto, got '" + device + "'");
}

/// The Accel on --device (cpu, cuda, cuda:N, auto): auto falls back to the CPU without a GPU.
Accel make_accel(const std::string& device) {
    check_device_name(device);
    try {
        return Accel(parse_device(device));
    } catch (const OutOfMemory&) {
        throw;
    } catch (const Error& e) {
        throw Error("--device " + device + ": " + e.what());
    }
}

/// An output file option's path ("" when not given; given but empty is a usage error).
std::string output_option(Args& args, const std::string& name) {
    const std::optional<std::string> path = args.option(name);
    if (path && path->empty()) throw UsageError(name + " needs a file name");
    return path.value_or("");
}

/// "cpu" or "cuda", as reports name the device kind.
const char* device_kind(const Accel& accel) { return accel.device().is_cpu() ? "cpu" : "cuda"; }

RenderOptions render_options_from(Args& args) {
    RenderOptions o;
    o.test = parse_option("--test", args.option_or("--test", "watertight"), parse_triangle_test);
    o.ao_samples = static_cast<uint32_t>(args.uint_option("--ao-samples", 0, kMaxAoSamples).value_or(8));
    o.ao_radius = static_cast<float>(args.real_option("--ao-radius", 1e-30, std::numeric_limits<double>::infinity())
                                         .value_or(std::numeric_limits<double>::infinity()));
    o.denoise.enabled = args.flag("--denoise");
    if (o.denoise.enabled && o.ao_samples == 0) throw UsageError("--denoise needs AO samples (--ao-samples > 0)");
    if (const auto tile = args.option("--frame-tile")) {  // a benchmark knob: the GPU's pixels per block
        unsigned w = 0, h = 0;
        char extra = 0;
        if (std::sscanf(tile->c_str(), "%ux%u%c", &w, &h, &extra) != 2 || w == 0 || h == 0 || w * h > 1024) {
            throw UsageError("--frame-tile must be WxH with 1..1024 pixels, got '" + *tile + "'");
        }
        o.tile_width = w;
        o.tile_height = h;
    }
    o.schedule = parse_option("--frame-schedule", args.option_or("--frame-schedule", "fused"), parse_frame_schedule);
    return o;
}

/// Milliseconds of one frame on the Accel's device, the result discarded (no copy back).
double time_frame(Accel& accel, const Camera& camera, const RenderOptions& options) {
    return accel.time_ms([&] { accel.render(camera, options, FrameOutputs{}); });
}

std::string phases_text(const std::vector<Phase>& phases) {
    std::string out;
    for (const Phase& p : phases) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%s%s %.3f", out.empty() ? "" : ", ", p.name.c_str(), p.ms);
        out += buf;
    }
    return out + " ms";
}

struct FrameSummary {
    double hit_fraction = 0, mean_ao = 0;
};

FrameSummary summarize(const Frame& f) {
    FrameSummary s;
    size_t hits = 0;
    double ao = 0;
    for (size_t p = 0; p < f.face_ids.size(); ++p) {
        hits += f.face_ids[p] >= 0;
        if (!f.ao.empty()) ao += f.ao[p];
    }
    s.hit_fraction = f.face_ids.empty() ? 0 : double(hits) / double(f.face_ids.size());
    s.mean_ao = f.ao.empty() ? 0 : ao / double(f.ao.size());
    return s;
}

/// "1:120 2:40 3:7" — leaves by triangle count.
std::string histogram_text(const std::vector<uint64_t>& h) {
    std::string out;
    for (size_t k = 1; k < h.size(); ++k) {
        if (h[k] == 0) continue;
        if (!out.empty()) out += ' ';
        out.append(std::to_string(k)).append(":").append(std::to_string(h[k]));
    }
    return out;
}

void write_json(const JsonWriter& json, const std::string& path) {
    write_file_atomically(path, json.str() + "\n");
    std::printf("wrote %s\n", path.c_str());
}

std::string today() {
    const std::time_t now = std::time(nullptr);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%d", std::gmtime(&now));
    return buf;
}

}  // namespace

int run_info(Args& args) {
    const std::string shared = shared_dir_from(args);
    const LoadOptions load = load_options_from(args);
    const std::vector<std::string> scenes = args.positionals();
    if (scenes.empty()) throw UsageError("info needs at least one SCENE");
    for (const std::string& spec : scenes) {
        const LoadedScene s = load_scene_arg(spec, shared, load);
        const MeshStats st = mesh_stats(s.scene.mesh);
        std::printf("%s\n", s.name.c_str());
        std::printf("  vertices      %llu\n", (unsigned long long)st.vertices);
        std::printf("  triangles     %llu\n", (unsigned long long)st.triangles);
        std::printf("  degenerate    %llu (zero area)\n", (unsigned long long)st.degenerate);
        std::printf("  bounds        (%g, %g, %g) - (%g, %g, %g)\n", st.bounds.lo.x, st.bounds.lo.y, st.bounds.lo.z,
                    st.bounds.hi.x, st.bounds.hi.y, st.bounds.hi.z);
        std::printf("  centroids     (%g, %g, %g) - (%g, %g, %g)\n", st.centroid_bounds.lo.x, st.centroid_bounds.lo.y,
                    st.centroid_bounds.lo.z, st.centroid_bounds.hi.x, st.centroid_bounds.hi.y, st.centroid_bounds.hi.z);
        std::printf("  load time     %.1f ms\n", s.load_ms);
    }
    return 0;
}

/// Progressive AO (render --spp): frames of options.ao_samples from sample 0 (`first` is the
/// first of them, already rendered) accumulated to `spp` samples per pixel; with denoise, the mean
/// is filtered on the host (the frames' own denoise filters one frame). The frame returned holds
/// the mean (and, denoised, the noisy mean beside it); `files` gets ao_variance.npy.
Frame accumulate_frames(Accel& accel, const Camera& camera, const RenderOptions& options, uint32_t spp, const Frame& first,
                        std::vector<std::pair<std::string, std::string>>& files) {
    RenderOptions o = options;
    o.denoise.enabled = false;
    Frame out = first;
    AoAccumulation acc;
    Stopwatch watch;
    {
        Progress progress("accumulating");
        const uint32_t n = std::min(o.ao_samples, spp);
        if (options.denoise.enabled || n != o.ao_samples) {  // the first frame, raw and of at most spp samples
            o.ao_samples = n;
            acc.add(accel.render(camera, o), n);
        } else {
            acc.add(first, n);
        }
        while (acc.samples() < spp) {
            o.ao_first_sample = acc.samples();
            o.ao_samples = std::min(options.ao_samples, spp - acc.samples());
            progress.detail(std::to_string(acc.samples()) + "/" + std::to_string(spp) + " samples");
            acc.add(accel.render(camera, o), o.ao_samples);
        }
    }
    out.ao = acc.mean();
    out.ao_noisy.clear();
    const double ms = watch.elapsed_ms();
    if (options.denoise.enabled) {
        // The normals the filter needs: one primary-only frame with them.
        const size_t pixels = out.face_ids.size();
        std::vector<Vec3> normals(pixels);
        FrameOutputs guides;
        guides.normals = host_view(&normals[0].x, pixels, 3);
        RenderOptions primary = options;
        primary.ao_samples = 0;
        primary.denoise.enabled = false;
        accel.render(camera, primary, guides);
        out.ao_noisy = out.ao;
        out.ao = denoise_ao(camera, out.face_ids, out.t, normals, out.ao_noisy, spp, options.denoise);
    }
    const std::vector<float> variance = acc.variance();
    Frame var = out;
    var.ao = variance;
    files.push_back({"ao_variance.npy", ao_npy_bytes(var)});
    const FrameSummary sum = summarize(out);
    double mean_se = 0;
    size_t hits = 0;
    for (size_t p = 0; p < variance.size(); ++p) {
        if (out.face_ids[p] < 0) continue;
        mean_se += std::sqrt(double(variance[p]));
        ++hits;
    }
    std::printf("spp       %u samples per pixel in %.1f ms (frames of %u), mean AO %.4f%s, mean standard error %.4f\n", spp, ms,
                options.ao_samples, sum.mean_ao, options.denoise.enabled ? " (denoised)" : "", hits ? mean_se / hits : 0.0);
    return out;
}

int run_render(Args& args) {
    // Wall time of each stage, end to end (issue 14, item 5): what a first frame costs.
    std::vector<Phase> stages;
    Stopwatch stage;
    const std::string shared = shared_dir_from(args);
    const LoadOptions load = load_options_from(args);
    const CameraOptions cam_opts = camera_options_from(args);
    const BuildOptions build_opts = build_options_from(args, args.option_or("--builder", "hploc"));
    const RenderOptions render_opts = render_options_from(args);
    const std::optional<uint64_t> spp_option = args.uint_option("--spp", 1, 0xFFFFFFFFull);
    const bool progressive = spp_option.has_value();
    const uint32_t spp = static_cast<uint32_t>(spp_option.value_or(render_opts.ao_samples));
    if (progressive && render_opts.ao_samples == 0) throw UsageError("--spp needs AO samples (--ao-samples > 0)");
    const std::string out_dir = args.option_or("--out", "out");
    if (out_dir.empty()) throw UsageError("--out needs a folder name");
    const std::string device = args.option_or("--device", "auto");
    const std::string save_camera = output_option(args, "--save-camera");
    const bool timings = args.flag("--timings");
    const std::vector<std::string> pos = args.positionals();
    if (pos.size() > 1) throw UsageError("render takes at most one SCENE");
    const std::string spec = pos.empty() ? "procedural" : pos[0];
    check_device_name(device);
    // Every output is checked before any work: a bad --out is not found after the frame.
    check_output_folder(out_dir, "--out");
    if (!save_camera.empty()) check_output_file(save_camera, "--save-camera");

    stages.push_back(Phase{"options", stage.lap_ms()});
    // The device is set up while the scene loads: CUDA's start (its context, a stream, pinned
    // memory) takes a good part of a first frame and needs nothing from the scene. A load that
    // fails is still the error reported (the future's end waits for the set-up and drops it).
    std::future<Accel> accel_ready = std::async(std::launch::async, [&] { return make_accel(device); });
    const LoadedScene scene = load_scene_arg(spec, shared, load);
    std::string camera_source;
    const Camera camera = choose_camera(cam_opts, scene, camera_source);
    stages.push_back(Phase{"load", stage.lap_ms()});
    Accel accel = accel_ready.get();
    stages.push_back(Phase{"device", stage.lap_ms()});  // what the set-up took beyond the load
    std::printf("scene     %s: %zu triangles, %zu vertices (loaded in %.1f ms)\n", scene.name.c_str(),
                scene.scene.mesh.triangles.size(), scene.scene.mesh.vertices.size(), scene.load_ms);
    std::printf("device    %s: %s\n", device_kind(accel), device_description(accel.device()).c_str());
    std::vector<Phase> phases;
    {
        Progress progress(std::string("building ") + builder_name(build_opts.builder));
        accel.build(scene.scene.mesh, build_opts);
        phases = accel.last_phases();
    }
    stages.push_back(Phase{"build", stage.lap_ms()});  // with the upload, on the wall clock
    const double build_ms = total_ms(phases);
    const BvhStats stats = accel.stats();
    stages.push_back(Phase{"stats", stage.lap_ms()});
    std::printf("build     %s: %.2f ms (%.1f MTris/s) [%s]\n", builder_name(build_opts.builder), build_ms,
                build_ms > 0 ? scene.scene.mesh.triangles.size() / build_ms / 1e3 : 0.0, phases_text(phases).c_str());
    std::printf("tree      SAH %.2f (C_i = %.1f, C_t = %.1f), %llu nodes, %llu leaves, depth %u (mean leaf %.1f), %.1f MB\n",
                stats.sah_cost, kSahCostInternal, kSahCostTriangle, (unsigned long long)stats.nodes,
                (unsigned long long)stats.leaves, stats.max_depth, stats.mean_leaf_depth, stats.bytes / 1e6);
    std::printf("leaves    by triangle count %s\n", histogram_text(stats.leaf_size_histogram).c_str());
    std::printf("camera    %u x %u from %s\n", camera.width, camera.height, camera_source.c_str());
    Frame frame;
    double frame_ms = 0;
    {
        Progress progress("rendering");
        Stopwatch watch;
        frame = accel.render(camera, render_opts);
        frame_ms = watch.elapsed_ms();
    }
    stages.push_back(Phase{"frame", stage.lap_ms()});  // with the download of the frame
    const FrameSummary sum = summarize(frame);
    const double ao_rays = double(camera.width) * camera.height * render_opts.ao_samples;
    std::printf("frame     %.1f ms (%.1f MRays/s AO metric, %s test), %.1f%% pixels hit, mean AO %.4f%s\n", frame_ms,
                frame_ms > 0 ? ao_rays / frame_ms / 1e3 : 0.0, triangle_test_name(render_opts.test),
                100 * sum.hit_fraction, sum.mean_ao, render_opts.denoise.enabled ? " (denoised)" : "");
    std::vector<std::pair<std::string, std::string>> extra_files;
    if (progressive) {
        frame = accumulate_frames(accel, camera, render_opts, spp, frame, extra_files);
        stages.push_back(Phase{"accumulation", stage.lap_ms()});
    }
    // The four files as one step: all written beside their names, then renamed into place.
    create_output_folder(out_dir, "--out");
    const std::filesystem::path dir(out_dir);
    // The two PNGs (most of the time here: deflate) are encoded at once.
    std::future<std::string> face_png = std::async(std::launch::async, [&] { return face_id_png_bytes(frame); });
    std::string ao_png = ao_png_bytes(frame);
    std::vector<std::pair<std::string, std::string>> files{{"face_ids.png", face_png.get()},
                                                           {"ao.png", std::move(ao_png)},
                                                           {"face_ids.npy", face_id_npy_bytes(frame)},
                                                           {"ao.npy", ao_npy_bytes(frame)}};
    if (!frame.ao_noisy.empty()) {
        Frame noisy = frame;
        noisy.ao = frame.ao_noisy;
        files.push_back({"ao_noisy.png", ao_png_bytes(noisy)});
        files.push_back({"ao_noisy.npy", ao_npy_bytes(noisy)});
    }
    for (auto& f : extra_files) files.push_back(std::move(f));
    std::vector<std::pair<std::string, std::string>> paths;
    std::string names;
    for (auto& [name, bytes] : files) {
        names += (names.empty() ? "" : ", ") + name;
        paths.push_back({(dir / name).string(), std::move(bytes)});
    }
    write_files_atomically(paths);
    if (!save_camera.empty()) save_meshlab_camera(camera, save_camera);
    stages.push_back(Phase{"outputs", stage.lap_ms()});
    std::printf("wrote     %s/{%s}\n", out_dir.c_str(), names.c_str());
    if (timings) {
        std::printf("timings   %.1f ms in all, wall clock [%s]\n", total_ms(stages), phases_text(stages).c_str());
    }
    return 0;
}

int run_bench(Args& args) {
    const std::string shared = shared_dir_from(args);
    const LoadOptions load = load_options_from(args);
    const CameraOptions cam_opts = camera_options_from(args);
    // Rows time the course's frame; --ao-radius and --denoise add the frame with the radius and the
    // denoiser's time beside it (issue 17).
    const RenderOptions extras = render_options_from(args);
    RenderOptions render_opts = extras;
    render_opts.ao_radius = std::numeric_limits<float>::infinity();
    render_opts.denoise.enabled = false;
    const bool with_radius = extras.ao_radius < std::numeric_limits<float>::infinity();
    const bool quality = args.flag("--quality");
    // The quality report's reference is the full-sweep SAH tree, so --quality builds it too.
    const std::vector<std::string> builders =
        split_list(args.option_or("--builder", quality ? "lbvh,hploc,sah,sweep" : "lbvh,hploc,sah"));
    const std::string device = args.option_or("--device", "auto");
    const std::string json_path = output_option(args, "--json");
    const uint32_t builds = static_cast<uint32_t>(args.uint_option("--builds", 1, 10000).value_or(10));
    const uint32_t frames = static_cast<uint32_t>(args.uint_option("--frames", 0, 10000).value_or(10));
    const bool standard = args.flag("--standard");
    const bool brute_force = args.flag("--brute-force");
    const bool collapse = args.flag("--collapse");  // SAH leaf collapsing after each build, timed with it
    // The common options (--morton, --sah-bins, --max-leaf) are parsed once and apply to every builder;
    // --treelet-rounds applies to the "+trbvh" rows alone and --split-budget to the "+split" rows,
    // so that "hploc", "hploc+trbvh" and "hploc+trbvh+split" compare.
    const BuildOptions common = build_options_from(args, parse_builder_name(builders.at(0)).builder);
    std::map<std::string, BuildOptions> build_opts;
    for (const std::string& b : builders) {
        build_opts[b] = with_builder(common, b);
        if (!parse_builder_name(b).trbvh) build_opts[b].treelet_rounds = 0;
        if (!parse_builder_name(b).split) build_opts[b].split_budget = 0;
    }
    std::vector<std::string> scenes = args.positionals();
    if (standard) {
        for (const WorkloadScene& ws : standard_workload()) scenes.push_back(ws.name);
    }
    if (scenes.empty()) throw UsageError("bench needs SCENE arguments or --standard");
    check_device_name(device);
    if (!json_path.empty()) check_output_file(json_path, "--json");

    Accel accel = make_accel(device);
    const std::string hardware = device_description(accel.device());
    std::printf("bvhforge %s (%s), %s, device %s: %s\n", BVHF_VERSION, BVHF_GIT_COMMIT, today().c_str(),
                device_kind(accel), hardware.c_str());
    std::printf("median of %u builds and %u frames after one warm-up each; frame metric = W*H*%u AO rays / frame time;"
                " frame schedule %s\n",
                builds, frames, render_opts.ao_samples, frame_schedule_name(render_opts.schedule));

    JsonWriter json;
    json.begin_object();
    json.value("tool", "bvhforge bench").value("version", BVHF_VERSION).value("commit", BVHF_GIT_COMMIT);
    json.value("date", today()).value("device", device_kind(accel)).value("hardware", hardware);
    json.value("triangle_test", triangle_test_name(render_opts.test)).value("ao_samples", uint64_t(render_opts.ao_samples));
    json.value("frame_schedule", frame_schedule_name(render_opts.schedule));
    json.value("builds", uint64_t(builds)).value("frames", uint64_t(frames));
    json.begin_array("results");

    struct Row {
        std::string scene, builder;
        uint64_t tris;
        double build_ms, sah, frame_ms, frame_mrays, primary_mrays, hit;
        double sah_collapsed = 0, sah_bvh4 = 0, sah_bvh8 = 0;
        double convert4_ms = 0, convert8_ms = 0;  // the device's BVH2 -> BVH4 / BVH8 conversion
        double misc_ms = 0, sort_ms = 0;           // bounds + Morton codes, and the sort (medians)
        double radius_frame_ms = 0, radius_mean_ao = 0;  // --ao-radius
        double denoise_ms = 0;                           // --denoise: frame with the denoiser - frame
    };
    std::vector<Row> rows;
    for (const std::string& spec : scenes) {
        const LoadedScene scene = load_scene_arg(spec, shared, load);
        std::string camera_source;
        const Camera camera = choose_camera(cam_opts, scene, camera_source);
        const uint64_t tris = scene.scene.mesh.triangles.size();
        accel.build(scene.scene.mesh, build_opts[builders.at(0)]);  // the geometry in (and a first build)
        std::printf("\n%s: %llu triangles, camera %u x %u from %s\n", scene.name.c_str(), (unsigned long long)tris,
                    camera.width, camera.height, camera_source.c_str());
        for (const std::string& builder : builders) {
            const BuildOptions& bo = build_opts[builder];
            std::vector<double> totals;
            std::map<std::string, std::vector<double>> phase_ms;
            std::vector<std::string> phase_order;
            {
                Progress progress("building " + builder + " on " + scene.name);
                const auto build_tree = [&] {
                    accel.rebuild(bo);
                    std::vector<Phase> phases = accel.last_phases();
                    if (collapse) {
                        for (const Phase& p : accel.collapse_leaves(bo.max_leaf_size)) phases.push_back(p);
                    }
                    return phases;
                };
                build_tree();  // warm-up
                accel.validate();
                for (uint32_t k = 0; k < builds; ++k) {
                    progress.detail(std::to_string(k + 1) + "/" + std::to_string(builds));
                    const std::vector<Phase> phases = build_tree();
                    double total = 0;
                    for (const Phase& p : phases) {
                        if (phase_ms.find(p.name) == phase_ms.end()) phase_order.push_back(p.name);
                        phase_ms[p.name].push_back(p.ms);
                        total += p.ms;
                    }
                    totals.push_back(total);
                }
            }
            const BvhStats stats = accel.stats();
            const double build_ms = median(totals);
            Row row{scene.name, builder, tris, build_ms, stats.sah_cost, 0, 0, 0, 0};
            for (const char* name : {"bounds", "morton"}) {
                if (phase_ms.count(name)) row.misc_ms += median(phase_ms[name]);
            }
            if (phase_ms.count("sort")) row.sort_ms = median(phase_ms["sort"]);
            // Quality of the wide trees this BVH2 converts to (CPU conversion, after SAH leaf
            // collapsing to the SAH builder's leaf limit, so every tree is compared with leaves of
            // the same maximum size; wide SAH counts one C_i per wide node).
            if (quality) {
                Accel collapsed = accel.to(Device::cpu());
                collapsed.collapse_leaves(bo.max_leaf_size);
                row.sah_collapsed = collapsed.sah_cost();
                row.sah_bvh4 = collapsed.convert_to_wide(4).sah_cost;
                row.sah_bvh8 = collapsed.convert_to_wide(8).sah_cost;
                // The conversion as the device does it, of the tree as built (median of `builds`).
                for (uint32_t width : {4u, 8u}) {
                    std::vector<double> ms;
                    accel.convert_to_wide(width);  // warm-up
                    for (uint32_t k = 0; k < builds; ++k) ms.push_back(total_ms(accel.convert_to_wide(width).phases));
                    (width == 4 ? row.convert4_ms : row.convert8_ms) = median(ms);
                }
            }
            double primary_ms = 0;
            double json_brute_ms = 0;
            FrameSummary fs;
            // The median of `count` frames of `o` after a warm-up.
            const auto median_frame = [&](Progress& progress, const RenderOptions& o, const char* what, uint32_t count) {
                std::vector<double> ms;
                time_frame(accel, camera, o);
                for (uint32_t k = 0; k < count; ++k) {
                    progress.detail(std::string(what) + " " + std::to_string(k + 1) + "/" + std::to_string(count));
                    ms.push_back(time_frame(accel, camera, o));
                }
                return median(ms);
            };
            if (frames > 0) {
                Progress progress("tracing " + scene.name + " with " + builder);
                fs = summarize(accel.render(camera, render_opts));  // the frame's figures
                row.frame_ms = median_frame(progress, render_opts, "frame", frames);
                RenderOptions primary = render_opts;
                primary.ao_samples = 0;
                primary_ms = median_frame(progress, primary, "primary", frames);
                const double pixels = double(camera.width) * camera.height;
                row.frame_mrays = pixels * render_opts.ao_samples / row.frame_ms / 1e3;
                row.primary_mrays = pixels / primary_ms / 1e3;
                row.hit = fs.hit_fraction;
                if (with_radius) {
                    RenderOptions radius = render_opts;
                    radius.ao_radius = extras.ao_radius;
                    row.radius_mean_ao = summarize(accel.render(camera, radius)).mean_ao;
                    row.radius_frame_ms = median_frame(progress, radius, "radius", frames);
                }
                if (extras.denoise.enabled) {
                    RenderOptions denoised = render_opts;
                    denoised.denoise = extras.denoise;
                    row.denoise_ms = median_frame(progress, denoised, "denoised", frames) - row.frame_ms;
                }
            }
            rows.push_back(row);
            std::printf("  %-5s build %9.3f ms %8.1f MTris/s  SAH %7.2f  depth %3u  %7.1f MB", builder.c_str(), build_ms,
                        tris / build_ms / 1e3, stats.sah_cost, stats.max_depth, stats.bytes / 1e6);
            if (frames > 0) {
                std::printf("  frame %9.2f ms %8.1f MRays/s  primary %8.1f MRays/s  hit %.1f%%  AO %.4f", row.frame_ms,
                            row.frame_mrays, row.primary_mrays, 100 * fs.hit_fraction, fs.mean_ao);
                if (with_radius) {
                    std::printf("  radius %g: frame %.2f ms, AO %.4f", extras.ao_radius, row.radius_frame_ms, row.radius_mean_ao);
                }
                if (extras.denoise.enabled) {
                    std::printf("  denoise %.3f ms (%.1f%% of the frame)", row.denoise_ms, 100 * row.denoise_ms / row.frame_ms);
                }
            }
            if (brute_force && frames > 0) {
                Progress progress("brute-force frames of " + scene.name);
                RenderOptions brute = render_opts;
                brute.brute_force = true;
                const double brute_ms = median_frame(progress, brute, "frame", std::min<uint32_t>(frames, 3));
                std::printf("\n        brute force: frame %.2f ms (%.1f MRays/s), BVH %.1fx faster", brute_ms,
                            double(camera.width) * camera.height * render_opts.ao_samples / brute_ms / 1e3,
                            brute_ms / row.frame_ms);
                json_brute_ms = brute_ms;
            }
            if (quality) {
                std::printf("\n        SAH with leaves <= %u: %.2f, as BVH4 %.2f, as BVH8 %.2f; conversion of the"
                            " built tree to BVH4 %.3f ms, BVH8 %.3f ms", bo.max_leaf_size, row.sah_collapsed,
                            row.sah_bvh4, row.sah_bvh8, row.convert4_ms, row.convert8_ms);
            }
            std::printf("\n        phases (median ms):");
            for (const std::string& name : phase_order) std::printf(" %s %.3f", name.c_str(), median(phase_ms[name]));
            uint64_t slots = 0;  // leaf slots: references after splitting (each leaf's triangles once)
            for (size_t k = 0; k < stats.leaf_size_histogram.size(); ++k) slots += k * stats.leaf_size_histogram[k];
            if (bo.split_budget > 0) {
                std::printf("\n        triangle splitting (budget %.2f): %llu leaf slots for %llu triangles (+%.1f%%)",
                            bo.split_budget, (unsigned long long)slots, (unsigned long long)tris, 100.0 * (double(slots) / tris - 1));
            }
            TraversalStats traversal;
            if (quality && frames > 0) {
                traversal = accel.traversal_stats(camera, render_opts, 4);
                std::printf("\n        traversal (%s, every 4th pixel each way): primary %.1f nodes %.1f triangles per ray,"
                            " AO %.1f nodes %.1f triangles per ray",
                            trace_layout_name(accel.trace_layout()), traversal.nodes_per_primary, traversal.triangles_per_primary,
                            traversal.nodes_per_ao, traversal.triangles_per_ao);
            }
            std::printf("\n        layout %s, device memory %.1f MB (%.1f bytes per triangle, geometry and workspace included;"
                        " traced nodes and triangles %.1f)\n",
                        trace_layout_name(accel.trace_layout()), accel.memory_bytes() / 1e6,
                        double(accel.memory_bytes()) / double(tris), double(accel.trace_bytes()) / double(tris));
            std::fflush(stdout);

            json.begin_object();
            json.value("scene", scene.name).value("triangles", tris).value("builder", builder);
            json.value("collapse_max_leaf_after_build", uint64_t(collapse ? bo.max_leaf_size : 0));
            json.value("morton_bits", uint64_t(static_cast<int>(bo.morton)));
            json.value("layout", trace_layout_name(accel.trace_layout()));
            json.value("device_bytes", uint64_t(accel.memory_bytes()));
            json.value("trace_bytes", uint64_t(accel.trace_bytes()));
            json.value("morton_layout", is_top_down_sah(bo.builder)                          ? "none"
                                        : resolved_morton_layout(bo) == MortonLayout::cubic ? "cubic"
                                                                                             : "course");
            json.value("build_ms_median", build_ms).value("build_mtris_per_s", tris / build_ms / 1e3);
            json.begin_object("phases_ms_median");
            for (const std::string& name : phase_order) json.value(name.c_str(), median(phase_ms[name]));
            json.end_object();
            json.value("sah_cost", stats.sah_cost).value("sah_c_inner", kSahCostInternal).value("sah_c_triangle", kSahCostTriangle);
            json.value("nodes", stats.nodes).value("leaves", stats.leaves).value("max_depth", uint64_t(stats.max_depth));
            json.value("treelet_rounds", uint64_t(bo.treelet_rounds)).value("split_budget", double(bo.split_budget));
            json.value("leaf_slots", slots);
            json.value("bvh_bytes", stats.bytes).value("mean_leaf_depth", stats.mean_leaf_depth);
            if (quality) {
                json.value("sah_cost_collapsed", row.sah_collapsed).value("collapse_max_leaf", uint64_t(bo.max_leaf_size));
                json.value("sah_cost_bvh4", row.sah_bvh4).value("sah_cost_bvh8", row.sah_bvh8);
                json.value("convert_bvh4_ms_median", row.convert4_ms).value("convert_bvh8_ms_median", row.convert8_ms);
                if (frames > 0) {
                    json.begin_object("traversal_per_ray");
                    json.value("nodes_primary", traversal.nodes_per_primary).value("triangles_primary", traversal.triangles_per_primary);
                    json.value("nodes_ao", traversal.nodes_per_ao).value("triangles_ao", traversal.triangles_per_ao);
                    json.value("node_bytes", uint64_t(traversal.node_bytes)).value("triangle_bytes", uint64_t(traversal.triangle_bytes));
                    json.end_object();
                }
            }
            json.begin_object("leaf_size_histogram");
            for (size_t k = 1; k < stats.leaf_size_histogram.size(); ++k) {
                if (stats.leaf_size_histogram[k]) json.value(std::to_string(k).c_str(), stats.leaf_size_histogram[k]);
            }
            json.end_object();
            if (frames > 0) {
                json.value("width", uint64_t(camera.width)).value("height", uint64_t(camera.height));
                json.value("camera", camera_source);
                json.value("frame_ms_median", row.frame_ms).value("frame_mrays_per_s", row.frame_mrays);
                json.value("primary_ms_median", primary_ms).value("primary_mrays_per_s", row.primary_mrays);
                json.value("hit_fraction", fs.hit_fraction).value("mean_ao", fs.mean_ao);
                if (json_brute_ms > 0) json.value("brute_force_frame_ms", json_brute_ms);
                if (with_radius) {
                    json.value("ao_radius", double(extras.ao_radius)).value("radius_frame_ms_median", row.radius_frame_ms);
                    json.value("radius_mean_ao", row.radius_mean_ao);
                }
                if (extras.denoise.enabled) json.value("denoise_ms", row.denoise_ms);
            }
            json.end_object();
        }
    }
    json.end_array();
    json.end_object();

    int name_width = 6;  // the builder column fits the longest name ("hploc+trbvh+split")
    for (const Row& r : rows) name_width = std::max(name_width, static_cast<int>(r.builder.size()));
    std::printf("\n%-16s %10s %-*s %11s %10s %8s %11s %10s %10s %6s\n", "scene", "triangles", name_width, "build", "build ms",
                "MTris/s", "SAH", "frame ms", "MRays/s", "prim MR/s", "hit %");
    for (const Row& r : rows) {
        std::printf("%-16s %10llu %-*s %11.3f %10.1f %8.2f %11.2f %10.1f %10.1f %6.1f\n", r.scene.c_str(),
                    (unsigned long long)r.tris, name_width, r.builder.c_str(), r.build_ms, r.tris / r.build_ms / 1e3, r.sah,
                    r.frame_ms, r.frame_mrays, r.primary_mrays, 100 * r.hit);
    }
    // The quality report in the shape of the H-PLOC paper's table: the build's phases (misc =
    // bounds and Morton codes; BVH2 = the rest of the build to the finished binary tree, its
    // leaves and, with --collapse, the collapse; each a median, so BVH2 is the median total less
    // the other two medians), the
    // device's conversion to BVH4, SAH relative to the reference tree of the same scene (binary
    // trees with collapsed leaves, and as BVH4; the full-sweep SAH tree where it was built, else
    // the binned one), and frames relative to the LBVH tree's and the reference's.
    const bool have_sweep = std::any_of(rows.begin(), rows.end(), [](const Row& r) { return r.builder == "sweep"; });
    const std::string reference_builder = have_sweep ? "sweep" : "sah";
    std::map<std::string, const Row*> reference, lbvh_row;
    for (const Row& r : rows) {
        if (r.builder == reference_builder) reference[r.scene] = &r;
        if (r.builder == "lbvh") lbvh_row[r.scene] = &r;
    }
    if (quality && !reference.empty()) {
        std::printf("\nquality relative to the %s tree (xref)\n", have_sweep ? "full-sweep SAH" : "binned-SAH");
        std::printf("%-14s %-*s %7s %7s %7s %8s %8s %7s %8s %9s %10s %7s %7s %9s\n", "quality", name_width, "build", "misc", "sort",
                    "BVH2", "build ms", "MTris/s", "conv4", "SAH xref", "BVH4 xref", "frame MR/s", "x lbvh", "x ref",
                    "prim MR/s");
        for (const Row& r : rows) {
            const auto ref = reference.find(r.scene);
            const auto lb = lbvh_row.find(r.scene);
            if (ref == reference.end()) continue;
            std::printf("%-14s %-*s %7.3f %7.3f %7.3f %8.3f %8.1f %7.3f %8.3f %9.3f %10.1f %7.3f %7.3f %9.1f\n",
                        r.scene.c_str(), name_width, r.builder.c_str(), r.misc_ms, r.sort_ms, r.build_ms - r.misc_ms - r.sort_ms,
                        r.build_ms, r.tris / r.build_ms / 1e3, r.convert4_ms, r.sah_collapsed / ref->second->sah_collapsed,
                        r.sah_bvh4 / ref->second->sah_bvh4, r.frame_mrays,
                        lb != lbvh_row.end() && lb->second->frame_mrays > 0 ? r.frame_mrays / lb->second->frame_mrays : 0.0,
                        ref->second->frame_mrays > 0 ? r.frame_mrays / ref->second->frame_mrays : 0.0, r.primary_mrays);
        }
    }
    if (!json_path.empty()) write_json(json, json_path);
    return 0;
}

}  // namespace bvhforge::cli

namespace bvhforge::cli {

// bvhforge overlaps: the self-overlap pairs of a mesh's triangle boxes (pairs sharing a vertex
// dropped, as a self-intersection prefilter would) or of random boxes, with counts and timings.
int run_overlaps(Args& args) {
    const std::string shared = shared_dir_from(args);
    const LoadOptions load = load_options_from(args);
    const std::string device = args.option_or("--device", "auto");
    const BuildOptions build_opts = build_options_from(args, args.option_or("--builder", "hploc"));
    const std::string out_path = output_option(args, "--out");
    const std::string json_path = output_option(args, "--json");
    const uint32_t repeats = static_cast<uint32_t>(args.uint_option("--repeat", 1, 10000).value_or(1));
    OverlapOptions options;
    if (const auto m = args.option("--margin")) {
        char* end = nullptr;
        options.margin = std::strtof(m->c_str(), &end);
        if (end == m->c_str() || *end) throw UsageError("--margin must be a number, got '" + *m + "'");
    }
    options.max_pairs = args.uint_option("--max-pairs", 0, UINT64_MAX).value_or(options.max_pairs);
    const bool keep_adjacent = args.flag("--keep-adjacent");
    const std::vector<std::string> pos = args.positionals();
    if (pos.size() != 1) throw UsageError("overlaps takes one SCENE (a mesh, a workload name, procedural:..., or boxes:N)");
    const std::string spec = pos[0];
    check_overlap_options(options);
    check_device_name(device);
    if (!out_path.empty()) check_output_file(out_path, "--out");
    if (!json_path.empty()) check_output_file(json_path, "--json");

    Accel accel = make_accel(device);
    std::string what;
    uint64_t primitives = 0;
    if (is_random_boxes_spec(spec)) {
        const std::vector<Aabb> boxes = make_random_boxes(parse_random_boxes_spec(spec));
        accel.build_boxes(field_view(&boxes.data()->lo.x, boxes.size(), 6, sizeof(Aabb)), build_opts);
        primitives = boxes.size();
        what = "boxes";
    } else {
        const Mesh mesh = load_scene_arg(spec, shared, load).scene.mesh;
        accel.build(mesh, build_opts);
        primitives = mesh.triangles.size();
        options.skip_shared_vertex = !keep_adjacent;
        what = "triangle boxes";
    }
    const std::string hardware = device_description(accel.device());
    std::printf("bvhforge %s (%s), %s, device %s: %s\n", BVHF_VERSION, BVHF_GIT_COMMIT, today().c_str(),
                device_kind(accel), hardware.c_str());
    std::printf("%s: %llu %s, builder %s, margin %g%s\n", spec.c_str(), (unsigned long long)primitives, what.c_str(),
                builder_name(build_opts.builder), options.margin,
                options.skip_shared_vertex ? ", pairs sharing a vertex dropped" : "");

    // One warm-up when timing repeatedly; medians of the build, the query and their sum.
    std::vector<double> build_ms, query_ms, total_ms;
    std::map<std::string, std::vector<double>> phase_ms;
    std::vector<std::string> phase_order;
    OverlapResult result;
    for (uint32_t k = 0; k < repeats + (repeats > 1 ? 1 : 0); ++k) {
        accel.rebuild(build_opts);
        const std::vector<Phase> bp = accel.last_phases();
        result = accel.self_overlaps(options);
        if (repeats > 1 && k == 0) continue;
        double b = 0, q = 0;
        for (const Phase& p : bp) b += p.ms;
        for (const Phase& p : result.phases) {
            q += p.ms;
            if (phase_ms.find(p.name) == phase_ms.end()) phase_order.push_back(p.name);
            phase_ms[p.name].push_back(p.ms);
        }
        build_ms.push_back(b);
        query_ms.push_back(q);
        total_ms.push_back(b + q);
    }
    const double total = median(total_ms);
    if (result.complete) std::printf("pairs %llu\n", (unsigned long long)result.total);
    else std::printf("pairs more than %llu (at least %llu found)\n", (unsigned long long)options.max_pairs, (unsigned long long)result.total);
    std::printf("build %.3f ms, query %.3f ms (", median(build_ms), median(query_ms));
    for (size_t k = 0; k < phase_order.size(); ++k) {
        std::printf("%s%s %.3f", k ? ", " : "", phase_order[k].c_str(), median(phase_ms[phase_order[k]]));
    }
    std::printf("), total %.3f ms, %.1f M pairs/s, %.1f M boxes/s  (median of %u)\n", total,
                result.total / total / 1e3, primitives / total / 1e3, repeats);

    if (!json_path.empty()) {
        JsonWriter json;
        json.begin_object();
        json.value("tool", "bvhforge overlaps").value("version", BVHF_VERSION).value("commit", BVHF_GIT_COMMIT);
        json.value("date", today()).value("device", device_kind(accel)).value("hardware", hardware);
        json.value("scene", spec).value("primitives", primitives);
        json.value("builder", builder_name(build_opts.builder)).value("margin", double(options.margin));
        json.value("skip_shared_vertex", options.skip_shared_vertex).value("repeats", uint64_t(repeats));
        json.value("pairs", result.total).value("complete", result.complete);
        json.value("build_ms_median", median(build_ms)).value("query_ms_median", median(query_ms));
        json.value("total_ms_median", total).value("mpairs_per_s", result.total / total / 1e3);
        json.begin_object("query_phases_ms_median");
        for (const std::string& name : phase_order) json.value(name.c_str(), median(phase_ms[name]));
        json.end_object();
        json.end_object();
        write_json(json, json_path);
    }
    if (!result.complete) {
        std::fprintf(stderr, "bvhforge: more pairs than --max-pairs %llu (at least %llu found; the query stopped there); "
                     "no pairs written\n", (unsigned long long)options.max_pairs, (unsigned long long)result.total);
        return 4;
    }
    if (!out_path.empty()) {
        write_pairs_npy(result, out_path);
        std::printf("wrote %s (%llu pairs, uint32 (a, b), a < b, sorted)\n", out_path.c_str(), (unsigned long long)result.pairs.size());
    }
    return 0;
}

}  // namespace bvhforge::cli
