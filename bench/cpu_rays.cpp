// The CPU's ray queries on the standard workload's scenes and cameras, apart from Python: the
// camera's primary rays through Accel::closest_hit, the course's AO rays from their hits (8 per
// hit pixel, bvhforge::ao_rays) through Accel::any_hit, and the frame (Accel::render, both at
// once), in MRays/s: the median and the best of the repetitions after a warm-up. The same rays
// as bench/peers/embree_frame.py. With several builders, their trees are timed in turns within
// each repetition (A B C A B C ...) and each row gives the median ratio of its time to the first
// builder's in the same repetition: on a machine whose speed drifts, a fairer comparison than
// two runs. For comparing two builds of the library, run the two binaries in turns.
// Threads: OMP_NUM_THREADS.
//   cpu_rays [--shared DIR] [--scenes bunny,dragon] [--repeat 7] [--builder hploc,sah,...]
//            [--layout auto|simd8|bvh2] [--only primary,ao,frame] [--json FILE]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <functional>
#include <string>
#include <vector>

#include "bvhf_git_version.h"
#include "bvhforge/accel.h"
#include "bvhforge/device.h"
#include "bvhforge/error.h"
#include "bvhforge/render.h"
#include "bvhforge/tools/camera_io.h"
#include "bvhforge/tools/output_files.h"
#include "bvhforge/tools/scene.h"
#include "cli/args.h"
#include "report/json.h"

using namespace bvhforge;

namespace {

struct Args {
    std::string shared = BVHF_SOURCE_DIR "/../shared";
    std::vector<std::string> scenes{"sponza", "bunny", "sanfrancisco", "dragon"};
    int repeat = 7;
    std::vector<std::string> builders{"hploc"};
    TraceLayout layout = TraceLayout::automatic;
    std::string only = "primary,ao,frame";
    std::string json;
};

Args parse(int argc, char** argv) {
    Args a;
    for (int i = 1; i < argc; ++i) {
        const std::string k = argv[i];
        auto next = [&]() -> std::string {
            if (i + 1 >= argc) throw Error("cpu_rays: " + k + " needs a value");
            return argv[++i];
        };
        if (k == "--shared") a.shared = next();
        else if (k == "--scenes") a.scenes = cli::split_list(next());
        else if (k == "--repeat") a.repeat = std::stoi(next());
        else if (k == "--only") a.only = next();
        else if (k == "--json") a.json = next();
        else if (k == "--builder") a.builders = cli::split_list(next());
        else if (k == "--layout") a.layout = parse_trace_layout(next());
        else {
            throw Error("cpu_rays: unknown argument " + k +
                        " (--shared DIR --scenes A,B --repeat N --builder A,B --layout L --only primary,ao,frame --json FILE)");
        }
    }
    if (a.repeat < 1) throw Error("cpu_rays: --repeat must be positive");
    if (a.builders.empty()) throw Error("cpu_rays: --builder needs at least one builder");
    for (const std::string& b : a.builders) parse_builder(b);
    return a;
}

double ms_of(const std::function<void()>& fn) {
    const auto t0 = std::chrono::steady_clock::now();
    fn();
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

/// One quantity timed over every tree: for each, the median and best ms of `repeat` calls after
/// a warm-up, the calls taken in turns, and the median of its ratio to tree 0's in each turn.
struct Timing {
    std::vector<double> median_ms, best_ms, ratio;
};
Timing time_in_turns(int repeat, const std::vector<std::function<void()>>& fns) {
    for (const auto& fn : fns) fn();
    std::vector<std::vector<double>> ms(fns.size());
    for (int r = 0; r < repeat; ++r)
        for (size_t k = 0; k < fns.size(); ++k) ms[k].push_back(ms_of(fns[k]));
    Timing t;
    for (size_t k = 0; k < fns.size(); ++k) {
        std::vector<double> ratio;
        for (int r = 0; r < repeat; ++r) ratio.push_back(ms[0][r] / ms[k][r]);
        t.median_ms.push_back(median(ms[k]));
        t.best_ms.push_back(*std::min_element(ms[k].begin(), ms[k].end()));
        t.ratio.push_back(median(ratio));
    }
    return t;
}

/// What a row reports of one quantity: MRays/s at the median and the best time, and the speed
/// relative to the first builder's.
struct Rate {
    double median = 0, best = 0, relative = 0;
};

struct Row {
    std::string scene, builder, layout;
    uint64_t triangles = 0, pixels = 0, ao_rays = 0;
    double build_ms = 0;
    Rate primary, ao, frame;
};

void json_rate(JsonWriter& json, const std::string& name, const Rate& r) {
    json.value((name + "_mrays").c_str(), r.median).value((name + "_mrays_best").c_str(), r.best);
    json.value((name + "_relative").c_str(), r.relative);
}

}  // namespace

int main(int argc, char** argv) {
    try {
        const Args args = parse(argc, argv);
        const std::vector<std::string> only = cli::split_list(args.only);
        const auto wants = [&](const char* what) { return std::find(only.begin(), only.end(), what) != only.end(); };
        const std::string hardware = device_description(Device::cpu());
        std::vector<Row> rows;
        for (const std::string& name : args.scenes) {
            const WorkloadScene* ws = find_workload_scene(name);
            if (!ws) throw Error("cpu_rays: " + name + " is not a scene of the standard workload");
            if (ws->camera.empty()) throw Error("cpu_rays: " + name + " has no camera in the standard workload");
            const Scene scene = load_workload_scene(*ws, args.shared);
            const Camera camera = load_meshlab_camera(args.shared + "/" + ws->camera);
            const std::vector<Ray> primary = primary_rays(camera);
            std::vector<Accel> accels;
            std::vector<Row> scene_rows;
            for (const std::string& b : args.builders) {
                BuildOptions build;
                build.builder = parse_builder(b);
                build.layout = args.layout;
                Accel& accel = accels.emplace_back(Device::cpu());
                Row row;
                row.scene = name;
                row.builder = b;
                row.triangles = scene.mesh.triangles.size();
                row.pixels = uint64_t(camera.width) * camera.height;
                row.build_ms = ms_of([&] { accel.build(scene.mesh, build); });
                row.layout = trace_layout_name(accel.trace_layout());
                scene_rows.push_back(row);
            }
            // Every tree answers the same: the AO rays come from the first one's frame.
            const std::vector<Ray> ao = ao_rays(camera, accels[0].render(camera), scene.mesh, 8);
            const auto rates = [&](uint64_t rays, const auto& call, Rate Row::*field) {
                std::vector<std::function<void()>> fns;
                for (Accel& accel : accels) fns.push_back([&accel, &call] { call(accel); });
                const Timing t = time_in_turns(args.repeat, fns);
                for (size_t k = 0; k < accels.size(); ++k)
                    scene_rows[k].*field = Rate{rays / t.median_ms[k] / 1e3, rays / t.best_ms[k] / 1e3, t.ratio[k]};
            };
            if (wants("primary")) rates(primary.size(), [&](Accel& a) { a.closest_hit(primary); }, &Row::primary);
            if (wants("ao")) rates(ao.size(), [&](Accel& a) { a.any_hit(ao); }, &Row::ao);
            if (wants("frame")) rates(scene_rows[0].pixels * 8, [&](Accel& a) { a.render(camera); }, &Row::frame);
            for (Row& r : scene_rows) {
                r.ao_rays = ao.size();
                rows.push_back(r);
            }
        }

        std::printf("cpu_rays on %s, commit %s, %d repetitions in turns; MRays/s at the median (best), x: to the "
                    "first builder\n",
                    hardware.c_str(), BVHF_GIT_COMMIT, args.repeat);
        std::printf("%-13s %-6s %-6s %9s %8s  %-22s %-22s %-22s\n", "scene", "build", "layout", "triangles",
                    "build ms", "primary", "AO (batch)", "frame");
        const auto cell = [](const Rate& r) {
            char buf[64];
            std::snprintf(buf, sizeof buf, "%6.2f (%6.2f) x%.3f", r.median, r.best, r.relative);
            return std::string(buf);
        };
        for (const Row& r : rows)
            std::printf("%-13s %-6s %-6s %9llu %8.1f  %-22s %-22s %-22s\n", r.scene.c_str(), r.builder.c_str(),
                        r.layout.c_str(), (unsigned long long)r.triangles, r.build_ms, cell(r.primary).c_str(),
                        cell(r.ao).c_str(), cell(r.frame).c_str());
        if (!args.json.empty()) {
            JsonWriter json;
            json.begin_object();
            json.value("program", "cpu_rays").value("hardware", hardware).value("commit", BVHF_GIT_COMMIT);
            json.value("repeat", uint64_t(args.repeat));
            json.begin_array("rows");
            for (const Row& r : rows) {
                json.begin_object();
                json.value("scene", r.scene).value("builder", r.builder).value("layout", r.layout);
                json.value("triangles", r.triangles).value("pixels", r.pixels).value("ao_rays", r.ao_rays);
                json.value("build_ms", r.build_ms);
                json_rate(json, "primary", r.primary);
                json_rate(json, "ao", r.ao);
                json_rate(json, "frame", r.frame);
                json.end_object();
            }
            json.end_array();
            json.end_object();
            write_file_atomically(args.json, json.str() + "\n");
            std::printf("wrote %s\n", args.json.c_str());
        }
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "cpu_rays: %s\n", e.what());
        return 1;
    }
}
