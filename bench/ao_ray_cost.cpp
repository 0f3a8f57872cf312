// What making one AO ray costs on the CPU, apart from tracing it: core's own ambient_occlusion
// (the LCG, ao_direction's trigonometry, make_ray_data's watertight setup and divisions) over
// random AO frames, with a query that only hands each ray to the compiler as used (every field kept)
// and traces nothing, its rays made by core (scalar) and by the simd8 maker the CPU frame uses.
// One thread; median and best of the repetitions. In a frame this cost comes on top of the
// traversal (issue 15: scalar, a quarter of an AO ray's time on the bunny).
//   ao_ray_cost [--pixels N (200000)] [--repeat R (11)] [--json FILE]
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "bvhf_git_version.h"
#include "bvhforge/device.h"
#include "bvhforge/error.h"
#include "bvhforge/tools/output_files.h"
#include "core/ao.h"
#include "core/ray.h"
#include "cpu/simd8.h"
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
        uint64_t kept = 0;
        // Median and best ns per AO ray of `repeat` rounds (after one to warm up) with one maker.
        const auto time_maker = [&](const auto& make_rays) {
            std::vector<double> ns;
            for (uint64_t r = 0; r < repeat + 1; ++r) {
                const auto t0 = std::chrono::steady_clock::now();
                for (uint64_t p = 0; p < pixels; ++p) {
                    const float visible = core::ambient_occlusion(
                        static_cast<uint32_t>(p), frames[p], hits[p], ao,
                        [&](const core::RayData& ray, uint32_t) {
                            asm volatile("" : : "m"(ray));  // every field made, none traced
                            return ray.woop.sz > 0.0f;
                        },
                        make_rays);
                    kept += visible > 0.5f;
                }
                const auto t1 = std::chrono::steady_clock::now();
                if (r > 0) ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / (pixels * ao.samples));
            }
            std::sort(ns.begin(), ns.end());
            return std::pair<double, double>{ns[ns.size() / 2], ns.front()};
        };
        const auto scalar = time_maker(core::MakeAoRays{});
        const auto simd = time_maker(cpu::Simd8MakeAoRays{});
        const std::string hardware = device_description(Device{});
        std::printf("ao_ray_cost on %s, commit %s: %llu pixels x %u AO rays, %llu repetitions (one thread)\n",
                    hardware.c_str(), BVHF_GIT_COMMIT, (unsigned long long)pixels, ao.samples,
                    (unsigned long long)repeat);
        std::printf("%-34s %10s %10s\n", "making one AO ray", "median ns", "best ns");
        std::printf("%-34s %10.2f %10.2f\n", "core (scalar)", scalar.first, scalar.second);
        const std::string simd_name = std::string("simd8 (") + cpu::simd8_target() + ")";
        std::printf("%-34s %10.2f %10.2f\n", simd_name.c_str(), simd.first, simd.second);
        if (!json_path.empty()) {
            JsonWriter json;
            json.begin_object();
            json.value("program", "ao_ray_cost").value("hardware", hardware).value("commit", BVHF_GIT_COMMIT);
            json.value("pixels", pixels).value("repeat", repeat).value("samples", uint64_t(ao.samples));
            json.value("simd8_target", cpu::simd8_target());
            json.value("scalar_ns_per_ao_ray_median", scalar.first).value("scalar_ns_per_ao_ray_best", scalar.second);
            json.value("simd8_ns_per_ao_ray_median", simd.first).value("simd8_ns_per_ao_ray_best", simd.second);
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
