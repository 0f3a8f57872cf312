// CPU frames: one OpenMP loop over tiles of pixels around core::shade_pixel (core::render_pixel
// with the primary rays of 8 pixels made at once).
#include "cpu/render_cpu.h"

#include <algorithm>
#include <atomic>

#include "bvhforge/error.h"
#include "core/dispatch.h"
#include "core/render_pixel.h"
#include "cpu/id_order.h"
#include "cpu/parallel.h"
#include "cpu/query_cpu.h"
#include "cpu/simd8.h"

namespace bvhforge {
namespace {

/// Renders every pixel with `query` (closest + occluded), reading hit triangles from its `tris`:
/// the primary rays of 8 neighbouring pixels made by `make_rays` at once (core::MakeRays or
/// cpu::Simd8MakeRays), then each pixel shaded (core::shade_pixel, its AO rays made by
/// `make_ao_rays`). Either pair of makers gives the same rays, so the frame is render_pixel's.
template <class Query, class MakeRays, class MakeAoRays>
void render_with(const Query& query, const Camera& camera, const core::AoParams& ao_params, const FramePointers& out,
                 const MakeRays& make_rays, const MakeAoRays& make_ao_rays) {
    check_camera(camera);
    std::atomic<bool> overflow{false};
    // Tiles of kTile x kTile pixels, taken by the threads as they free up: neighbouring rays
    // (and their AO rays) visit the same nodes while those are in the core's cache.
    constexpr uint32_t kTile = 16, kRays = cpu::Simd8MakeRays::kRays;
    const uint32_t tiles_x = (camera.width + kTile - 1) / kTile, tiles_y = (camera.height + kTile - 1) / kTile;
    cpu::parallel_for_dynamic(int64_t(tiles_x) * tiles_y, 1, [&](int64_t tile) {
        core::TraversalStatus status;
        const auto occluded = [&](const core::RayData& ray, uint32_t ignore) { return query.occluded(ray, ignore, status); };
        const uint32_t x0 = uint32_t(tile % tiles_x) * kTile, y0 = uint32_t(tile / tiles_x) * kTile;
        const uint32_t x_end = std::min(x0 + kTile, camera.width);
        for (uint32_t j = y0; j < std::min(y0 + kTile, camera.height); ++j) {
            for (uint32_t i0 = x0; i0 < x_end; i0 += kRays) {
                const uint32_t n = std::min(kRays, x_end - i0);
                Ray rays[kRays];
                core::RayData data[kRays];
                for (uint32_t a = 0; a < n; ++a) rays[a] = core::primary_ray(camera, i0 + a, j);
                make_rays(rays, n, data);
                for (uint32_t a = 0; a < n; ++a) {
                    const uint32_t i = i0 + a;
                    const size_t p = static_cast<size_t>(j) * camera.width + i;
                    const core::PixelResult r =
                        core::shade_pixel(camera, i, j, rays[a].dir, query.closest(data[a], status), ao_params, query.tris,
                                          occluded, out.normals != nullptr, make_ao_rays);
                    if (out.face_ids) out.face_ids[p] = r.face_id;
                    if (out.t) out.t[p] = r.t;
                    if (out.ao) out.ao[p] = r.ao;
                    if (out.normals) out.normals[p] = r.normal;
                }
            }
        }
        if (status.stack_overflow) overflow = true;
    });
    if (overflow) throw Error("render: traversal stack overflow (tree deeper than its bound)");
}

/// Closest and any hit through one layout with every node fetch and triangle test counted.
struct Counts {
    uint64_t nodes = 0, triangles = 0;
};

template <class Traverse>
struct CountingQuery {
    const PackedTriangle* tris;
    Traverse traverse;  // (ray, tmax&, leaf, status, visit) -> bool
    Counts* closest_counts;
    Counts* any_counts;

    core::SlotHit closest(const core::RayData& r, core::TraversalStatus& st) const {
        return core::closest_hit_of<core::TestKind::watertight>(
            tris, r, [&](float& tmax, auto& leaf) { return counted(r, tmax, leaf, st, *closest_counts, false); });
    }
    bool occluded(const core::RayData& r, uint32_t ignore, core::TraversalStatus& st) const {
        return core::any_hit_of<core::TestKind::watertight>(
            tris, r, ignore, [&](float& tmax, auto& leaf) { return counted(r, tmax, leaf, st, *any_counts, true); });
    }
    /// The traversal with its leaf's triangles and its node fetches counted into `c`.
    template <class Leaf>
    bool counted(const core::RayData& r, float& tmax, Leaf& leaf, core::TraversalStatus& st, Counts& c, bool any) const {
        return traverse(
            r, tmax, [&](uint32_t first, uint32_t count, float& t) { c.triangles += count; return leaf(first, count, t); }, st,
            [&] { ++c.nodes; }, any);
    }
};

/// The same over the simd8 tree, whose traversal counts for itself.
struct Simd8CountingQuery {
    const PackedTriangle* tris;
    const Simd8Bvh* wide;
    TriangleTest test;
    Counts* closest_counts;
    Counts* any_counts;

    core::SlotHit closest(const core::RayData& r, core::TraversalStatus&) const { return traced(r, false, kNoHit, *closest_counts); }
    bool occluded(const core::RayData& r, uint32_t ignore, core::TraversalStatus&) const {
        return traced(r, true, ignore, *any_counts).hit.prim != kNoHit;
    }
    core::SlotHit traced(const core::RayData& r, bool any, uint32_t ignore, Counts& c) const {
        cpu::Simd8Counts counts;
        const core::SlotHit h = cpu::simd8_counted(*wide, r, any, ignore, test, counts);
        c.nodes += counts.nodes;
        c.triangles += counts.triangles;
        return h;
    }
};

Frame host_frame(const Camera& camera, bool with_ao, FramePointers& out) {
    Frame f = make_frame(camera, with_ao);
    out = FramePointers{f.face_ids.data(), f.t.data(), with_ao ? f.ao.data() : nullptr};
    return f;
}

/// `trace(pointers)` renders the frame; with denoise it renders the raw frame (into scratch for
/// what the caller did not ask for) and filters its AO into out.ao (scratch too when not asked
/// for: a timed frame does all its work).
template <class Trace>
void render_frame(const Camera& camera, const RenderOptions& options, const FramePointers& out, Trace&& trace) {
    if (!options.denoise.enabled) {
        FramePointers plain = out;
        plain.ao_noisy = nullptr;
        trace(plain);
        return;
    }
    const size_t pixels = size_t(camera.width) * camera.height;
    std::vector<int32_t> face_scratch(out.face_ids ? 0 : pixels);
    std::vector<float> t_scratch(out.t ? 0 : pixels), noisy_scratch(out.ao_noisy ? 0 : pixels);
    std::vector<Vec3> normal_scratch(out.normals ? 0 : pixels);
    std::vector<float> ao_scratch(out.ao ? 0 : pixels);
    const FramePointers raw{out.face_ids ? out.face_ids : face_scratch.data(), out.t ? out.t : t_scratch.data(),
                            out.ao_noisy ? out.ao_noisy : noisy_scratch.data(),
                            out.normals ? out.normals : normal_scratch.data(), nullptr};
    trace(raw);
    denoise_ao_cpu(camera, raw.face_ids, raw.t, raw.normals, raw.ao, options.ao_samples, options.denoise,
                   out.ao ? out.ao : ao_scratch.data());
}

}  // namespace

void render_cpu(const Bvh& bvh, const Camera& camera, const RenderOptions& options, const FramePointers& out) {
    render_frame(camera, options, out, [&](const FramePointers& p) {
        cpu::with_host_query(bvh, options.test, [&](auto query) {
            render_with(query, camera, core::ao_params(options), p, cpu::Simd8MakeRays{}, cpu::Simd8MakeAoRays{});
        });
    });
}

void render_brute_force_cpu(const std::vector<PackedTriangle>& id_order, const Camera& camera, const RenderOptions& options,
                            const FramePointers& out) {
    render_frame(camera, options, out, [&](const FramePointers& p) {
        core::with_brute_force_query(id_order.data(), static_cast<uint32_t>(id_order.size()), options.test,
                                     [&](auto query) {
                                         // core's own rays: the oracle shares no code with the SIMD path
                                         render_with(query, camera, core::ao_params(options), p, core::MakeRays{},
                                                     core::MakeAoRays{});
                                     });
    });
}

TraversalStats traversal_stats_cpu(const Bvh& bvh, const Camera& camera, const RenderOptions& options, uint32_t stride) {
    check_camera(camera);
    if (stride == 0) throw Error("traversal_stats: stride must be at least 1");
    Counts primary, ao;
    uint64_t primary_rays = 0, ao_rays = 0;
    const auto run = [&](auto query) {
        core::TraversalStatus status;
        for (uint32_t j = 0; j < camera.height; j += stride) {
            for (uint32_t i = 0; i < camera.width; i += stride) {
                core::render_pixel(
                    camera, i, j, core::ao_params(options), query.tris,
                    [&](const core::RayData& r) { return query.closest(r, status); },
                    [&](const core::RayData& r, uint32_t ignore) {
                        ++ao_rays;
                        return query.occluded(r, ignore, status);
                    });
                ++primary_rays;
            }
        }
        if (status.stack_overflow) throw Error("traversal_stats: traversal stack overflow");
    };
    TraversalStats out;
    out.triangle_bytes = sizeof(PackedTriangle);
    if (!bvh.simd8.empty()) {
        out.node_bytes = sizeof(Simd8Node);
        out.triangle_bytes = sizeof(TriangleBlock) / TriangleBlock::kLanes;
        run(Simd8CountingQuery{bvh.triangles.data(), &bvh.simd8, options.test, &primary, &ao});
    } else if (!bvh.wide8.empty()) {
        out.node_bytes = sizeof(CompressedWideNode);
        const auto traverse = [&](const core::RayData& r, float& tmax, auto&& leaf, core::TraversalStatus& st, auto&& visit,
                                  bool) { return core::traverse_cwbvh<128>(bvh.wide8.nodes.data(), r, tmax, leaf, st, visit); };
        run(CountingQuery<decltype(traverse)>{bvh.wide8.triangles.data(), traverse, &primary, &ao});
    } else {
        out.node_bytes = sizeof(TraceNode);
        const auto traverse = [&](const core::RayData& r, float& tmax, auto&& leaf, core::TraversalStatus& st, auto&& visit,
                                  bool any) {
            return any ? core::traverse_bvh2<128, true>(bvh.trace.data(), r, tmax, leaf, st, visit)
                       : core::traverse_bvh2<128, false>(bvh.trace.data(), r, tmax, leaf, st, visit);
        };
        run(CountingQuery<decltype(traverse)>{bvh.triangles.data(), traverse, &primary, &ao});
    }
    out.primary_rays = primary_rays;
    out.ao_rays = ao_rays;
    const auto per = [](uint64_t total, uint64_t rays) { return rays ? double(total) / double(rays) : 0.0; };
    out.nodes_per_primary = per(primary.nodes, primary_rays);
    out.triangles_per_primary = per(primary.triangles, primary_rays);
    out.nodes_per_ao = per(ao.nodes, ao_rays);
    out.triangles_per_ao = per(ao.triangles, ao_rays);
    return out;
}

Frame render_cpu(const Bvh& bvh, const Camera& camera, const RenderOptions& options) {
    FramePointers out;
    Frame f = host_frame(camera, true, out);
    render_cpu(bvh, camera, options, out);
    return f;
}

Frame render_primary_cpu(const Bvh& bvh, const Camera& camera, const RenderOptions& options) {
    FramePointers out;
    Frame f = host_frame(camera, false, out);
    RenderOptions primary = options;
    primary.ao_samples = 0;
    render_cpu(bvh, camera, primary, out);
    return f;
}

Frame render_brute_force_cpu(const Mesh& mesh, const Camera& camera, const RenderOptions& options) {
    validate_mesh(mesh);
    FramePointers out;
    Frame f = host_frame(camera, true, out);
    render_brute_force_cpu(cpu::pack_in_id_order(mesh), camera, options, out);
    return f;
}

}  // namespace bvhforge
