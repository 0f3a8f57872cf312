// AO beyond the course's frame (issue 17) on every device present: sample passes whose first is the
// course's LCG stream, frames that accumulate to the frame of all their samples, the AO radius
// against the answer of a floor under a ceiling, and the denoiser against a double-precision
// filter written here from the papers' formulas, and against the exact answers of constant AO,
// creases and depth gaps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <set>

#include "bvhforge/accel.h"
#include "bvhforge/error.h"
#include "core/ao.h"
#include "core/denoise.h"
#include "core/math/vec.h"
#include "support/test_support.h"

using namespace bvhforge;
using bvhf_test::device_name;
using bvhf_test::devices_under_test;

namespace {

/// Appends the quad (a, b, c, d), counter-clockwise, as two triangles.
void add_quad(Mesh& m, Vec3 a, Vec3 b, Vec3 c, Vec3 d) {
    const uint32_t k = static_cast<uint32_t>(m.vertices.size());
    m.vertices.insert(m.vertices.end(), {a, b, c, d});
    m.triangles.push_back({k, k + 1, k + 2});
    m.triangles.push_back({k, k + 2, k + 3});
}

/// A floor of n x n quads on [0, 1]^2 at z = 0, a box on it and a wall along x = 0: contact
/// shadows, creases and depth gaps.
Mesh room(uint32_t n = 24) {
    Mesh m;
    m.name = "room";
    for (uint32_t j = 0; j < n; ++j) {
        for (uint32_t i = 0; i < n; ++i) {
            const float x0 = float(i) / n, x1 = float(i + 1) / n, y0 = float(j) / n, y1 = float(j + 1) / n;
            add_quad(m, {x0, y0, 0}, {x1, y0, 0}, {x1, y1, 0}, {x0, y1, 0});
        }
    }
    const float lo = 0.4f, hi = 0.7f, h = 0.3f;
    add_quad(m, {lo, lo, h}, {hi, lo, h}, {hi, hi, h}, {lo, hi, h});
    add_quad(m, {lo, lo, 0}, {hi, lo, 0}, {hi, lo, h}, {lo, lo, h});
    add_quad(m, {hi, lo, 0}, {hi, hi, 0}, {hi, hi, h}, {hi, lo, h});
    add_quad(m, {hi, hi, 0}, {lo, hi, 0}, {lo, hi, h}, {hi, hi, h});
    add_quad(m, {lo, hi, 0}, {lo, lo, 0}, {lo, lo, h}, {lo, hi, h});
    add_quad(m, {0, 0, 0}, {0, 1, 0}, {0, 1, 0.6f}, {0, 0, 0.6f});
    return m;
}

Camera room_camera(uint32_t width = 96, uint32_t height = 72) {
    LookAt look;
    look.eye = {1.3f, 1.1f, 0.9f};
    look.target = {0.4f, 0.5f, 0.1f};
    look.up = {0, 0, 1};
    return camera_from_look_at(look, width, height);
}

/// The course's LCG, written out again: the reference for the first pass.
float course_lcg(uint32_t& s) {
    s = s * 1664525u + 1013904223u;
    return float(s >> 8) / 16777216.0f;
}

class AoOn : public testing::TestWithParam<Device> {};

}  // namespace

TEST(AoSamples, TheFirstPassIsTheCoursesLcgStreamAndLaterPassesRestart) {
    const core::AoFrame f = core::ao_frame(Vec3{0, 0, 2}, Vec3{0, 0, -1}, 2.0f, Vec3{0, 0, 0}, Vec3{1, 0, 0}, Vec3{0, 1, 0});
    for (uint32_t seed : {1u, 0x9E3779B9u, 12345678u}) {
        uint32_t s = seed;
        for (uint32_t k = 0; k < 8; ++k) {
            const float u1 = course_lcg(s), u2 = course_lcg(s);
            const Vec3 want = core::ao_direction(f, u1, u2), got = core::ao_sample_direction(f, seed, k);
            EXPECT_EQ(core::float_bits(got.x), core::float_bits(want.x));
            EXPECT_EQ(core::float_bits(got.z), core::float_bits(want.z));
        }
        // Sample 8 starts pass 1 from its own seed, not from where the course's stream left off.
        const float u1 = course_lcg(s), u2 = course_lcg(s);
        const Vec3 continued = core::ao_direction(f, u1, u2), got = core::ao_sample_direction(f, seed, 8);
        EXPECT_NE(core::float_bits(got.x), core::float_bits(continued.x));
        uint32_t p = core::ao_pass_seed(seed, 1);
        const float v1 = course_lcg(p), v2 = course_lcg(p);
        EXPECT_EQ(core::float_bits(got.y), core::float_bits(core::ao_direction(f, v1, v2).y));
    }
}

TEST(AoSamples, PassSeedsOfNeighbouringPixelsAndPassesAreDistinct) {
    std::set<uint32_t> seeds;
    uint64_t total = 0;
    for (uint32_t pixel = 0; pixel < 1024; ++pixel) {
        for (uint32_t pass = 0; pass < 64; ++pass) {
            seeds.insert(core::ao_pass_seed(core::ao_seed(pixel, 1.5f), pass));
            ++total;
        }
    }
    // 65,536 draws of 2^32 values collide about half a time by chance.
    EXPECT_GE(seeds.size(), total - 4);
}

TEST_P(AoOn, AccumulatedFramesEqualOneFrameOfAllTheirSamples) {
    const Mesh mesh = room();
    Accel accel(GetParam());
    accel.build(mesh);
    const Camera camera = room_camera();
    AoAccumulation acc;
    for (uint32_t first : {0u, 8u, 16u}) {
        RenderOptions o;
        o.ao_samples = 8;
        o.ao_first_sample = first;
        acc.add(accel.render(camera, o), 8);
    }
    RenderOptions rest;
    rest.ao_samples = 24;
    rest.ao_first_sample = 24;
    acc.add(accel.render(camera, rest), 24);
    ASSERT_EQ(acc.samples(), 48u);
    RenderOptions all;
    all.ao_samples = 48;
    const Frame whole = accel.render(camera, all);
    const std::vector<float> mean = acc.mean(), variance = acc.variance();
    size_t partial = 0;
    for (size_t p = 0; p < mean.size(); ++p) {
        ASSERT_EQ(core::float_bits(mean[p]), core::float_bits(whole.ao[p])) << "pixel " << p;
        const double m = whole.ao[p];
        EXPECT_NEAR(variance[p], whole.face_ids[p] < 0 ? 0.0 : m * (1 - m) / 47.0, 1e-7) << "pixel " << p;
        partial += m > 0 && m < 1;
    }
    EXPECT_GT(partial, mean.size() / 4) << "the scene should have AO between 0 and 1";
    // The first 8 samples are the course's frame.
    RenderOptions course;
    EXPECT_EQ(bvhf_test::count_frame_differences(accel.render(camera, course), [&] {
                  RenderOptions first8;
                  first8.ao_samples = 8;
                  first8.ao_first_sample = 0;
                  first8.ao_radius = std::numeric_limits<float>::infinity();
                  return accel.render(camera, first8);
              }(), true),
              0u);
    Frame other = whole;
    other.face_ids[0] = 5;
    EXPECT_THROW(acc.add(other, 8), Error);
}

TEST_P(AoOn, TheRadiusBoundsTheRaysAsAFloorUnderACeilingShows) {
    // A floor at z = 0 under a ceiling at z = 1, both 40 wide: a floor point's AO ray of
    // direction z = u1 meets the ceiling at distance 1 / u1, so within radius R > 1 a fraction
    // 1 / R of the uniform hemisphere's rays are occluded; within R < 1 none. (Unit quads: the
    // course lifts AO origins by 1e-3 of the longest edge.)
    Mesh m;
    for (int y = -20; y < 20; ++y) {
        for (int x = -20; x < 20; ++x) {
            const float x0 = float(x), x1 = float(x + 1), y0 = float(y), y1 = float(y + 1);
            add_quad(m, {x0, y0, 0}, {x1, y0, 0}, {x1, y1, 0}, {x0, y1, 0});
            add_quad(m, {x0, y0, 1}, {x0, y1, 1}, {x1, y1, 1}, {x1, y0, 1});
        }
    }
    Accel accel(GetParam());
    accel.build(m);
    LookAt look;
    look.eye = {0, 0, 0.8f};
    look.target = {0.1f, 0.05f, 0};
    look.up = {0, 1, 0};
    const Camera camera = camera_from_look_at(look, 48, 48);
    for (float radius : {0.9f, 2.0f, 4.0f}) {
        RenderOptions o;
        o.ao_samples = 64;
        o.ao_radius = radius;
        const Frame f = accel.render(camera, o);
        double sum = 0;
        for (size_t p = 0; p < f.ao.size(); ++p) {
            ASSERT_EQ(f.face_ids[p] >= 0 && f.face_ids[p] % 4 < 2, true) << "every pixel sees the floor";
            if (radius < 1) {
                ASSERT_EQ(f.ao[p], 1.0f) << "pixel " << p;
            }
            sum += f.ao[p];
        }
        const double mean = sum / double(f.ao.size());
        if (radius > 1) {
            EXPECT_NEAR(mean, 1.0 / radius, 0.01) << "radius " << radius;
        }
        o.ao_samples = 8;
        const Frame tree = accel.render(camera, o);
        o.brute_force = true;
        EXPECT_EQ(bvhf_test::count_frame_differences(accel.render(camera, o), tree, true), 0u) << "radius " << radius;
    }
    RenderOptions bad;
    bad.ao_radius = 0;
    EXPECT_THROW(accel.render(camera, bad), Error);
    bad.ao_radius = std::nanf("");
    EXPECT_THROW(accel.render(camera, bad), Error);
}

TEST_P(AoOn, TheDenoisedFrameIsTheFilterOfItsNoisyFrame) {
    const Mesh mesh = room();
    Accel accel(GetParam());
    accel.build(mesh);
    const Camera camera = room_camera();
    RenderOptions o;
    const bvhf_test::FullFrame plain = bvhf_test::render_every_output(accel, camera, o);
    o.denoise.enabled = true;
    const bvhf_test::FullFrame denoised = bvhf_test::render_every_output(accel, camera, o);
    EXPECT_EQ(denoised.frame.ao_noisy, plain.frame.ao);
    EXPECT_EQ(denoised.frame.face_ids, plain.frame.face_ids);
    const std::vector<float> expected =
        denoise_ao(camera, plain.frame.face_ids, plain.frame.t, plain.normals, plain.frame.ao, 8, o.denoise);
    size_t changed = 0;
    for (size_t p = 0; p < expected.size(); ++p) {
        ASSERT_EQ(core::float_bits(denoised.frame.ao[p]), core::float_bits(expected[p])) << "pixel " << p;
        changed += expected[p] != plain.frame.ao[p];
    }
    EXPECT_GT(changed, expected.size() / 4);
    // The Frame convenience call gives the same, with the noisy AO beside it.
    const Frame f = accel.render(camera, o);
    EXPECT_EQ(f.ao, expected);
    EXPECT_EQ(f.ao_noisy, plain.frame.ao);
    o.brute_force = true;
    EXPECT_EQ(accel.render(camera, o).ao, expected);
}

TEST_P(AoOn, RenderRefusesBadAoAndDenoiseOptions) {
    const Mesh mesh = room(4);
    Accel accel(GetParam());
    accel.build(mesh);
    const Camera camera = room_camera(16, 12);
    RenderOptions o;
    o.ao_samples = kMaxAoSamples + 1;
    EXPECT_THROW(accel.render(camera, o), Error);
    o.ao_samples = 8;
    o.ao_first_sample = 0xFFFFFFFCu;
    EXPECT_THROW(accel.render(camera, o), Error);
    o.ao_first_sample = 0;
    o.denoise.enabled = true;
    o.denoise.levels = 0;
    EXPECT_THROW(accel.render(camera, o), Error);
    o.denoise.levels = 5;
    o.denoise.normal_power = 100;
    EXPECT_THROW(accel.render(camera, o), Error);
    o.denoise.normal_power = 128;
    o.denoise.sigma_ao = -1;
    EXPECT_THROW(accel.render(camera, o), Error);
    o.denoise.sigma_ao = 4;
    o.ao_samples = 0;
    EXPECT_THROW(accel.render(camera, o), Error) << "nothing to denoise";
    o.ao_samples = 8;
    o.denoise.enabled = false;
    std::vector<float> noisy(16 * 12);
    FrameOutputs out;
    out.ao_noisy = host_view(noisy.data(), noisy.size());
    EXPECT_THROW(accel.render(camera, o, out), Error) << "ao_noisy without denoise";
    std::vector<float> normals(16 * 12 * 3);
    FrameOutputs short_normals;
    short_normals.normals = host_view(normals.data(), 16 * 12);
    EXPECT_THROW(accel.render(camera, o, short_normals), Error);
}

INSTANTIATE_TEST_SUITE_P(Devices, AoOn, testing::ValuesIn(devices_under_test()), device_name);

namespace {

/// The filter of docs/conventions.md ("Denoising"), in double precision with the standard
/// library's exp and pow, written from Schied et al. 2017 (section 4.4) and Dammertz et al. 2010.
std::vector<double> reference_denoise(const Camera& cam, const std::vector<int32_t>& face, const std::vector<float>& t,
                                      const std::vector<Vec3>& normal, const std::vector<float>& ao, uint32_t samples,
                                      const DenoiseOptions& o) {
    const int w = int(cam.width), h = int(cam.height);
    const size_t n = size_t(w) * h;
    std::vector<double> mean(n), var(n), px(n), py(n), pz(n);
    for (int j = 0; j < h; ++j) {
        for (int i = 0; i < w; ++i) {
            const size_t p = size_t(j) * w + i;
            const double m = (double(ao[p]) * samples + 1) / (samples + 2.0);
            mean[p] = ao[p];
            var[p] = m * (1 - m) / samples;
            // The pixel's primary ray, as docs/conventions.md defines it.
            const double xc = (i + 0.5 - cam.cx) / cam.fx, yc = -(j + 0.5 - cam.cy) / cam.fy, zc = -1;
            double d[3];
            for (int r = 0; r < 3; ++r) d[r] = cam.rot[r] * xc + cam.rot[3 + r] * yc + cam.rot[6 + r] * zc;
            const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
            px[p] = cam.centre.x + d[0] / len * t[p];
            py[p] = cam.centre.y + d[1] / len * t[p];
            pz[p] = cam.centre.z + d[2] / len * t[p];
        }
    }
    const double b3[5] = {1 / 16.0, 1 / 4.0, 3 / 8.0, 1 / 4.0, 1 / 16.0}, g3[3] = {0.25, 0.5, 0.25};
    for (uint32_t level = 0; level < o.levels; ++level) {
        const int step = 1 << level;
        std::vector<double> next_mean = mean, next_var = var;
        for (int j = 0; j < h; ++j) {
            for (int i = 0; i < w; ++i) {
                const size_t p = size_t(j) * w + i;
                if (face[p] < 0) continue;
                double gv = 0, gw = 0;
                for (int dy = -1; dy <= 1; ++dy) {
                    for (int dx = -1; dx <= 1; ++dx) {
                        const int qi = i + dx, qj = j + dy;
                        if (qi < 0 || qj < 0 || qi >= w || qj >= h || face[size_t(qj) * w + qi] < 0) continue;
                        gv += g3[dx + 1] * g3[dy + 1] * var[size_t(qj) * w + qi];
                        gw += g3[dx + 1] * g3[dy + 1];
                    }
                }
                const double ao_scale = o.sigma_ao * std::sqrt(gv / gw) + 1e-6;
                double sw = 0, sa = 0, sv = 0;
                for (int dy = -2; dy <= 2; ++dy) {
                    for (int dx = -2; dx <= 2; ++dx) {
                        const int qi = i + dx * step, qj = j + dy * step;
                        if (qi < 0 || qj < 0 || qi >= w || qj >= h) continue;
                        const size_t q = size_t(qj) * w + qi;
                        if (face[q] < 0) continue;
                        double wt = b3[dx + 2] * b3[dy + 2];
                        if (q != p) {
                            if (face[q] != face[p]) {
                                const Vec3 a = normal[p], b = normal[q];
                                const double dn = std::max(0.0, double(a.x) * b.x + double(a.y) * b.y + double(a.z) * b.z);
                                const double plane =
                                    std::fabs(a.x * (px[q] - px[p]) + a.y * (py[q] - py[p]) + a.z * (pz[q] - pz[p]));
                                const double scale = o.sigma_plane * (t[p] / cam.fx) * step * std::sqrt(double(dx * dx + dy * dy));
                                wt *= std::pow(dn, double(o.normal_power)) * std::exp(-plane / scale);
                            }
                            wt *= std::exp(-std::fabs(mean[q] - mean[p]) / ao_scale);
                        }
                        sw += wt;
                        sa += wt * mean[q];
                        sv += wt * wt * var[q];
                    }
                }
                next_mean[p] = sa / sw;
                next_var[p] = sv / (sw * sw);
            }
        }
        mean.swap(next_mean);
        var.swap(next_var);
    }
    return mean;
}

}  // namespace

TEST(Denoiser, ExpIsWithinAFewUlpOfTheLibrarys) {
    for (float x = -79.9f; x <= 0.0f; x += 0.0137f) {
        const double want = std::exp(double(x));
        EXPECT_NEAR(core::exp_nonpositive(x), want, 4e-7 * want) << x;
    }
    EXPECT_EQ(core::exp_nonpositive(0.0f), 1.0f);
    EXPECT_EQ(core::exp_nonpositive(-100.0f), 0.0f);
    EXPECT_EQ(core::exp_nonpositive(-std::numeric_limits<float>::infinity()), 0.0f);
    EXPECT_EQ(core::exp_nonpositive(std::nanf("")), 0.0f);
}

TEST(Denoiser, EqualsADoublePrecisionFilterOfTheSameFormulas) {
    const Mesh mesh = room();
    Accel accel(Device::cpu());
    accel.build(mesh);
    const Camera camera = room_camera();
    RenderOptions o;
    const bvhf_test::FullFrame f = bvhf_test::render_every_output(accel, camera, o);
    for (uint32_t levels : {1u, 3u, 5u}) {
        DenoiseOptions d;
        d.levels = levels;
        const std::vector<float> got = denoise_ao(camera, f.frame.face_ids, f.frame.t, f.normals, f.frame.ao, 8, d);
        const std::vector<double> want = reference_denoise(camera, f.frame.face_ids, f.frame.t, f.normals, f.frame.ao, 8, d);
        double worst = 0;
        for (size_t p = 0; p < got.size(); ++p) worst = std::max(worst, std::fabs(got[p] - want[p]));
        EXPECT_LT(worst, 1e-4) << levels << " levels";
    }
}

namespace {

/// A frame of a camera looking down -z at planes z = -depth(i) facing it, with AO ao(i, j).
struct PlaneFrame {
    Camera camera;
    std::vector<int32_t> face;
    std::vector<float> t, ao;
    std::vector<Vec3> normal;
};

template <class Depth, class Face, class Ao>
PlaneFrame plane_frame(Depth depth, Face face_of, Ao ao_of) {
    PlaneFrame f;
    LookAt look;
    look.eye = {0, 0, 0};
    look.target = {0, 0, -1};
    f.camera = camera_from_look_at(look, 48, 32);
    for (uint32_t j = 0; j < 32; ++j) {
        for (uint32_t i = 0; i < 48; ++i) {
            const Vec3 d = core::primary_ray_direction(f.camera, i, j);
            f.face.push_back(face_of(i, j));
            f.t.push_back(f.face.back() < 0 ? std::numeric_limits<float>::infinity() : depth(i) / -d.z);
            f.ao.push_back(f.face.back() < 0 ? 1.0f : ao_of(i, j));
            f.normal.push_back(f.face.back() < 0 ? Vec3{0, 0, 0} : Vec3{0, 0, 1});
        }
    }
    return f;
}

}  // namespace

TEST(Denoiser, KeepsConstantAoAndTheBackground) {
    const PlaneFrame f = plane_frame([](uint32_t) { return 2.0f; }, [](uint32_t i, uint32_t j) { return (i + j) % 7 == 0 ? -1 : int32_t(i / 4); },
                                     [](uint32_t, uint32_t) { return 0.375f; });
    const std::vector<float> out = denoise_ao(f.camera, f.face, f.t, f.normal, f.ao, 8);
    for (size_t p = 0; p < out.size(); ++p) {
        if (f.face[p] < 0) ASSERT_EQ(out[p], 1.0f);
        else ASSERT_NEAR(out[p], 0.375f, 1e-6f) << p;
    }
}

TEST(Denoiser, DoesNotBleedAcrossCreasesOrDepthGaps) {
    // A crease: the right half's normal is perpendicular to the left's, so its taps weigh 0.
    PlaneFrame crease = plane_frame([](uint32_t) { return 2.0f; }, [](uint32_t i, uint32_t) { return int32_t(i < 24 ? 0 : 1); },
                                    [](uint32_t i, uint32_t) { return i < 24 ? 0.0f : 1.0f; });
    for (size_t p = 0; p < crease.face.size(); ++p) {
        if (crease.face[p] == 1) crease.normal[p] = Vec3{1, 0, 0};
    }
    std::vector<float> out = denoise_ao(crease.camera, crease.face, crease.t, crease.normal, crease.ao, 8);
    for (size_t p = 0; p < out.size(); ++p) ASSERT_EQ(out[p], crease.ao[p]) << p;
    // A depth gap: parallel planes at depth 1 and 400, far beyond the plane tolerance of any tap.
    const PlaneFrame gap = plane_frame([](uint32_t i) { return i < 24 ? 1.0f : 400.0f; },
                                       [](uint32_t i, uint32_t) { return int32_t(i < 24 ? 0 : 1); },
                                       [](uint32_t i, uint32_t) { return i < 24 ? 0.0f : 1.0f; });
    out = denoise_ao(gap.camera, gap.face, gap.t, gap.normal, gap.ao, 8);
    for (size_t p = 0; p < out.size(); ++p) ASSERT_NEAR(out[p], gap.ao[p], 1e-6f) << p;
}

TEST(Denoiser, RemovesMostOfTheNoiseOfEightSamples) {
    // One plane of true AO 0.5, each pixel's AO the mean of 8 Bernoulli draws.
    std::mt19937 rng(11);
    std::binomial_distribution<int> draws(8, 0.5);
    const PlaneFrame f = plane_frame([](uint32_t) { return 3.0f; }, [](uint32_t i, uint32_t j) { return int32_t(j * 48 + i); },
                                     [&](uint32_t, uint32_t) { return draws(rng) / 8.0f; });
    const std::vector<float> out = denoise_ao(f.camera, f.face, f.t, f.normal, f.ao, 8);
    double noisy = 0, clean = 0;
    for (size_t p = 0; p < out.size(); ++p) {
        noisy += (f.ao[p] - 0.5) * (f.ao[p] - 0.5);
        clean += (out[p] - 0.5) * (out[p] - 0.5);
    }
    EXPECT_LT(clean, noisy / 10) << "mean squared error " << noisy / out.size() << " -> " << clean / out.size();
}

TEST(Denoiser, RefusesArraysOfAnotherSize) {
    const PlaneFrame f = plane_frame([](uint32_t) { return 2.0f; }, [](uint32_t, uint32_t) { return 0; },
                                     [](uint32_t, uint32_t) { return 0.5f; });
    std::vector<float> short_ao(f.ao.begin(), f.ao.end() - 1);
    EXPECT_THROW(denoise_ao(f.camera, f.face, f.t, f.normal, short_ao, 8), Error);
    EXPECT_THROW(denoise_ao(f.camera, f.face, f.t, f.normal, f.ao, 0), Error);
}
