// The watertightness proof: closed meshes (tetrahedron, cube, icospheres, a perturbed sphere, a
// torus, the closed meshes of the shared folder) and a jittered planar grid with an analytic mask,
// at scales 1e-3 .. 1e6 and offsets up to 1e6, hit by rays aimed exactly at vertices, edge
// midpoints, random edge points and along directions with zero or equal components, from inside
// and outside (tests/support/closed_meshes.h says what each ray must give). Every case counts the
// misses of both triangle tests; the watertight test (Woop, Benthin, Wald 2013) must have none,
// Moller-Trumbore's are reported only. Prints a table naming the hardware, writes JSON, and exits
// 1 when the watertight test missed or misplaced any ray.
//   watertight_proof [--device cpu|cuda[:N]] [--rays N (1e8)] [--json FILE] [--shared DIR] [--seed S]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "bvhf_git_version.h"
#include "bvhforge/accel.h"
#include "bvhforge/tools/output_files.h"
#include "bvhforge/error.h"
#include "report/json.h"
#include "support/closed_meshes.h"

using namespace bvhforge;
using namespace bvhf_test;

namespace {

struct Args {
    std::string device = "cpu";
    uint64_t rays = 100'000'000;
    std::string json;
    std::string shared = BVHF_SOURCE_DIR "/../shared";
    uint64_t seed = 1;
};

Args parse(int argc, char** argv) {
    Args a;
    if (const char* env = std::getenv("BVHF_SHARED_DIR"); env && *env) a.shared = env;
    for (int i = 1; i < argc; ++i) {
        const std::string k = argv[i];
        const auto next = [&]() -> std::string {
            if (i + 1 >= argc) throw Error(k + " needs a value");
            return argv[++i];
        };
        if (k == "--device") a.device = next();
        else if (k == "--rays") a.rays = uint64_t(std::stod(next()));
        else if (k == "--json") a.json = next();
        else if (k == "--shared") a.shared = next();
        else if (k == "--seed") a.seed = std::stoull(next());
        else if (k == "--help" || k == "-h") {
            std::printf("watertight_proof [--device cpu|cuda[:N]] [--rays N (1e8)] [--json FILE] [--shared DIR] [--seed S]\n");
            std::exit(0);
        } else {
            throw Error("unknown option " + k + " (--help lists them)");
        }
    }
    if (a.rays == 0) throw Error("--rays must be at least 1");
    return a;
}

}  // namespace

int main(int argc, char** argv) {
    try {
        const Args args = parse(argc, argv);
        const Device device = parse_device(args.device);
        const std::string hardware = device_description(device);

        std::vector<TestMesh> meshes = synthetic_meshes(3);
        std::vector<std::string> skipped;
        for (TestMesh& m : shared_closed_meshes(args.shared, &skipped)) meshes.push_back(std::move(m));
        for (const std::string& s : skipped) std::printf("skipped: %s\n", s.c_str());
        const std::vector<Placement> where = placements();

        uint64_t rows = 0;
        for (const TestMesh& m : meshes) rows += where.size() * aims_for(m.kind).size() * 2;
        const uint64_t per_row = (args.rays + rows - 1) / rows;
        constexpr uint64_t kChunk = 1 << 20;  // rays per batch: bounds the host arrays

        std::printf("watertight_proof on %s (%s): %zu meshes x %zu placements, %llu cases, %llu rays each\n",
                    to_string(device).c_str(), hardware.c_str(), meshes.size(), where.size(),
                    (unsigned long long)rows, (unsigned long long)per_row);
        std::printf("%-20s %-16s %-9s %-7s %10s %8s %8s %8s %10s %8s %9s\n", "mesh", "scale @ offset", "aim", "side", "rays",
                    "excluded", "wt miss", "wt bad-t", "mt miss", "mt bad-t", "wt MRay/s");

        JsonWriter json;
        json.begin_object();
        json.value("program", "watertight_proof");
        json.value("device", to_string(device));
        json.value("hardware", hardware).value("commit", BVHF_GIT_COMMIT);
        json.value("rays_requested", args.rays);
        json.value("seed", args.seed);
        json.begin_array("skipped");
        for (const std::string& s : skipped) json.value(nullptr, s);
        json.end_array();
        json.begin_array("cases");

        Accel accel(device);
        uint64_t total_rays = 0, excluded = 0, wt_misses = 0, wt_wrong = 0, mt_misses = 0, mt_wrong = 0;
        double wt_seconds = 0;
        std::vector<std::string> failures;
        const auto start = std::chrono::steady_clock::now();
        uint64_t case_index = 0;
        for (const TestMesh& mesh : meshes) {
            for (const Placement& placement : where) {
                accel.build(place(mesh, placement));
                std::vector<CaseSpec> specs;
                for (Aim aim : aims_for(mesh.kind)) {
                    for (Side side : {Side::inside, Side::outside}) specs.push_back({aim, side, 0, 0});
                }
                std::vector<RowResult> group(specs.size());
                for (uint64_t done = 0; done < per_row; done += kChunk) {
                    for (size_t c = 0; c < specs.size(); ++c) {
                        specs[c].rays = std::min(kChunk, per_row - done);
                        specs[c].seed = args.seed * 0x9E3779B97F4A7C15ull + ((case_index + c) << 20) + done / kChunk;
                    }
                    std::vector<RowResult> part = run_cases(accel, mesh, placement, specs);
                    for (size_t c = 0; c < specs.size(); ++c) {
                        RowResult& row = group[c];
                        if (done == 0) {
                            row = std::move(part[c]);
                            continue;
                        }
                        row.rays += part[c].rays;
                        row.excluded += part[c].excluded;
                        row.watertight.misses += part[c].watertight.misses;
                        row.watertight.wrong += part[c].watertight.wrong;
                        row.moller_trumbore.misses += part[c].moller_trumbore.misses;
                        row.moller_trumbore.wrong += part[c].moller_trumbore.wrong;
                        row.watertight_seconds += part[c].watertight_seconds;
                        for (FailedRay& f : part[c].failures) row.failures.push_back(std::move(f));
                    }
                }
                case_index += specs.size();
                for (const RowResult& row : group) {
                    {
                        const Aim aim = row.aim;
                        const Side side = row.side;
                        const double rate = row.rays / std::max(row.watertight_seconds, 1e-9) / 1e6;
                        std::printf("%-20s %-16s %-9s %-7s %10llu %8llu %8llu %8llu %10llu %8llu %9.1f\n", row.mesh.c_str(),
                                    row.placement.c_str(), aim_name(aim), side_name(side, mesh.kind),
                                    (unsigned long long)row.rays, (unsigned long long)row.excluded,
                                    (unsigned long long)row.watertight.misses, (unsigned long long)row.watertight.wrong,
                                    (unsigned long long)row.moller_trumbore.misses, (unsigned long long)row.moller_trumbore.wrong,
                                    rate);
                        total_rays += row.rays;
                        excluded += row.excluded;
                        wt_misses += row.watertight.misses;
                        wt_wrong += row.watertight.wrong;
                        mt_misses += row.moller_trumbore.misses;
                        mt_wrong += row.moller_trumbore.wrong;
                        wt_seconds += row.watertight_seconds;
                        for (const FailedRay& f : row.failures) {
                            if (failures.size() < 64) {
                                failures.push_back(row.mesh + " " + row.placement + " " + aim_name(aim) + " " +
                                                   side_name(side, mesh.kind) + ": " + f.text);
                            }
                        }
                        json.begin_object();
                        json.value("mesh", row.mesh);
                        json.value("triangles", uint64_t(mesh.mesh.triangles.size()));
                        json.value("scale", placement.scale);
                        json.begin_array("offset");
                        for (double o : placement.offset) json.value(nullptr, o);
                        json.end_array();
                        json.value("aim", aim_name(aim));
                        json.value("side", side_name(side, mesh.kind));
                        json.value("rays", row.rays);
                        json.value("excluded", row.excluded);
                        json.value("watertight_misses", row.watertight.misses);
                        json.value("watertight_bad_t", row.watertight.wrong);
                        json.value("moller_trumbore_misses", row.moller_trumbore.misses);
                        json.value("moller_trumbore_bad_t", row.moller_trumbore.wrong);
                        json.value("watertight_rays_per_s", row.rays / std::max(row.watertight_seconds, 1e-9));
                        json.end_object();
                    }
                }
            }
        }
        json.end_array();
        const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
        json.begin_object("total");
        json.value("rays", total_rays);
        json.value("excluded", excluded);
        json.value("watertight_misses", wt_misses);
        json.value("watertight_bad_t", wt_wrong);
        json.value("moller_trumbore_misses", mt_misses);
        json.value("moller_trumbore_bad_t", mt_wrong);
        json.value("watertight_rays_per_s", total_rays / std::max(wt_seconds, 1e-9));
        json.value("wall_seconds", seconds);
        json.end_object();
        json.begin_array("watertight_failures");
        for (const std::string& f : failures) json.value(nullptr, f);
        json.end_array();
        json.end_object();

        std::printf("\nTOTAL on %s: %llu rays in %.1f s, %llu excluded (their exact segment does not cross the surface); watertight: %llu misses, %llu bad t; moller-trumbore: %llu misses, "
                    "%llu bad t; watertight closest hit %.1f MRays/s (host arrays)\n",
                    hardware.c_str(), (unsigned long long)total_rays, seconds, (unsigned long long)excluded, (unsigned long long)wt_misses,
                    (unsigned long long)wt_wrong, (unsigned long long)mt_misses, (unsigned long long)mt_wrong,
                    total_rays / std::max(wt_seconds, 1e-9) / 1e6);
        for (const std::string& f : failures) std::printf("watertight failure: %s\n", f.c_str());
        if (!args.json.empty()) {
            write_file_atomically(args.json, json.str() + "\n");
            std::printf("wrote %s\n", args.json.c_str());
        }
        return wt_misses + wt_wrong == 0 ? 0 : 1;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "watertight_proof: %s\n", e.what());
        return 2;
    }
}
