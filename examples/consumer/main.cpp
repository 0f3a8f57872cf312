// Casting rays at a mesh of one's own with an installed bvhforge: build an Accel over the
// caller's arrays (here a small terrain in std::vectors), trace a batch into structure-of-arrays
// results, move the vertices and refit. Exits 1 if the tree's answers differ from brute force.
#include <bvhforge/accel.h>

#include <cmath>
#include <cstdio>
#include <vector>

int main() {
    using namespace bvhforge;
    // A 64 x 64 height field: vertices (V, 3) float32, indices (T, 3) int32.
    const int n = 64;
    std::vector<float> vertices;
    std::vector<int32_t> indices;
    for (int j = 0; j <= n; ++j)
        for (int i = 0; i <= n; ++i)
            vertices.insert(vertices.end(), {float(i) / n, float(j) / n, 0.05f * std::sin(0.3f * i) * std::cos(0.2f * j)});
    for (int j = 0; j < n; ++j)
        for (int i = 0; i < n; ++i) {
            const int a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
            indices.insert(indices.end(), {a, b, d, a, d, c});
        }
    const uint64_t nv = vertices.size() / 3, nt = indices.size() / 3;

    // The GPU when there is one, else the CPU: the same calls either way.
    Accel accel(cuda_available() ? Device::cuda() : Device::cpu());
    accel.build(GeometryView{host_view(vertices.data(), nv, 3), host_view(indices.data(), nt, 3)});

    // A batch of rays straight down, as separate arrays; results as separate arrays.
    const uint64_t rays = 10000;
    std::vector<float> origins(3 * rays), directions(3 * rays), t(rays);
    std::vector<int32_t> prim(rays);
    for (uint64_t k = 0; k < rays; ++k) {
        origins[3 * k] = float(k % 100) / 100 + 0.003f, origins[3 * k + 1] = float(k / 100) / 100 + 0.007f, origins[3 * k + 2] = 1;
        directions[3 * k + 2] = -1;
    }
    RayBatch batch;
    batch.origins = host_view(origins.data(), rays, 3);
    batch.directions = host_view(directions.data(), rays, 3);
    HitOutputs out;
    out.t = host_view(t.data(), rays);
    out.prim = host_view(prim.data(), rays);
    accel.closest_hit(batch, out);

    // The oracle: every ray against every triangle.
    std::vector<int32_t> oracle(rays);
    HitOutputs check;
    check.prim = host_view(oracle.data(), rays);
    accel.closest_hit(batch, check, QueryOptions{TriangleTest::watertight, true});

    // Move the terrain up by 0.1 and refit: every hit comes 0.1 nearer.
    for (uint64_t v = 0; v < nv; ++v) vertices[3 * v + 2] += 0.1f;
    const RefitReport report = accel.refit(host_view(vertices.data(), nv, 3));
    std::vector<float> t_moved(rays);
    HitOutputs moved;
    moved.t = host_view(t_moved.data(), rays);
    accel.closest_hit(batch, moved);

    uint64_t hits = 0, wrong = 0;
    for (uint64_t k = 0; k < rays; ++k) {
        hits += prim[k] >= 0;
        wrong += prim[k] != oracle[k] || std::fabs((t[k] - t_moved[k]) - 0.1f) > 1e-5f;
    }
    std::printf("bvhforge on %s: %llu triangles, %llu of %llu rays hit, SAH %.2f after refit (%.2f built), %llu wrong\n",
                to_string(accel.device()).c_str(), (unsigned long long)nt, (unsigned long long)hits,
                (unsigned long long)rays, report.sah_cost, report.sah_cost_at_build, (unsigned long long)wrong);
    return wrong == 0 && hits == rays ? 0 : 1;
}
