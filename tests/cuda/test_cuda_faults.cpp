// A kernel that faults on the GPU surfaces as an Error naming the kernel, also when the fault is
// only detected later, by another call. The faults are real (a tree whose root points 128 GiB past
// its nodes; a store to an unmapped address), provoked through the backend's test hooks
// (accel/backend.h). A fault leaves the process's CUDA context unusable, so each one runs in a
// death test: a fresh process of its own (the "threadsafe" style re-executes this binary), whose
// exit code and stderr the test checks. Skips, saying so, where no GPU is present.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <functional>
#include <random>
#include <vector>

#include "bvhforge/error.h"
#include "core/math/vec.h"
#include "support/synthetic.h"
#include "support/test_support.h"

using namespace bvhforge;

// gtest 1.12 spells flag writes GTEST_FLAG_SET; older releases assign the flag itself.
#ifdef GTEST_FLAG_SET
#define BVHF_THREADSAFE_DEATH_TESTS() GTEST_FLAG_SET(death_test_style, "threadsafe")
#else
#define BVHF_THREADSAFE_DEATH_TESTS() (::testing::GTEST_FLAG(death_test_style) = "threadsafe")
#endif

namespace {

constexpr int kReported = 3;  // the call threw bvhforge::Error, printed after "reported: "

/// Runs `provoke` (which must not throw), then `observe`; exits kReported with the Error that
/// `observe` throws on stderr, 2 if `provoke` threw, 4 if nothing was reported.
[[noreturn]] void provoke_and_report(const std::function<void()>& provoke, const std::function<void()>& observe) {
    try {
        provoke();
    } catch (const std::exception& e) {
        std::fprintf(stderr, "provoking the fault threw: %s\n", e.what());
        std::fflush(stderr);
        std::_Exit(2);
    }
    try {
        observe();
    } catch (const Error& e) {
        std::fprintf(stderr, "reported: %s\n", e.what());
        std::fflush(stderr);
        std::_Exit(kReported);
    }
    std::fprintf(stderr, "no error was reported\n");
    std::fflush(stderr);
    std::_Exit(4);
}

std::vector<Ray> rays_at_the_scene(uint32_t n) {
    std::mt19937 rng(1);
    std::uniform_real_distribution<float> in(0.2f, 0.8f);
    std::vector<Ray> rays;
    for (uint32_t k = 0; k < n; ++k) {
        const Vec3 o{0.5f, 0.5f, 3.0f};
        rays.push_back(Ray{o, 0.0f, core::normalize(Vec3{in(rng), in(rng), 0.5f} - o), 1e30f});
    }
    return rays;
}

BuildOptions lbvh() {
    BuildOptions o;
    o.builder = Builder::lbvh;
    return o;
}

}  // namespace

// The corrupted tree faults inside the closest-hit kernel; the launch itself reports nothing, the
// copy of the results back does, naming closest_hit.
TEST(CudaFaultDeathTest, AFaultInATraversalNamesTheQueryKernel) {
    BVHF_REQUIRE_GPU();
    BVHF_THREADSAFE_DEATH_TESTS();
    const Mesh mesh = bvhf_test::random_soup(5000, 1, 0.05f);
    EXPECT_EXIT(
        {
            Accel accel(Device::cuda());
            provoke_and_report(
                [&] {
                    accel.build(mesh, lbvh());
                    cuda::corrupt_tree_for_testing(accel.backend());
                },
                [&] { accel.closest_hit(rays_at_the_scene(4096)); });
        },
        ::testing::ExitedWithCode(kReported), "reported: CUDA .*cudaErrorIllegalAddress.*a kernel faulted.*closest_hit");
}

// The same tree rendered: the frame kernel is named.
TEST(CudaFaultDeathTest, AFaultInAFrameNamesTheFrameKernel) {
    BVHF_REQUIRE_GPU();
    BVHF_THREADSAFE_DEATH_TESTS();
    const Mesh mesh = bvhf_test::random_soup(5000, 2, 0.05f);
    EXPECT_EXIT(
        {
            Accel accel(Device::cuda());
            provoke_and_report(
                [&] {
                    accel.build(mesh, lbvh());
                    cuda::corrupt_tree_for_testing(accel.backend());
                },
                [&] {
                    LookAt look;
                    look.eye = {0.5f, 0.5f, 3.0f};
                    look.target = {0.5f, 0.5f, 0.5f};
                    accel.render(camera_from_look_at(look, 128, 128));
                });
        },
        ::testing::ExitedWithCode(kReported), "reported: CUDA .*cudaErrorIllegalAddress.*a kernel faulted.*frame \\(stream");
}

// A fault launched and never waited for, then a rebuild (which enqueues its whole build without
// waiting) and a synchronize: whichever call sees the fault names the faulting kernel among those
// launched since the stream last completed.
TEST(CudaFaultDeathTest, AFaultSeenByALaterCallStillNamesItsKernel) {
    BVHF_REQUIRE_GPU();
    BVHF_THREADSAFE_DEATH_TESTS();
    const Mesh mesh = bvhf_test::random_soup(5000, 3, 0.05f);
    EXPECT_EXIT(
        {
            Accel accel(Device::cuda());
            provoke_and_report(
                [&] {
                    accel.build(mesh, lbvh());
                    accel.synchronize();
                    cuda::launch_faulting_kernel_for_testing(accel.backend());
                },
                [&] {
                    accel.rebuild();
                    accel.synchronize();
                });
        },
        ::testing::ExitedWithCode(kReported), "reported: CUDA .*cudaErrorIllegalAddress.*a kernel faulted.*fault_for_testing");
}

// With BVHF_CUDA_SYNC=1 every launch is waited for, so the fault is reported at its own launch.
TEST(CudaFaultDeathTest, WithSyncEveryLaunchTheFaultIsReportedAtItsLaunch) {
    BVHF_REQUIRE_GPU();
    BVHF_THREADSAFE_DEATH_TESTS();
    const Mesh mesh = bvhf_test::random_soup(5000, 4, 0.05f);
    EXPECT_EXIT(
        {
            setenv("BVHF_CUDA_SYNC", "1", 1);  // read at the first launch, which is in here
            Accel accel(Device::cuda());
            provoke_and_report(
                [&] { accel.build(mesh, lbvh()); },
                [&] { cuda::launch_faulting_kernel_for_testing(accel.backend()); });
        },
        ::testing::ExitedWithCode(kReported), "reported: CUDA kernel fault_for_testing failed: cudaErrorIllegalAddress");
}
