// What making one AO ray costs on the CPU, apart from tracing it: core's own ambient_occlusion
// (the LCG, ao_direction's trigonometry, make_ray_data's watertight setup and divisions) over
// random AO frames, with a query that only hands each ray to the compiler as used (every field kept)
// and traces nothing. One thread; median and best of the repetitions. In a frame this cost comes
// on top of the traversal (issue 15: a quarter of an AO ray's time on the bunny).
//   ao_ray_cost [--pixels N (200000)] [--repeat R (11)] [--json FILE]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "bvhf_git_version.h"
#include "bvhforge/device.h"
#include "bvhforge/error.h"
#include "bvhforge/tools/output_files.h"
#include "core/ao.h"
#include "core/ray.h"
#include "report/json.h"

using namespace bvhforge;

int main(int argc, char** argv) {
    try {
        uint64_t pixels = 200'000, repeat = 11;
        std::string json_path;
        for (int i = 1; i < argc; ++i) {
            const std::string k = argv[i];
            auto next = [&]() -> std::string {
                if (i + 1 >= argc) throw Error("ao_ray_cost: " + k + " needs a value");
                return argv[++i];
            };
            if (k == "--pixels") pixels = std::stoull(next());
            else if (k == "--repeat") repeat = std::stoull(next());
            else if (k == "--json") json_path = next();
            else throw Error("ao_ray_cost: unknown argument " + k + " (--pixels N --repeat R --json FILE)");
        }
        if (pixels == 0 || repeat == 0) throw Error("ao_ray_cost: --pixels and --repeat must be positive");

        // Hit points on random triangles seen from a camera at (0, 0, 5): random normals, so the
        // watertight axes and the AO angles are as random as a frame's.
        std::mt19937 rng(1);
        std::uniform_real_distribution<float> u(-1.0f, 1.0f);
        std::vector<core::AoFrame> frames(pixels);
        std::vector<Hit> hits(pixels);
        for (uint64_t p = 0; p < pixels; ++p) {
            const Vec3 a{u(rng), u(rng), u(rng)}, b{u(rng), u(rng), u(rng)}, c{u(rng), u(rng), u(rng)};
            const float t = 4.0f + u(rng);
            frames[p] = core::ao_frame(Vec3{0, 0, 5}, core::normalize(Vec3{u(rng), u(rng), -1.0f}), t, a, b, c);
            hits[p] = Hit{t, 0.0f, 0.0f, static_cast<uint32_t>(p)};
        }
        const core::AoParams ao;
        std::vector<double> ns_per_ray;
        uint64_t kept = 0;
        for (uint64_t r = 0; r < repeat + 1; ++r) {  // the first round warms up
            const auto t0 = std::chrono::steady_clock::now();
            for (uint64_t p = 0; p < pixels; ++p) {
                const float visible = core::ambient_occlusion(
                    static_cast<uint32_t>(p), frames[p], hits[p], ao, [&](Vec3 o, Vec3 d, uint32_t) {
                        core::RayData ray = core::make_ray_data(o, d, core::kAoTmin, ao.radius);
                        asm volatile("" : : "m"(ray));  // every field made, none traced
                        return ray.woop.sz > 0.0f;
                    });
                kept += visible > 0.5f;
            }
            const auto t1 = std::chrono::steady_clock::now();
            if (r > 0) ns_per_ray.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / (pixels * ao.samples));
        }
        std::sort(ns_per_ray.begin(), ns_per_ray.end());
        const double median = ns_per_ray[ns_per_ray.size() / 2], best = ns_per_ray.front();
        const std::string hardware = device_description(Device{});
        std::printf("ao_ray_cost on %s, commit %s: %llu pixels x %u AO rays, %llu repetitions (one thread)\n",
                    hardware.c_str(), BVHF_GIT_COMMIT, (unsigned long long)pixels, ao.samples,
                    (unsigned long long)repeat);
        std::printf("%-22s %10s %10s\n", "", "median ns", "best ns");
        std::printf("%-22s %10.2f %10.2f\n", "making one AO ray", median, best);
        if (!json_path.empty()) {
            JsonWriter json;
            json.begin_object();
            json.value("program", "ao_ray_cost").value("hardware", hardware).value("commit", BVHF_GIT_COMMIT);
            json.value("pixels", pixels).value("repeat", repeat).value("samples", uint64_t(ao.samples));
            json.value("ns_per_ao_ray_median", median).value("ns_per_ao_ray_best", best);
            json.value("checksum", kept);
            json.end_object();
            write_file_atomically(json_path, json.str() + "\n");
            std::printf("wrote %s\n", json_path.c_str());
        }
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "ao_ray_cost: %s\n", e.what());
        return 1;
    }
}
