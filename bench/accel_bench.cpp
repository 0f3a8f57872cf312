// The C++ side of the library-API benchmarks, on one GPU, with every array in device memory as a
// caller's own would be (a torch tensor, a cudaMalloc'd buffer):
//   refit   build vs refit of the same tree to moved vertices, the SAH cost after the refit, and a
//           frame traced after the refit vs after a rebuild (refit-then-trace vs rebuild-then-trace)
//   rays    closest-hit batches of 1K, 1M and 16M rays (the standard camera's primary rays, tiled):
//           GPU time (CUDA events, median) and the host time of one call, the reference for the
//           Python-call overhead (bench/python_overhead.py runs the same rays from PyTorch)
//   points  closest-point queries (unsigned, signed by pseudo-normals and by ray parity) for 1M and 16M points, half
//           uniform in the scene's box grown by 10% and half near its surface, on the bunny, the
//           dragon and dragon9 (issue 13's benchmark): GPU time and M queries/s
//   instances  1K and 100K instances of the dragon on a grid (InstanceAccel): build and
//           set_transforms wall time (host transforms in, top level rebuilt, synchronised) and
//           1920x1080 primary rays through them (GPU time, MRays/s)
// Prints tables and writes JSON.
//   accel_bench [--shared DIR] [--scenes dragon9,procedural-10M] [--repeat 10] [--json FILE] [--quick]
//               [--rays-only] [--points-only] [--instances-only]
#include <cuda_runtime.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "bvhforge/accel.h"
#include "bvhforge/camera.h"
#include "bvhforge/error.h"
#include "bvhforge/instances.h"
#include "bvhforge/tools/camera_io.h"
#include "bvhforge/tools/mesh_io.h"
#include "bvhforge/tools/output_files.h"
#include "bvhforge/tools/scene.h"

using namespace bvhforge;

namespace {

void check(cudaError_t e, const char* what) {
    if (e != cudaSuccess) throw Error(std::string(what) + ": " + cudaGetErrorString(e));
}

/// A device copy of a host vector, freed with the object.
template <class T>
struct DeviceArray {
    T* ptr = nullptr;
    size_t n = 0;
    explicit DeviceArray(const std::vector<T>& host) : n(host.size()) {
        check(cudaMalloc(&ptr, std::max<size_t>(n, 1) * sizeof(T)), "cudaMalloc");
        check(cudaMemcpy(ptr, host.data(), n * sizeof(T), cudaMemcpyHostToDevice), "cudaMemcpy");
    }
    explicit DeviceArray(size_t count) : n(count) { check(cudaMalloc(&ptr, std::max<size_t>(n, 1) * sizeof(T)), "cudaMalloc"); }
    ~DeviceArray() { cudaFree(ptr); }
    DeviceArray(const DeviceArray&) = delete;
    DeviceArray& operator=(const DeviceArray&) = delete;
};

double median(std::vector<double> v) {
    std::sort(v.begin(), v.end());
    return v.empty() ? 0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}

double host_ms_since(std::chrono::steady_clock::time_point start) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

struct Args {
    std::string shared = BVHF_SOURCE_DIR "/../shared";
    std::vector<std::string> scenes{"dragon9", "procedural-10M"};
    int repeat = 10;
    std::string json;
    bool quick = false;  // small scenes, few repeats: for the sanitizers
    bool rays_only = false;
    bool points_only = false;
    bool instances_only = false;
};

Args parse(int argc, char** argv) {
    Args a;
    for (int i = 1; i < argc; ++i) {
        const std::string k = argv[i];
        const auto next = [&]() -> std::string {
            if (i + 1 >= argc) throw Error(k + " needs a value");
            return argv[++i];
        };
        if (k == "--shared") a.shared = next();
        else if (k == "--repeat") a.repeat = std::stoi(next());
        else if (k == "--json") a.json = next();
        else if (k == "--quick") a.quick = true;
        else if (k == "--rays-only") a.rays_only = true;
        else if (k == "--points-only") a.points_only = true;
        else if (k == "--instances-only") a.instances_only = true;
        else if (k == "--scenes") {
            a.scenes.clear();
            std::string s = next();
            for (size_t p = 0; p <= s.size();) {
                const size_t c = s.find(',', p);
                a.scenes.push_back(s.substr(p, c == std::string::npos ? std::string::npos : c - p));
                if (c == std::string::npos) break;
                p = c + 1;
            }
        } else throw Error("unknown argument " + k);
    }
    if (a.quick) {
        a.scenes = {"gnome"};
        a.repeat = 2;
    }
    return a;
}

/// The scene's vertices moved as a deforming mesh would move: a smooth wave across its extent.
std::vector<Vec3> moved(const Mesh& mesh, float amount) {
    Aabb b{mesh.vertices[0], mesh.vertices[0]};
    for (const Vec3& v : mesh.vertices) {
        b.lo = {std::min(b.lo.x, v.x), std::min(b.lo.y, v.y), std::min(b.lo.z, v.z)};
        b.hi = {std::max(b.hi.x, v.x), std::max(b.hi.y, v.y), std::max(b.hi.z, v.z)};
    }
    const float ext = std::max({b.hi.x - b.lo.x, b.hi.y - b.lo.y, b.hi.z - b.lo.z});
    std::vector<Vec3> out(mesh.vertices);
    for (Vec3& v : out) v.y += amount * ext * std::sin(6.2831853f * (v.x - b.lo.x) / ext);
    return out;
}

/// n query points for a mesh: even ones uniform in its box grown by 10%, odd ones on a random
/// triangle (uniform barycentrics) pushed off it by up to 1% of the box along its normal.
std::vector<Vec3> query_points(const Mesh& mesh, uint64_t n, uint32_t seed) {
    Aabb b{mesh.vertices[0], mesh.vertices[0]};
    for (const Vec3& v : mesh.vertices) {
        b.lo = {std::min(b.lo.x, v.x), std::min(b.lo.y, v.y), std::min(b.lo.z, v.z)};
        b.hi = {std::max(b.hi.x, v.x), std::max(b.hi.y, v.y), std::max(b.hi.z, v.z)};
    }
    const Vec3 e{b.hi.x - b.lo.x, b.hi.y - b.lo.y, b.hi.z - b.lo.z};
    const float ext = std::max({e.x, e.y, e.z});
    uint64_t s = seed * 0x9E3779B97F4A7C15ull + 1;
    const auto next = [&] {  // splitmix64, as a float in [0, 1)
        s += 0x9E3779B97F4A7C15ull;
        uint64_t z = s;
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
        return float((z ^ (z >> 31)) >> 40) / 16777216.0f;
    };
    std::vector<Vec3> out(n);
    for (uint64_t k = 0; k < n; ++k) {
        if (k % 2 == 0) {
            out[k] = {b.lo.x - 0.05f * e.x + 1.1f * e.x * next(), b.lo.y - 0.05f * e.y + 1.1f * e.y * next(),
                      b.lo.z - 0.05f * e.z + 1.1f * e.z * next()};
            continue;
        }
        const TriangleIndices t = mesh.triangles[uint64_t(next() * float(mesh.triangles.size())) % mesh.triangles.size()];
        const Vec3 a = mesh.vertices[t.v0], p = mesh.vertices[t.v1], q = mesh.vertices[t.v2];
        float u = next(), v = next();
        if (u + v > 1) u = 1 - u, v = 1 - v;
        const Vec3 e1{p.x - a.x, p.y - a.y, p.z - a.z}, e2{q.x - a.x, q.y - a.y, q.z - a.z};
        Vec3 nrm{e1.y * e2.z - e1.z * e2.y, e1.z * e2.x - e1.x * e2.z, e1.x * e2.y - e1.y * e2.x};
        const float len = std::sqrt(nrm.x * nrm.x + nrm.y * nrm.y + nrm.z * nrm.z);
        const float off = len > 0 ? (next() - 0.5f) * 0.02f * ext / len : 0.0f;
        out[k] = {a.x + u * e1.x + v * e2.x + off * nrm.x, a.y + u * e1.y + v * e2.y + off * nrm.y,
                  a.z + u * e1.z + v * e2.z + off * nrm.z};
    }
    return out;
}

std::string fmt(const char* f, double a) {
    char buf[64];
    std::snprintf(buf, sizeof buf, f, a);
    return buf;
}

}  // namespace

int main(int argc, char** argv) {
    try {
        const Args args = parse(argc, argv);
        Accel accel(Device::cuda(0));
        cudaStream_t stream = static_cast<cudaStream_t>(accel.stream());
        const std::string hardware = device_description(accel.device());
        std::printf("accel_bench on %s\n", hardware.c_str());
        std::string json = "{\n  \"hardware\": \"" + hardware + "\",\n  \"refit\": [";
        bool first_row = true;

        // ---- refit vs build --------------------------------------------------------------------
        std::printf("\n%-16s %-6s %9s %9s %9s %9s %9s %8s %8s %10s %10s\n", "scene", "build", "build ms", "bld call", "refit ms",
                    "rft call", "refit/bld", "SAH rft", "SAH reb", "frame rft", "frame reb");
        const bool only = args.rays_only || args.points_only || args.instances_only;
        for (const std::string& name : only ? std::vector<std::string>{} : args.scenes) {
            const WorkloadScene* ws = find_workload_scene(name);
            if (!ws) throw Error("no workload scene " + name);
            const Scene scene = load_workload_scene(*ws, args.shared);
            const Mesh& mesh = scene.mesh;
            Camera camera = ws->camera.empty() ? camera_framing(mesh_stats(mesh).bounds, 1920, 1080)
                                               : load_meshlab_camera(args.shared + "/" + ws->camera);
            const std::vector<Vec3> wave = moved(mesh, 0.02f);
            DeviceArray<Vec3> d_rest(mesh.vertices), d_wave(wave);
            DeviceArray<TriangleIndices> d_tris(mesh.triangles);
            const uint64_t nv = mesh.vertices.size(), nt = mesh.triangles.size();
            const GeometryView geometry{cuda_view(&d_rest.ptr->x, nv, 3), cuda_view(&d_tris.ptr->v0, nt, 3)};
            for (Builder builder : {Builder::lbvh, Builder::hploc}) {
                BuildOptions o;
                o.builder = builder;
                accel.build(geometry, o);
                // Build: its phases (CUDA events, as `bvhforge bench` reports them) and the whole call
                // (the vertices' conversion and check included); refit the same.
                std::vector<double> build_ms, build_call_ms, refit_ms, refit_kernel_ms;
                for (int k = 0; k < args.repeat + 1; ++k) {
                    const double ms = accel.time_ms([&] { accel.rebuild(cuda_view(&d_rest.ptr->x, nv, 3)); });
                    if (k) {
                        build_call_ms.push_back(ms);
                        build_ms.push_back(total_ms(accel.last_phases()));
                    }
                }
                const double frame_built = accel.time_ms([&] { accel.render(camera, {}, {}); });
                for (int k = 0; k < args.repeat + 1; ++k) {
                    const Vec3* v = (k % 2 ? d_rest : d_wave).ptr;
                    const double ms = accel.time_ms([&] { accel.refit(cuda_view(&v->x, nv, 3), RefitOptions{false}); });
                    if (k) {
                        refit_ms.push_back(ms);
                        refit_kernel_ms.push_back(total_ms(accel.last_phases()));
                    }
                }
                // The moved mesh: refit then trace, against rebuild then trace.
                const RefitReport report = accel.refit(cuda_view(&d_wave.ptr->x, nv, 3));
                std::vector<double> frame_refit, frame_rebuilt;
                for (int k = 0; k < 3; ++k) frame_refit.push_back(accel.time_ms([&] { accel.render(camera, {}, {}); }));
                accel.rebuild(cuda_view(&d_wave.ptr->x, nv, 3));
                const double sah_rebuilt = accel.sah_cost();
                for (int k = 0; k < 3; ++k) frame_rebuilt.push_back(accel.time_ms([&] { accel.render(camera, {}, {}); }));
                const double b = median(build_ms), bc = median(build_call_ms), r = median(refit_ms),
                             rk = median(refit_kernel_ms);
                std::printf("%-16s %-6s %9.3f %9.3f %9.3f %9.3f %9.3f %8.2f %8.2f %10.3f %10.3f\n", name.c_str(),
                            builder_name(builder), b, bc, rk, r, rk / b, report.sah_cost, sah_rebuilt, median(frame_refit),
                            median(frame_rebuilt));
                json += std::string(first_row ? "" : ",") + "\n    {\"scene\": \"" + name + "\", \"builder\": \"" +
                        builder_name(builder) + "\", \"triangles\": " + std::to_string(nt) + ", \"build_ms\": " +
                        fmt("%.4f", b) + ", \"build_call_ms\": " + fmt("%.4f", bc) + ", \"refit_call_ms\": " + fmt("%.4f", r) + ", \"refit_ms\": " + fmt("%.4f", rk) +
                        ", \"sah_built\": " + fmt("%.4f", report.sah_cost_at_build) + ", \"sah_refit\": " +
                        fmt("%.4f", report.sah_cost) + ", \"sah_rebuilt\": " + fmt("%.4f", sah_rebuilt) +
                        ", \"frame_ms_built\": " + fmt("%.4f", frame_built) + ", \"frame_ms_refit\": " +
                        fmt("%.4f", median(frame_refit)) + ", \"frame_ms_rebuilt\": " + fmt("%.4f", median(frame_rebuilt)) + "}";
                first_row = false;
            }
        }
        json += "\n  ],\n  \"rays\": [";

        // ---- ray batches from device memory -------------------------------------------------------
        const std::string ray_scene = args.quick ? "gnome" : "dragon";
        const WorkloadScene* ws = find_workload_scene(ray_scene);
        const Scene scene = load_workload_scene(*ws, args.shared);
        const Camera camera = load_meshlab_camera(args.shared + "/" + ws->camera);
        accel.build(scene.mesh);
        const std::vector<Ray> primary = primary_rays(camera);
        std::printf("\n%-10s %10s %12s %12s %12s  (%s, primary rays of its camera, tiled)\n", "rays", "count", "GPU ms",
                    "MRays/s", "call us", ray_scene.c_str());
        first_row = true;
        for (uint64_t count : {uint64_t(1000), uint64_t(1000000), uint64_t(16000000)}) {
            if ((args.quick && count > 1000000) || args.points_only || args.instances_only) break;
            std::vector<float> o(3 * count), d(3 * count);
            for (uint64_t k = 0; k < count; ++k) {
                const Ray& r = primary[k % primary.size()];
                std::memcpy(&o[3 * k], &r.origin, 12);
                std::memcpy(&d[3 * k], &r.dir, 12);
            }
            DeviceArray<float> d_o(o), d_d(d), d_t(count), d_u(count), d_v(count);
            DeviceArray<int32_t> d_prim(count);
            RayBatch batch;
            batch.origins = cuda_view(d_o.ptr, count, 3);
            batch.directions = cuda_view(d_d.ptr, count, 3);
            batch.tmin_value = 1e-6f;
            HitOutputs out;
            out.t = cuda_view(d_t.ptr, count);
            out.prim = cuda_view(d_prim.ptr, count);
            out.u = cuda_view(d_u.ptr, count);
            out.v = cuda_view(d_v.ptr, count);
            accel.closest_hit(batch, out);  // warm-up
            std::vector<double> gpu;
            for (int k = 0; k < std::max(args.repeat, 10); ++k) gpu.push_back(accel.time_ms([&] { accel.closest_hit(batch, out); }));
            // Host time of one call, back to back (for 1K rays the GPU keeps up: this is the overhead).
            const int calls = count <= 1000 ? 2000 : 20;
            check(cudaStreamSynchronize(stream), "sync");
            const auto start = std::chrono::steady_clock::now();
            for (int k = 0; k < calls; ++k) accel.closest_hit(batch, out);
            check(cudaStreamSynchronize(stream), "sync");
            const double call_us = host_ms_since(start) * 1e3 / calls;
            const double g = median(gpu);
            std::printf("%-10s %10llu %12.4f %12.1f %12.2f\n", "closest", (unsigned long long)count, g, count / g / 1e3, call_us);
            json += std::string(first_row ? "" : ",") + "\n    {\"scene\": \"" + ray_scene + "\", \"rays\": " +
                    std::to_string(count) + ", \"gpu_ms\": " + fmt("%.5f", g) + ", \"call_us\": " + fmt("%.3f", call_us) + "}";
            first_row = false;
        }
        json += "\n  ],\n  \"points\": [";

        // ---- closest points from device memory -----------------------------------------------------
        std::printf("\n%-10s %-8s %10s %12s %12s %12s %12s %12s %12s\n", "points", "scene", "count", "GPU ms", "MQ/s",
                    "pseudo ms", "pseudo MQ/s", "parity ms", "parity MQ/s");
        first_row = true;
        for (const std::string& name : args.instances_only ? std::vector<std::string>{}
                                       : args.quick        ? std::vector<std::string>{"gnome"}
                                                           : std::vector<std::string>{"bunny", "dragon", "dragon9"}) {
            const WorkloadScene* pws = find_workload_scene(name);
            if (!pws) throw Error("no workload scene " + name);
            const Scene ps = load_workload_scene(*pws, args.shared);
            accel.build(ps.mesh);
            for (uint64_t count : {uint64_t(1000000), uint64_t(16000000)}) {
                if (args.quick && count > 1000000) break;
                const std::vector<Vec3> pts = query_points(ps.mesh, count, 7);
                DeviceArray<Vec3> d_p(pts);
                DeviceArray<float> d_dist(count), d_u(count), d_v(count);
                DeviceArray<int32_t> d_prim(count);
                PointOutputs out;
                out.distance = cuda_view(d_dist.ptr, count);
                out.prim = cuda_view(d_prim.ptr, count);
                out.u = cuda_view(d_u.ptr, count);
                out.v = cuda_view(d_v.ptr, count);
                const ArrayView points = cuda_view(&d_p.ptr->x, count, 3);
                PointQueryOptions modes[3];
                modes[1].sign = DistanceSign::pseudo_normal;  // the normals are made at the warm-up call
                modes[2].sign = DistanceSign::ray_parity;
                double ms[3];
                for (int m = 0; m < 3; ++m) {
                    const PointQueryOptions& o = modes[m];
                    accel.closest_point(points, out, o);  // warm-up
                    std::vector<double> t;
                    for (int k = 0; k < std::max(args.repeat, 5); ++k) t.push_back(accel.time_ms([&] { accel.closest_point(points, out, o); }));
                    ms[m] = median(t);
                }
                std::printf("%-10s %-8s %10llu %12.3f %12.1f %12.3f %12.1f %12.3f %12.1f\n", "closest", name.c_str(),
                            (unsigned long long)count, ms[0], count / ms[0] / 1e3, ms[1], count / ms[1] / 1e3, ms[2],
                            count / ms[2] / 1e3);
                json += std::string(first_row ? "" : ",") + "\n    {\"scene\": \"" + name + "\", \"points\": " +
                        std::to_string(count) + ", \"closest_ms\": " + fmt("%.4f", ms[0]) + ", \"pseudo_normal_ms\": " +
                        fmt("%.4f", ms[1]) + ", \"ray_parity_ms\": " + fmt("%.4f", ms[2]) + "}";
                first_row = false;
            }
        }
        json += "\n  ],\n  \"instances\": [";

        // ---- instances of the dragon: top-level builds and primary rays through them -----------------
        if (!args.points_only && !args.rays_only) {
            const WorkloadScene* dws = find_workload_scene(args.quick ? "gnome" : "dragon");
            const Scene ds = load_workload_scene(*dws, args.shared);
            Accel dragon(Device::cuda(0));
            dragon.build(ds.mesh);
            const Aabb b = mesh_stats(ds.mesh).bounds;
            const float size = std::max({b.hi.x - b.lo.x, b.hi.y - b.lo.y, b.hi.z - b.lo.z});
            std::printf("\n%-10s %10s %12s %12s %12s %12s  (%s, %u triangles each; a square grid, random turns about y)\n",
                        "instances", "count", "build ms", "transforms", "rays ms", "MRays/s", dws->name.c_str(),
                        dragon.num_triangles());
            first_row = true;
            for (uint32_t count : {1000u, 100000u}) {
                if (args.quick && count > 1000) break;
                const uint32_t side = static_cast<uint32_t>(std::ceil(std::sqrt(double(count))));
                std::vector<uint32_t> mesh_of(count, 0);
                std::mt19937 rng(count);
                std::uniform_real_distribution<double> turn(0.0, 6.283185307179586);
                const auto grid = [&](double phase) {
                    std::vector<double> m(12 * size_t(count));
                    for (uint32_t i = 0; i < count; ++i) {
                        const double a = turn(rng) + phase, c = std::cos(a), sn = std::sin(a);
                        const double tx = 1.5 * size * (i % side), tz = 1.5 * size * (i / side);
                        const double row[12] = {c, 0, sn, tx, 0, 1, 0, 0, -sn, 0, c, tz};
                        std::copy(row, row + 12, m.begin() + 12 * size_t(i));
                    }
                    return m;
                };
                const std::vector<double> t0 = grid(0.0), t1 = grid(0.5);
                InstanceAccel scene(Device::cuda(0));
                const auto wall_ms = [&](const std::function<void()>& f) {
                    const auto start = std::chrono::steady_clock::now();
                    f();
                    scene.synchronize();
                    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
                };
                scene.build({&dragon}, host_view(mesh_of.data(), count), host_view(t0.data(), count, 12));  // warm-up
                std::vector<double> build_t, move_t;
                for (int k = 0; k < std::max(args.repeat, 5); ++k) {
                    build_t.push_back(wall_ms([&] { scene.build({&dragon}, host_view(mesh_of.data(), count), host_view(t0.data(), count, 12)); }));
                    move_t.push_back(wall_ms([&] { scene.set_transforms(host_view((k % 2 ? t0 : t1).data(), count, 12)); }));
                }
                scene.set_transforms(host_view(t0.data(), count, 12));
                // A 1920x1080 view down onto the grid from above one corner.
                const double extent = 1.5 * size * side;
                LookAt look;
                look.eye = Vec3{float(-0.2 * extent), float(0.6 * extent), float(-0.2 * extent)};
                look.target = Vec3{float(0.5 * extent), 0.0f, float(0.5 * extent)};
                look.up = Vec3{0, 1, 0};
                look.vfov_deg = 50;
                const std::vector<Ray> rays = primary_rays(camera_from_look_at(look, 1920, 1080));
                const uint64_t n = rays.size();
                std::vector<float> o(3 * n), d(3 * n);
                for (uint64_t k = 0; k < n; ++k) {
                    std::memcpy(&o[3 * k], &rays[k].origin, 12);
                    std::memcpy(&d[3 * k], &rays[k].dir, 12);
                }
                DeviceArray<float> d_o(o), d_d(d), d_t(n);
                DeviceArray<int32_t> d_prim(n), d_inst(n);
                RayBatch batch;
                batch.origins = cuda_view(d_o.ptr, n, 3);
                batch.directions = cuda_view(d_d.ptr, n, 3);
                HitOutputs out;
                out.t = cuda_view(d_t.ptr, n);
                out.prim = cuda_view(d_prim.ptr, n);
                const MutableArrayView inst = cuda_view(d_inst.ptr, n);
                scene.closest_hit(batch, out, inst);  // warm-up
                std::vector<double> ray_t;
                for (int k = 0; k < std::max(args.repeat, 5); ++k) ray_t.push_back(scene.time_ms([&] { scene.closest_hit(batch, out, inst); }));
                const double bm = median(build_t), mm = median(move_t), rm = median(ray_t);
                std::printf("%-10s %10u %12.3f %12.3f %12.3f %12.1f\n", "instances", count, bm, mm, rm, n / rm / 1e3);
                json += std::string(first_row ? "" : ",") + "\n    {\"mesh\": \"" + dws->name + "\", \"instances\": " +
                        std::to_string(count) + ", \"build_wall_ms\": " + fmt("%.4f", bm) + ", \"set_transforms_wall_ms\": " +
                        fmt("%.4f", mm) + ", \"primary_rays\": " + std::to_string(n) + ", \"closest_hit_ms\": " + fmt("%.4f", rm) + "}";
                first_row = false;
            }
        }
        json += "\n  ]\n}\n";
        if (!args.json.empty()) {
            bvhforge::write_file_atomically(args.json, json);
            std::printf("wrote %s\n", args.json.c_str());
        }
        return 0;
    } catch (const std::exception& e) {
        std::fprintf(stderr, "accel_bench: %s\n", e.what());
        return 1;
    }
}
