// Determinism as a promise, tested byte for byte through bvhforge::Accel:
//  - trees (download_tree, and after collapse_leaves) of every builder are the same on repeated
//    builds and for 1, 2 and 4 CPU threads; LBVH and H-PLOC trees are the same on the GPU as on the
//    CPU (README: LBVH "bit for bit"; docs/performance.md: H-PLOC's GPU tree "equals the CPU twin's
//    byte for byte"), the binned-SAH tree is the CPU's on both, and collapsing makes "the same tree
//    on either device" (accel.h);
//  - frames (face ids, t and AO, bit for bit) do not depend on runs, threads, builder or device:
//    closest hits resolve equal t to the lower id "so results do not depend on the tree or device"
//    (accel.h), AO rays are any-hit queries of the course's deterministic sampling;
//  - overlap pairs are complete and sorted (overlap.h), so the same list for every run, thread
//    count, builder and device.
#include <gtest/gtest.h>

#include <omp.h>

#include <cstring>

#include "bvhforge/accel.h"
#include "bvhforge/tools/scene.h"
#include "support/test_support.h"

using namespace bvhforge;

namespace {

struct Workload {
    Mesh mesh;
    Camera camera;
    std::vector<Aabb> boxes;
};

const Workload& workload() {
    static const Workload w = [] {
        Workload x;
        ProceduralOptions p;
        p.triangles = 30'000;
        p.seed = 3;
        Scene s = make_procedural_scene(p);
        x.mesh = std::move(s.mesh);
        if (s.suggested_view) {
            x.camera = camera_from_look_at(*s.suggested_view, 96, 64);
        } else {
            Aabb b{{1e30f, 1e30f, 1e30f}, {-1e30f, -1e30f, -1e30f}};
            for (const Vec3& v : x.mesh.vertices) {
                b.lo = {std::min(b.lo.x, v.x), std::min(b.lo.y, v.y), std::min(b.lo.z, v.z)};
                b.hi = {std::max(b.hi.x, v.x), std::max(b.hi.y, v.y), std::max(b.hi.z, v.z)};
            }
            x.camera = camera_framing(b, 96, 64);
        }
        RandomBoxesOptions r;
        r.count = 20'000;
        r.overlaps_per_box = 10;
        r.seed = 2;
        x.boxes = make_random_boxes(r);
        return x;
    }();
    return w;
}

BuildOptions with_builder(Builder b) {
    BuildOptions o;
    o.builder = b;
    return o;
}

const Builder kBuilders[] = {Builder::lbvh, Builder::hploc, Builder::sah, Builder::sweep};

/// What one device and thread count produce for one builder.
struct Outputs {
    BvhTree tree, collapsed;
    Frame frame;
    std::vector<IdPair> pairs;
};

Outputs produce(const Device& device, Builder builder) {
    const Workload& w = workload();
    Outputs out;
    Accel accel(device);
    accel.build(w.mesh, with_builder(builder));
    out.tree = accel.download_tree();
    out.frame = accel.render(w.camera);
    accel.collapse_leaves(8);
    out.collapsed = accel.download_tree();
    Accel boxes(device);
    boxes.build_boxes(field_view(&w.boxes[0].lo.x, w.boxes.size(), 6, sizeof(Aabb)), with_builder(builder));
    const OverlapResult r = boxes.self_overlaps();
    EXPECT_TRUE(r.complete);
    out.pairs = r.pairs;
    return out;
}

void expect_same_tree(const BvhTree& a, const BvhTree& b, const std::string& what) {
    ASSERT_EQ(a.nodes.size(), b.nodes.size()) << what;
    EXPECT_EQ(a.prim_ids, b.prim_ids) << what;
    EXPECT_EQ(0, std::memcmp(a.nodes.data(), b.nodes.data(), a.nodes.size() * sizeof(BvhNode))) << what;
    EXPECT_EQ(a.depth_bound, b.depth_bound) << what;
}

template <class T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

void expect_same_frame(const Frame& a, const Frame& b, const std::string& what) {
    ASSERT_EQ(a.width, b.width) << what;
    ASSERT_EQ(a.height, b.height) << what;
    EXPECT_TRUE(same_bytes(a.face_ids, b.face_ids)) << what << ": face ids";
    EXPECT_TRUE(same_bytes(a.t, b.t)) << what << ": t";
    EXPECT_TRUE(same_bytes(a.ao, b.ao)) << what << ": ao";
}

void expect_same_pairs(const std::vector<IdPair>& a, const std::vector<IdPair>& b, const std::string& what) {
    EXPECT_TRUE(same_bytes(a, b)) << what << ": " << a.size() << " vs " << b.size() << " pairs";
}

/// Restores the OpenMP thread count when a test ends, however it ends.
class ThreadCount {
public:
    ThreadCount() : saved_(omp_get_max_threads()) {}
    ~ThreadCount() { omp_set_num_threads(saved_); }
    void set(int n) { omp_set_num_threads(n); }

private:
    int saved_;
};

}  // namespace

TEST(Determinism, TheWorkloadIsNotTrivial) {
    const Workload& w = workload();
    EXPECT_GT(w.mesh.triangles.size(), 20'000u);
    const Outputs o = produce(Device::cpu(), Builder::lbvh);
    size_t hit = 0, occluded = 0;
    for (size_t k = 0; k < o.frame.face_ids.size(); ++k) hit += o.frame.face_ids[k] >= 0, occluded += o.frame.ao[k] < 1.0f;
    EXPECT_GT(hit, o.frame.face_ids.size() / 4) << "the camera sees the scene";
    EXPECT_GT(occluded, 0u) << "AO rays find occluders";
    EXPECT_GT(o.pairs.size(), w.boxes.size()) << "about 10 overlaps per box";
}

TEST(Determinism, CpuOutputsAreTheSameForRepeatedRunsAndEveryThreadCount) {
    ThreadCount threads;
    for (Builder b : kBuilders) {
        threads.set(2);
        const Outputs reference = produce(Device::cpu(), b);
        for (int n : {1, 2, 4}) {
            threads.set(n);
            for (int run = 0; run < 2; ++run) {
                const Outputs o = produce(Device::cpu(), b);
                const std::string what =
                    std::string(builder_name(b)) + ", " + std::to_string(n) + " threads, run " + std::to_string(run);
                expect_same_tree(o.tree, reference.tree, what + ": tree");
                expect_same_tree(o.collapsed, reference.collapsed, what + ": collapsed tree");
                expect_same_frame(o.frame, reference.frame, what);
                expect_same_pairs(o.pairs, reference.pairs, what);
            }
        }
    }
}

TEST(Determinism, FramesAndPairsDoNotDependOnTheBuilder) {
    const Outputs lbvh = produce(Device::cpu(), Builder::lbvh);
    for (Builder b : {Builder::hploc, Builder::sah}) {
        const Outputs o = produce(Device::cpu(), b);
        expect_same_frame(o.frame, lbvh.frame, std::string(builder_name(b)) + " vs lbvh");
        expect_same_pairs(o.pairs, lbvh.pairs, std::string(builder_name(b)) + " vs lbvh");
    }
    // The frame is the brute-force one (no tree at all).
    Accel brute(Device::cpu());
    brute.build(workload().mesh);
    RenderOptions no_tree;
    no_tree.brute_force = true;
    expect_same_frame(brute.render(workload().camera, no_tree), lbvh.frame, "brute force vs lbvh");
}

TEST(Determinism, GpuOutputsEqualTheCpusAndRepeat) {
    BVHF_REQUIRE_GPU();
    for (Builder b : kBuilders) {
        const Outputs cpu = produce(Device::cpu(), b);
        const Outputs gpu = produce(Device::cuda(0), b);
        const Outputs again = produce(Device::cuda(0), b);
        const std::string name = builder_name(b);
        expect_same_tree(gpu.tree, cpu.tree, name + ": GPU tree vs CPU");
        expect_same_tree(gpu.collapsed, cpu.collapsed, name + ": GPU collapsed tree vs CPU");
        expect_same_frame(gpu.frame, cpu.frame, name + ": GPU frame vs CPU");
        expect_same_pairs(gpu.pairs, cpu.pairs, name + ": GPU pairs vs CPU");
        expect_same_tree(again.tree, gpu.tree, name + ": GPU tree, second run");
        expect_same_tree(again.collapsed, gpu.collapsed, name + ": GPU collapsed tree, second run");
        expect_same_frame(again.frame, gpu.frame, name + ": GPU frame, second run");
        expect_same_pairs(again.pairs, gpu.pairs, name + ": GPU pairs, second run");
    }
}
