// Shared helpers of the test suite: where the shared meshes are, scratch folders.
#pragma once

#include <gtest/gtest.h>

#include <string>
#include <vector>

// The suite tests the library from the inside too: the public API, the tools, and the internal
// layers (core, the CPU backend's algorithms, the backends behind Accel).
#include "accel/backend.h"
#include "bvhforge/accel.h"
#include "bvhforge/render.h"
#include "bvhforge/tools/camera_io.h"
#include "bvhforge/tools/image.h"
#include "bvhforge/tools/mesh_io.h"
#include "bvhforge/tools/scene.h"
#include "core/tree.h"
#include "cpu/builders_cpu.h"
#include "cpu/overlap_cpu.h"
#include "cpu/query_cpu.h"
#include "cpu/render_cpu.h"
#include "accel/tree_report.h"
#include "cpu/wide_cpu.h"

namespace bvhf_test {

/// The shared data folder: $BVHF_SHARED_DIR if set, else ../shared beside the checkout.
std::string shared_dir();

/// Absolute path of a file under the shared folder, or "" when it is not there.
std::string shared_file(const std::string& relative);

/// A fresh empty folder under the system temp dir, unique per call.
std::string scratch_dir(const std::string& tag);

/// Path of a file in tests/data.
std::string test_data(const std::string& relative);

/// Writes bytes to a file (creating it), for corpora built inside tests.
void write_file(const std::string& path, const std::string& bytes);

/// Pixels whose face id or hit distance differ between two frames of one size (and, with `ao`,
/// whose AO value differs), compared bit for bit.
size_t count_frame_differences(const bvhforge::Frame& a, const bvhforge::Frame& b, bool ao);

/// A frame with every output on the host: normals, and with denoise the AO before the filter.
struct FullFrame {
    bvhforge::Frame frame;
    std::vector<bvhforge::Vec3> normals;
};
FullFrame render_every_output(bvhforge::Accel& accel, const bvhforge::Camera& camera, const bvhforge::RenderOptions& options);

/// The devices of this machine, for tests parameterised by device: the CPU always, CUDA device 0
/// where there is a GPU.
std::vector<bvhforge::Device> devices_under_test();
/// "cpu" or "cuda", the parameter's name in the test's name.
std::string device_name(const testing::TestParamInfo<bvhforge::Device>& info);

}  // namespace bvhf_test

/// Skips the current test, saying why, when a shared file is missing; else sets `var` to its path.
#define BVHF_SHARED_OR_SKIP(var, relative)                                                   \
    const std::string var = ::bvhf_test::shared_file(relative);                             \
    if (var.empty()) {                                                                       \
        GTEST_SKIP() << "shared data not found: " << (relative) << " under "                 \
                     << ::bvhf_test::shared_dir() << " (set BVHF_SHARED_DIR)";               \
    }

/// Skips the current test, saying why, where no usable GPU is present (CPU-only builds, CI).
#define BVHF_REQUIRE_GPU()                                                 \
    do {                                                                   \
        std::string why;                                                   \
        if (!::bvhforge::cuda_available(&why)) GTEST_SKIP() << "no GPU: " << why; \
    } while (0)
