// Regression guards on tree quality over real meshes (issue 4): SAH costs computed exactly from
// the built trees, so the numbers are deterministic and the bounds are measured margins, not
// timings. H-PLOC must beat LBVH on Sponza and San Francisco, and with collapsed leaves stay
// within 1.10x of the binned-SAH tree (the same leaf rule, at most 8 triangles); the cubic Morton
// layout, H-PLOC's default, must keep its gain over the course layout on San Francisco.
#include <gtest/gtest.h>

#include "cpu/wide_cpu.h"
#include "support/test_support.h"

using namespace bvhforge;

namespace {

struct Costs {
    double binary = 0, collapsed = 0;
};

Costs costs(const Mesh& mesh, Builder builder, MortonLayout layout = MortonLayout::automatic) {
    BuildOptions o;
    o.builder = builder;
    o.morton_layout = layout;
    const Bvh bvh = build_bvh_cpu(mesh, o);
    return {bvh_stats(bvh).sah_cost, bvh_stats(collapse_leaves(bvh, o.max_leaf_size)).sah_cost};
}

void check_quality(const char* name, const char* relative) {
    BVHF_SHARED_OR_SKIP(path, relative);
    const Mesh mesh = load_mesh(path);
    const Costs lbvh = costs(mesh, Builder::lbvh), hploc = costs(mesh, Builder::hploc), sah = costs(mesh, Builder::sah);
    EXPECT_LT(hploc.binary, lbvh.binary) << name;
    EXPECT_LT(hploc.collapsed, 1.10 * sah.collapsed) << name << ": H-PLOC " << hploc.collapsed << " vs SAH " << sah.collapsed;
    ::testing::Test::RecordProperty(std::string(name) + "_hploc_over_sah_x1000", int(1000 * hploc.collapsed / sah.collapsed));
}

}  // namespace

TEST(Quality, SponzaHplocBeatsLbvhAndNearsSah) { check_quality("sponza", "data/meshes/architectural/dabrovic-sponza.ply"); }

TEST(Quality, SanFranciscoHplocBeatsLbvhAndNearsSah) {
    check_quality("sanfrancisco", "data/meshes/architectural/sionna-san-francisco.ply");
}

TEST(Quality, CubicLayoutKeepsItsGainOnSanFrancisco) {
    // Measured (2026-12-14): collapsed SAH 54.8 with the course layout, 45.0 with the cubic one
    // (binary 57.2 and 48.5).
    BVHF_SHARED_OR_SKIP(path, "data/meshes/architectural/sionna-san-francisco.ply");
    const Mesh mesh = load_mesh(path);
    const Costs course = costs(mesh, Builder::hploc, MortonLayout::course);
    const Costs cubic = costs(mesh, Builder::hploc, MortonLayout::cubic);
    EXPECT_LT(cubic.collapsed, 0.9 * course.collapsed);
    EXPECT_LT(cubic.binary, 0.95 * course.binary);
}
