// The CUDA backend out of device memory, and over many cycles. Two test hooks of the backend
// (accel/backend.h) make allocations fail as on a full GPU: fail_allocation_for_testing(k) fails
// the allocation after k successful ones, so a sweep over k fails every allocation point of a call
// in turn; set_allocation_cap_for_testing(bytes) caps what the backend may hold, for a workspace
// that does not fit. Each failure must be OutOfMemory saying what was asked for and what the cap
// or the device leaves; afterwards the Accel must hold what accel.h promises and, with memory
// back, build and answer exactly as the CPU device does. Skips, saying so, where no GPU is present.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <memory>
#include <random>
#include <set>
#include <string>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "bvhforge/error.h"
#include "bvhforge/overlap.h"
#include "core/math/vec.h"
#include "support/overlap_corpus.h"
#include "support/synthetic.h"
#include "support/test_support.h"

using namespace bvhforge;

namespace {

/// Restores the backend's allocation cap when it goes out of scope.
class AllocationCap {
public:
    explicit AllocationCap(size_t bytes) : previous_(cuda::set_allocation_cap_for_testing(bytes)) {}
    ~AllocationCap() { cuda::set_allocation_cap_for_testing(previous_); }
    AllocationCap(const AllocationCap&) = delete;
    AllocationCap& operator=(const AllocationCap&) = delete;

private:
    size_t previous_;
};

/// Disarms an injected failure that did not fire.
struct InjectedFailure {
    explicit InjectedFailure(size_t successes) { cuda::fail_allocation_for_testing(successes); }
    ~InjectedFailure() { cuda::fail_allocation_for_testing(SIZE_MAX); }
};

size_t held_bytes() { return cuda::allocation_counts().bytes; }

/// The buffer an OutOfMemory message names: "GPU out of memory allocating <name>: ...".
std::string buffer_named(const std::string& message) {
    const std::string lead = "GPU out of memory allocating ";
    if (message.rfind(lead, 0) != 0) return "";
    const size_t end = message.find(": ", lead.size());
    return end == std::string::npos ? "" : message.substr(lead.size(), end - lead.size());
}

std::vector<Ray> random_rays(uint32_t n, uint32_t seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<float> u(-0.5f, 1.5f), in(0.0f, 1.0f);
    std::vector<Ray> rays;
    for (uint32_t k = 0; k < n; ++k) {
        const Vec3 o{u(rng), u(rng), u(rng)};
        rays.push_back(Ray{o, 0.0f, core::normalize(Vec3{in(rng), in(rng), in(rng)} - o), k % 3 ? 1e30f : 0.5f});
    }
    return rays;
}

::testing::AssertionResult same_hits(const std::vector<Hit>& got, const std::vector<Hit>& want) {
    if (got.size() != want.size()) return ::testing::AssertionFailure() << got.size() << " hits, expected " << want.size();
    for (size_t k = 0; k < want.size(); ++k) {
        if (std::memcmp(&got[k], &want[k], sizeof(Hit)) != 0) {
            return ::testing::AssertionFailure() << "ray " << k << ": prim " << got[k].prim << " t " << got[k].t
                                                 << ", expected prim " << want[k].prim << " t " << want[k].t;
        }
    }
    return ::testing::AssertionSuccess();
}

Camera test_camera(uint32_t width, uint32_t height) {
    LookAt look;
    look.eye = {0.5f, 0.5f, 2.5f};
    look.target = {0.5f, 0.5f, 0.5f};
    return camera_from_look_at(look, width, height);
}

BuildOptions builder(Builder b, MortonBits bits) {
    BuildOptions o;
    o.builder = b;
    o.morton = bits;
    return o;
}

ArrayView boxes_view(const std::vector<Aabb>& boxes) {
    return field_view(&boxes.data()->lo.x, boxes.size(), 6, sizeof(Aabb));
}

/// Fails the allocations of `call` one after another, each on a fresh Accel from `setup`, until
/// the call goes through; after each failure `check(accel, buffer, message)` runs with memory back.
/// Returns the names of the buffers whose allocation failed, in order.
std::vector<std::string> fail_each_allocation(const std::function<std::unique_ptr<Accel>()>& setup,
                                              const std::function<void(Accel&)>& call,
                                              const std::function<void(Accel&, const std::string&, const std::string&)>& check) {
    std::vector<std::string> failed;
    for (size_t k = 0; k < 256; ++k) {
        std::unique_ptr<Accel> accel = setup();
        std::string message;
        {
            InjectedFailure inject(k);
            try {
                call(*accel);
                return failed;  // allocation k+1 never came: every one has failed once
            } catch (const OutOfMemory& e) {
                message = e.what();
            }
        }
        const std::string buffer = buffer_named(message);
        EXPECT_FALSE(buffer.empty()) << "allocation " << k << ": " << message;
        EXPECT_NE(message.find("requested"), std::string::npos) << message;
        failed.push_back(buffer);
        check(*accel, buffer, message);
        if (::testing::Test::HasFatalFailure()) return failed;
    }
    ADD_FAILURE() << "the call still failed after 256 injected failures";
    return failed;
}

bool contains(const std::vector<std::string>& names, const std::string& name) {
    return std::find(names.begin(), names.end(), name) != names.end();
}

std::string joined(const std::vector<std::string>& names) {
    std::string out;
    for (const std::string& n : names) out += (out.empty() ? "" : ", ") + n;
    return out;
}

}  // namespace

// Every allocation of a build over new geometry fails once. accel.h: after running out of memory
// in a build the Accel holds the new geometry and no tree; backend.h: geometry is committed only
// when all of it is in, so running out while taking it in keeps the previous geometry and tree.
// Either way, with memory back the same Accel builds and traces as the CPU device does.
TEST(CudaOutOfMemory, EveryAllocationOfABuildFailsCleanlyAndTheAccelRecovers) {
    BVHF_REQUIRE_GPU();
    const Mesh first = bvhf_test::random_soup(3000, 1, 0.04f);
    const Mesh second = bvhf_test::random_soup(12000, 2, 0.02f);
    const std::vector<Ray> rays = random_rays(3000, 3);
    const std::set<std::string> intake = {"input staging", "index staging", "vertices (staged)", "triangle indices (staged)"};
    for (const BuildOptions& o : {builder(Builder::lbvh, MortonBits::bits30), builder(Builder::hploc, MortonBits::bits63)}) {
        const std::string label = bvhf_test::builder_label(o);
        Accel cpu_first(Device::cpu()), cpu_second(Device::cpu());
        cpu_first.build(first, o);
        cpu_second.build(second, o);
        const std::vector<Hit> want_first = cpu_first.closest_hit(rays), want_second = cpu_second.closest_hit(rays);
        const std::vector<std::string> failed = fail_each_allocation(
            [&] {
                auto a = std::make_unique<Accel>(Device::cuda());
                a->build(first, o);
                return a;
            },
            [&](Accel& a) { a.build(second, o); },
            [&](Accel& a, const std::string& buffer, const std::string& message) {
                if (intake.count(buffer)) {
                    EXPECT_EQ(a.num_triangles(), first.triangles.size()) << label << ": " << message;
                    ASSERT_TRUE(a.built()) << label << ": " << message;
                    EXPECT_TRUE(same_hits(a.closest_hit(rays), want_first)) << label << ": the earlier tree, after " << message;
                } else {
                    EXPECT_EQ(a.num_triangles(), second.triangles.size()) << label << ": " << message;
                    EXPECT_FALSE(a.built()) << label << ": " << message;
                    EXPECT_THROW(a.closest_hit(rays), Error) << label << ": no tree after " << message;
                }
                a.build(second, o);
                ASSERT_TRUE(a.built()) << label;
                EXPECT_NO_THROW(a.validate()) << label << " after " << message;
                EXPECT_TRUE(same_hits(a.closest_hit(rays), want_second)) << label << ": rebuilt after " << message;
            });
        // The sweep reached the intake, the tree, the sort's workspace and the builder's own arrays.
        for (const char* name : {"vertices (staged)", "triangle indices (staged)", "BVH nodes", "trace nodes",
                                 "packed triangles", "Morton codes", "radix sort workspace"}) {
            EXPECT_TRUE(contains(failed, name)) << label << ": no failure at " << name << " among " << joined(failed);
        }
        EXPECT_TRUE(contains(failed, o.builder == Builder::hploc ? "H-PLOC clusters" : "visit counters")) << joined(failed);
    }
}

// The cap set so that the geometry goes in but its tree does not fit: OutOfMemory saying what was
// asked for, what the cap leaves and what the backend holds; no tree; the cap lifted, the same
// Accel rebuilds over the new geometry and traces as the CPU does.
TEST(CudaOutOfMemory, ABuildOverTheCapSaysWhatWasAskedAndWhatIsLeft) {
    BVHF_REQUIRE_GPU();
    const Mesh first = bvhf_test::random_soup(2000, 4, 0.04f);
    const Mesh second = bvhf_test::random_soup(40000, 5, 0.01f);
    const std::vector<Ray> rays = random_rays(4000, 6);
    Accel cpu(Device::cpu());
    cpu.build(second);
    // What taking the second geometry in costs an Accel holding the first one.
    size_t intake = 0;
    {
        Accel probe(Device::cuda());
        probe.build(first);
        const size_t before = held_bytes();
        probe.backend().set_mesh(second);
        intake = held_bytes() - before;
    }
    Accel gpu(Device::cuda());
    gpu.build(first);
    std::string message;
    {
        AllocationCap cap(held_bytes() + intake + 4096);
        try {
            gpu.build(second);
            ADD_FAILURE() << "the build fitted under the cap";
        } catch (const OutOfMemory& e) {
            message = e.what();
        }
        EXPECT_THROW(gpu.rebuild(), OutOfMemory) << "still over the cap";
    }
    EXPECT_EQ(message.rfind("GPU out of memory allocating ", 0), 0u) << message;
    for (const char* part : {" requested, ", " left under the test cap of ", "bvhforge holds "}) {
        EXPECT_NE(message.find(part), std::string::npos) << part << " in: " << message;
    }
    EXPECT_EQ(gpu.num_triangles(), second.triangles.size());
    EXPECT_FALSE(gpu.built());
    gpu.rebuild();
    EXPECT_TRUE(same_hits(gpu.closest_hit(rays), cpu.closest_hit(rays)));
}

// Every allocation of each query fails once (host arrays, so every ray, result and frame buffer
// is staged); the tree is untouched, and the same call with memory back equals the CPU device.
TEST(CudaOutOfMemory, EveryAllocationOfAQueryFailsCleanlyAndTheTreeStays) {
    BVHF_REQUIRE_GPU();
    const Mesh mesh = bvhf_test::random_soup(8000, 7, 0.03f);
    const std::vector<Ray> rays = random_rays(5000, 8);
    const Camera camera = test_camera(96, 64);
    RenderOptions ro;
    ro.ao_samples = 4;
    for (const BuildOptions& o : {builder(Builder::lbvh, MortonBits::bits30), builder(Builder::hploc, MortonBits::bits30)}) {
        const std::string label = bvhf_test::builder_label(o);
        Accel cpu(Device::cpu());
        cpu.build(mesh, o);
        const std::vector<Hit> want_hits = cpu.closest_hit(rays);
        const std::vector<uint8_t> want_any = cpu.any_hit(rays);
        const Frame want_frame = cpu.render(camera, ro);
        const auto setup = [&] {
            auto a = std::make_unique<Accel>(Device::cuda());
            a->build(mesh, o);
            return a;
        };
        const auto tree_intact = [&](Accel& a, const std::string& message) {
            ASSERT_TRUE(a.built()) << label << ": " << message;
            EXPECT_TRUE(same_hits(a.closest_hit(rays), want_hits)) << label << ": after " << message;
        };
        const std::vector<std::string> closest = fail_each_allocation(
            setup, [&](Accel& a) { a.closest_hit(rays); },
            [&](Accel& a, const std::string&, const std::string& message) { tree_intact(a, message); });
        const std::vector<std::string> any = fail_each_allocation(
            setup, [&](Accel& a) { a.any_hit(rays); },
            [&](Accel& a, const std::string&, const std::string& message) {
                tree_intact(a, message);
                EXPECT_EQ(a.any_hit(rays), want_any) << label << ": after " << message;
            });
        const std::vector<std::string> frame = fail_each_allocation(
            setup, [&](Accel& a) { a.render(camera, ro); },
            [&](Accel& a, const std::string&, const std::string& message) {
                tree_intact(a, message);
                EXPECT_EQ(bvhf_test::count_frame_differences(a.render(camera, ro), want_frame, true), 0u)
                    << label << ": after " << message;
            });
        EXPECT_TRUE(contains(closest, "ray staging") && contains(closest, "result staging")) << joined(closest);
        EXPECT_TRUE(contains(any, "ray staging") && contains(any, "result staging")) << joined(any);
        for (const char* name : {"face-id framebuffer", "hit-distance framebuffer", "AO framebuffer"}) {
            EXPECT_TRUE(contains(frame, name)) << name << " among " << joined(frame);
        }
    }
}

// A ray batch and a frame whose workspace exceeds the cap: OutOfMemory naming the buffer, the
// tree kept; the cap lifted, the same calls equal the CPU device.
TEST(CudaOutOfMemory, ARayBatchOrFrameOverTheCapLeavesTheTree) {
    BVHF_REQUIRE_GPU();
    const Mesh mesh = bvhf_test::random_soup(20000, 9, 0.02f);
    const std::vector<Ray> rays = random_rays(300000, 10);  // 3.6 MB of origins alone
    const Camera camera = test_camera(1280, 720);           // 3.7 MB per framebuffer
    Accel cpu(Device::cpu()), gpu(Device::cuda());
    cpu.build(mesh);
    gpu.build(mesh);
    const std::vector<Hit> want = cpu.closest_hit(rays);
    {
        AllocationCap cap(held_bytes() + (1u << 20));
        try {
            gpu.closest_hit(rays);
            ADD_FAILURE() << "closest_hit fitted under the cap";
        } catch (const OutOfMemory& e) {
            EXPECT_EQ(buffer_named(e.what()), "ray staging") << e.what();
            EXPECT_NE(std::string(e.what()).find("test cap"), std::string::npos) << e.what();
        }
        EXPECT_THROW(gpu.any_hit(rays), OutOfMemory);
        try {
            gpu.render(camera);
            ADD_FAILURE() << "render fitted under the cap";
        } catch (const OutOfMemory& e) {
            EXPECT_EQ(buffer_named(e.what()), "face-id framebuffer") << e.what();
        }
        EXPECT_TRUE(gpu.built());
    }
    EXPECT_TRUE(same_hits(gpu.closest_hit(rays), want));
    EXPECT_EQ(gpu.any_hit(rays), cpu.any_hit(rays));
    EXPECT_EQ(bvhf_test::count_frame_differences(gpu.render(camera), cpu.render(camera), true), 0u);
}

// Overlap queries whose result outgrows the first pass's buffer (more than 8 pairs a box): every
// allocation fails once, the growth among them; the cap set so that only the growth fails; each
// time the Accel keeps its tree and, with memory back, the pairs equal the oracles exactly.
TEST(CudaOutOfMemory, OverlapPairBufferGrowthFailsCleanly) {
    BVHF_REQUIRE_GPU();
    const uint32_t n = 4000;
    const std::vector<Aabb> boxes = bvhf_test::uniform_boxes(n, 11, 40.0f);
    const std::vector<Aabb> queries = bvhf_test::random_queries(boxes, 600, 12);
    const std::vector<IdPair> want_self = bvhf_test::sweep_self_overlaps(boxes, 0.0f);
    const std::vector<IdPair> want_query = bvhf_test::brute_query_overlaps(boxes, queries, 0.0f);
    ASSERT_GT(want_self.size(), 8u * n) << "the first pass must be too small";
    ASSERT_GT(want_query.size(), 8u * queries.size()) << "the first pass must be too small";
    for (const BuildOptions& o : {builder(Builder::lbvh, MortonBits::bits30), builder(Builder::hploc, MortonBits::bits63)}) {
        const std::string label = bvhf_test::builder_label(o);
        const auto setup = [&] {
            auto a = std::make_unique<Accel>(Device::cuda());
            a->build_boxes(boxes_view(boxes), o);
            return a;
        };
        const std::vector<std::string> self = fail_each_allocation(
            setup, [&](Accel& a) { a.self_overlaps(); },
            [&](Accel& a, const std::string&, const std::string& message) {
                ASSERT_TRUE(a.built()) << label << ": " << message;
                EXPECT_TRUE(bvhf_test::matches(a.self_overlaps(), want_self)) << label << ": after " << message;
            });
        const std::vector<std::string> query = fail_each_allocation(
            setup, [&](Accel& a) { a.query_overlaps(boxes_view(queries)); },
            [&](Accel& a, const std::string&, const std::string& message) {
                ASSERT_TRUE(a.built()) << label << ": " << message;
                EXPECT_TRUE(bvhf_test::matches(a.query_overlaps(boxes_view(queries)), want_query)) << label << ": after " << message;
            });
        // Pairs: the first pass, the growth, the sort's second buffer.
        for (const std::vector<std::string>* names : {&self, &query}) {
            EXPECT_GE(std::count(names->begin(), names->end(), std::string("overlap pairs")), 3) << joined(*names);
            EXPECT_TRUE(contains(*names, "overlap sort workspace")) << joined(*names);
        }
        EXPECT_TRUE(contains(query, "overlap query boxes")) << joined(query);

        // Room for the first pass (topology and 8 keys a box) but not for the exact count.
        std::unique_ptr<Accel> a = setup();
        const size_t first_pass = size_t(2 * n) * 4 + size_t(n) * 4 + 8 + size_t(8 * n) * 8;
        {
            AllocationCap cap(held_bytes() + first_pass + 4096);
            try {
                a->self_overlaps();
                ADD_FAILURE() << label << ": self_overlaps fitted under the cap";
            } catch (const OutOfMemory& e) {
                EXPECT_EQ(buffer_named(e.what()), "overlap pairs") << e.what();
            }
        }
        EXPECT_TRUE(bvhf_test::matches(a->self_overlaps(), want_self)) << label << ": after the growth failed";
        EXPECT_TRUE(bvhf_test::matches(a->query_overlaps(boxes_view(queries)), want_query)) << label;
    }
}

// The accounting the cap and the leak test rely on: memory_bytes() is every buffer an Accel holds,
// a construction over the cap throws too, and nothing is held once the Accels are gone.
TEST(CudaOutOfMemory, TheBackendHoldsNothingOnceItsAccelsAreGone) {
    BVHF_REQUIRE_GPU();
    const cuda::AllocationCounts before = cuda::allocation_counts();
    {
        Accel a(Device::cuda()), b(Device::cuda());
        a.build(bvhf_test::random_soup(5000, 13));
        b.build_boxes(boxes_view(bvhf_test::uniform_boxes(3000, 14)));
        EXPECT_GT(cuda::allocation_counts().bytes, before.bytes);
        EXPECT_EQ(cuda::allocation_counts().bytes - before.bytes, a.memory_bytes() + b.memory_bytes())
            << "memory_bytes() counts every buffer the backend holds";
        {
            AllocationCap cap(0);
            EXPECT_THROW(Accel{Device::cuda()}, OutOfMemory) << "construction allocates too";
        }
    }
    EXPECT_EQ(cuda::allocation_counts().bytes, before.bytes);
    EXPECT_EQ(cuda::allocation_counts().buffers, before.buffers);
    EXPECT_EQ(cuda::allocation_counts().handles, before.handles) << "streams, events and pinned words";
}

namespace {

/// The process's resident set (/proc/self/statm), in bytes.
size_t resident_bytes() {
    std::ifstream statm("/proc/self/statm");
    size_t pages = 0, resident = 0;
    statm >> pages >> resident;
    return resident * 4096;
}

/// Bytes of the C heap in use (mallinfo2), or 0 where glibc has none.
size_t heap_bytes() {
#if defined(__GLIBC__) && (__GLIBC__ > 2 || (__GLIBC__ == 2 && __GLIBC_MINOR__ >= 33))
    const struct mallinfo2 m = mallinfo2();
    return m.uordblks + m.hblkhd;
#else
    return 0;
#endif
}

struct MemoryState {
    cuda::AllocationCounts backend;
    size_t device_free, resident, heap;
};

MemoryState memory_state() {
    return {cuda::allocation_counts(), cuda::device_free_memory_for_testing(0), resident_bytes(), heap_bytes()};
}

double mib(double bytes) { return bytes / 1048576.0; }

/// What a cycle may leave behind over 1,000 cycles. Any buffer and CUDA handle (stream, event,
/// pinned words) the backend allocates is counted exactly; device memory outside that count within 8 MiB (the scene's smallest per-triangle
/// buffer, 12 KiB, leaked per cycle makes 11.7 MiB); the heap within 1 MiB (one leaked backend
/// object or result vector per cycle is over 2 MiB); the resident set within 16 MiB.
void expect_no_leak(const MemoryState& before, const MemoryState& after, const std::string& what) {
    EXPECT_EQ(after.backend.buffers, before.backend.buffers) << what << ": device buffers";
    EXPECT_EQ(after.backend.bytes, before.backend.bytes) << what << ": device bytes held";
    EXPECT_EQ(after.backend.handles, before.backend.handles) << what << ": streams, events and pinned words";
    const double device_lost = double(before.device_free) - double(after.device_free);
    EXPECT_LT(device_lost, 8.0 * 1048576) << what << ": " << mib(device_lost) << " MiB of device memory gone";
    const double heap_grew = double(after.heap) - double(before.heap);
    EXPECT_LT(heap_grew, 1.0 * 1048576) << what << ": the heap grew by " << mib(heap_grew) << " MiB";
    const double rss_grew = double(after.resident) - double(before.resident);
    EXPECT_LT(rss_grew, 16.0 * 1048576) << what << ": the resident set grew by " << mib(rss_grew) << " MiB";
    std::printf("%s: device %+.2f MiB free, heap %+.3f MiB, resident %+.2f MiB, backend %zu buffers and %zu handles\n",
                what.c_str(), -mib(device_lost), mib(heap_grew), mib(rss_grew), after.backend.buffers, after.backend.handles);
}

}  // namespace

// 1,000 cycles of build and trace, each with a new Accel, then 1,000 rebuilding the same Accel
// (alternating builders, so buffers are reused and regrown), then 1,000 failed ones (construction
// and build running out of memory): nothing stays behind on the device or the host.
TEST(CudaLeaks, AThousandBuildAndTraceCyclesLeaveNothingBehind) {
    BVHF_REQUIRE_GPU();
    const Mesh mesh = bvhf_test::random_soup(3000, 15, 0.04f);
    const std::vector<Ray> rays = random_rays(1024, 16);
    Accel cpu(Device::cpu());
    cpu.build(mesh);
    const std::vector<Hit> want = cpu.closest_hit(rays);
    const BuildOptions options[2] = {builder(Builder::hploc, MortonBits::bits30), builder(Builder::lbvh, MortonBits::bits63)};
    const auto new_accel_cycle = [&](int k) {
        Accel a(Device::cuda());
        a.build(mesh, options[k % 2]);
        return same_hits(a.closest_hit(rays), want);
    };
    Accel same(Device::cuda());
    const auto same_accel_cycle = [&](int k) {
        same.build(mesh, options[k % 2]);
        return same_hits(same.closest_hit(rays), want);
    };
    for (int k = 0; k < 20; ++k) ASSERT_TRUE(new_accel_cycle(k) && same_accel_cycle(k)) << "warm-up " << k;

    MemoryState before = memory_state();
    for (int k = 0; k < 1000; ++k) ASSERT_TRUE(new_accel_cycle(k)) << "cycle " << k;
    expect_no_leak(before, memory_state(), "1000 new Accels");

    before = memory_state();
    for (int k = 0; k < 1000; ++k) ASSERT_TRUE(same_accel_cycle(k)) << "cycle " << k;
    expect_no_leak(before, memory_state(), "1000 rebuilds of one Accel");

    before = memory_state();
    for (int k = 0; k < 1000; ++k) {
        InjectedFailure inject(k % 2 ? 0 : 8);  // the constructor's first buffer, or one of the build's
        try {
            Accel a(Device::cuda());
            a.build(mesh, options[k % 2]);
            ADD_FAILURE() << "cycle " << k << " did not run out of memory";
            break;
        } catch (const OutOfMemory&) {
        }
    }
    expect_no_leak(before, memory_state(), "1000 failed constructions and builds");
    EXPECT_TRUE(same_hits(same.closest_hit(rays), want));
}
