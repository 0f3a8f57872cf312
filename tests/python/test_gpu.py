"""bvhforge on the GPU from Python: PyTorch, CuPy and JAX arrays used in place, results left on the
device in the caller's framework, work ordered on the caller's stream, refit against a fresh build,
every result checked against the CPU. Skips where there is no GPU (or no framework)."""

from __future__ import annotations

import numpy as np
import pytest

import bvhforge
from conftest import grid_mesh, random_rays

pytestmark = pytest.mark.skipif(not bvhforge.cuda_available(), reason="no GPU: " + bvhforge._core.cuda_available()[1])


def cpu_hits(v, f, o, d, **kw):
    return bvhforge.Accel(np.asarray(v), np.asarray(f), device="cpu").closest_hit(np.asarray(o), np.asarray(d), **kw)


def assert_same(gpu, cpu):
    for name, g, c in zip(("t", "prim", "u", "v"), gpu, cpu):
        g = g.cpu().numpy() if hasattr(g, "cpu") else (g.get() if hasattr(g, "get") else np.asarray(g))
        assert np.array_equal(g, np.asarray(c)), name


@pytest.fixture(scope="module")
def torch():
    return pytest.importorskip("torch")


def test_torch_cuda_tensors_in_torch_cuda_tensors_out(torch):
    v, f = grid_mesh(80, 60)
    o, d = random_rays(20000, 1)
    tv, tf = torch.from_numpy(v).cuda(), torch.from_numpy(f).cuda()
    to, td = torch.from_numpy(o).cuda(), torch.from_numpy(d).cuda()
    accel = bvhforge.Accel(tv, tf)
    assert accel.device == "cuda:0"
    hits = accel.closest_hit(to, td)
    for x in hits:
        assert isinstance(x, torch.Tensor) and x.is_cuda and x.device == to.device
    assert hits.prim.dtype == torch.int32 and hits.t.dtype == torch.float32
    assert_same(hits, cpu_hits(v, f, o, d))
    occ = accel.any_hit(to, td)
    assert occ.is_cuda and occ.dtype == torch.bool and torch.equal(occ, hits.prim >= 0)


def test_results_written_over_an_earlier_call_stay_on_the_device(torch):
    v, f = grid_mesh(40, 40)
    o, d = random_rays(5000, 9)
    accel = bvhforge.Accel(torch.from_numpy(v).cuda(), torch.from_numpy(f).cuda())
    hits = accel.closest_hit(torch.from_numpy(o).cuda(), torch.from_numpy(d).cuda())
    o2, d2 = random_rays(5000, 10)
    ptr = hits.t.data_ptr()
    again = accel.closest_hit(torch.from_numpy(o2).cuda(), torch.from_numpy(d2).cuda(), out=hits)
    assert again is hits and hits.t.data_ptr() == ptr
    assert_same(hits, cpu_hits(v, f, o2, d2))


def test_objects_with_only_the_cuda_array_interface(torch):
    class Interface:  # what Numba's device arrays and other libraries expose
        def __init__(self, t):
            self.t = t
            self.__cuda_array_interface__ = t.__cuda_array_interface__

    v, f = grid_mesh(30, 30)
    o, d = random_rays(3000, 11)
    tv, tf = torch.from_numpy(v).cuda(), torch.from_numpy(f).cuda()
    to, td = torch.from_numpy(o).cuda(), torch.from_numpy(d).cuda()
    accel = bvhforge.Accel(Interface(tv), Interface(tf), device="cuda:0")
    hits = accel.closest_hit(Interface(to), Interface(td))
    torch.cuda.synchronize()
    assert_same(hits, cpu_hits(v, f, o, d))


def test_strided_float64_tensors_and_per_ray_limits(torch):
    v, f = grid_mesh(40, 40)
    o, d = random_rays(5000, 2)
    tv = torch.from_numpy(v).double().cuda().t().contiguous().t()  # column-major float64
    tf = torch.from_numpy(f).long().cuda()
    to = torch.from_numpy(np.repeat(o, 2, axis=1)).cuda()[:, ::2]  # every other column
    td = torch.from_numpy(d).double().cuda()
    tmax = torch.full((len(o),), 0.6, device="cuda")
    accel = bvhforge.Accel(tv, tf, builder="lbvh")
    assert_same(accel.closest_hit(to, td, 0.0, tmax), cpu_hits(v, f, o, d, tmax=0.6))


def test_calls_are_enqueued_on_the_current_stream_without_waiting(torch):
    v, f = grid_mesh(60, 60)
    o, d = random_rays(100000, 3)
    accel = bvhforge.Accel(torch.from_numpy(v).cuda(), torch.from_numpy(f).cuda())
    expected = cpu_hits(v, f, o, d)
    stream = torch.cuda.Stream()
    origins = torch.zeros((len(o), 3), device="cuda")
    directions = torch.from_numpy(d).cuda()
    torch.cuda.synchronize()
    with torch.cuda.stream(stream):
        torch.cuda._sleep(200_000_000)  # ~0.1 s of GPU time ahead of the copy the query depends on
        origins.copy_(torch.from_numpy(o).cuda(non_blocking=True))
        done = torch.cuda.Event()
        hits = accel.closest_hit(origins, directions)  # on `stream`: after the sleep and the copy
        done.record(stream)
        assert not done.query(), "the call waited for the GPU"
        t2 = hits.t * 2  # consumed on the same stream, in order
    stream.synchronize()
    assert_same(hits, expected)
    assert torch.equal(t2, hits.t * 2)
    # An explicit stream= argument, from outside any stream context.
    other = torch.cuda.Stream()
    with torch.cuda.stream(other):
        origins2 = torch.from_numpy(o).cuda()
    hits2 = accel.closest_hit(origins2, directions, stream=other)
    other.synchronize()
    assert_same(hits2, expected)


def test_refit_on_the_gpu_equals_a_fresh_build(torch):
    v0, f = grid_mesh(100, 80)
    o, d = random_rays(20000, 4)
    tf = torch.from_numpy(f).cuda()
    for builder in ("lbvh", "hploc"):
        accel = bvhforge.Accel(torch.from_numpy(v0).cuda(), tf, builder=builder)
        built = accel.download_tree()
        report = accel.refit(torch.from_numpy(v0).cuda())
        assert all(np.array_equal(a, b) for a, b in zip(accel.download_tree()[:3], built[:3]))
        assert report.degradation == pytest.approx(1.0, rel=1e-12)
        for phase in (0.7, 2.0):
            v1, _ = grid_mesh(100, 80, phase)
            tv1 = torch.from_numpy(v1).cuda()
            accel.refit(tv1)
            accel.validate()
            hits = accel.closest_hit(torch.from_numpy(o).cuda(), torch.from_numpy(d).cuda())
            assert_same(hits, cpu_hits(v1, f, o, d))
            # The CPU refit of the same tree gives the same boxes, bit for bit.
            cpu = bvhforge.Accel(v0, f, device="cpu", builder=builder)
            cpu.refit(v1)
            assert all(np.array_equal(a, b) for a, b in zip(accel.download_tree()[:3], cpu.download_tree()[:3]))
        fresh = bvhforge.Accel(tv1, tf, builder=builder)
        accel.rebuild()
        assert all(np.array_equal(a, b) for a, b in zip(accel.download_tree()[:3], fresh.download_tree()[:3]))


def test_bad_device_input_raises_and_the_accel_stays_usable(torch):
    v, f = grid_mesh(30, 30)
    o, d = random_rays(2000, 5)
    tv, tf = torch.from_numpy(v).cuda(), torch.from_numpy(f).cuda()
    accel = bvhforge.Accel(tv, tf)
    before = accel.closest_hit(torch.from_numpy(o).cuda(), torch.from_numpy(d).cuda())
    bad = tv.clone()
    bad[12, 2] = float("nan")
    with pytest.raises(bvhforge.Error, match=r"vertices: row 12 .*nan"):
        accel.build(bad, tf)
    bad_f = tf.clone()
    bad_f[7, 1] = 10**6
    with pytest.raises(bvhforge.Error, match=r"indices: triangle 7 .*1000000"):
        accel.build(tv, bad_f)
    with pytest.raises(bvhforge.Error, match="vertices: 3 rows"):
        accel.refit(tv[:3])
    cpu_accel = bvhforge.Accel(v, f, device="cpu")
    with pytest.raises(bvhforge.Error, match="on the CPU"):
        cpu_accel.closest_hit(torch.from_numpy(o).cuda(), torch.from_numpy(d).cuda())
    after = accel.closest_hit(torch.from_numpy(o).cuda(), torch.from_numpy(d).cuda())
    assert all(torch.equal(a, b) for a, b in zip(before, after))


def test_numpy_arrays_on_a_gpu_accel_are_staged_and_come_back_as_numpy(torch):
    v, f = grid_mesh(30, 30)
    o, d = random_rays(3000, 6)
    accel = bvhforge.Accel(v, f, device="cuda")
    hits = accel.closest_hit(o, d)
    assert isinstance(hits.t, np.ndarray)
    assert_same(hits, cpu_hits(v, f, o, d))
    frame = accel.render(bvhforge.look_at((0.5, -0.6, 0.8), (0.5, 0.5, 0.0), (0, 0, 1), width=80, height=60))
    cpu_frame = bvhforge.Accel(v, f).render(bvhforge.look_at((0.5, -0.6, 0.8), (0.5, 0.5, 0.0), (0, 0, 1), width=80, height=60))
    assert np.array_equal(frame.face_ids, cpu_frame.face_ids) and np.array_equal(frame.ao, cpu_frame.ao)
    torch_frame = accel.render(bvhforge.look_at((0.5, -0.6, 0.8), (0.5, 0.5, 0.0), (0, 0, 1), width=80, height=60),
                               like=torch.empty(0, device="cuda"))
    assert torch_frame.ao.is_cuda and np.array_equal(torch_frame.ao.cpu().numpy(), cpu_frame.ao)


def test_cupy_arrays_in_cupy_arrays_out():
    cupy = pytest.importorskip("cupy")
    v, f = grid_mesh(50, 50)
    o, d = random_rays(10000, 7)
    accel = bvhforge.Accel(cupy.asarray(v), cupy.asarray(f))
    hits = accel.closest_hit(cupy.asarray(o), cupy.asarray(d))
    assert all(isinstance(x, cupy.ndarray) for x in hits)
    cupy.cuda.get_current_stream().synchronize()
    assert_same(hits, cpu_hits(v, f, o, d))


def test_jax_arrays_in_jax_arrays_out():
    jax = pytest.importorskip("jax")
    try:
        gpu = jax.devices("gpu")[0]
    except RuntimeError:
        pytest.skip("JAX has no GPU here")
    v, f = grid_mesh(50, 50)
    o, d = random_rays(10000, 8)
    put = lambda x: jax.device_put(x, gpu)
    accel = bvhforge.Accel(put(v), put(f))
    hits = accel.closest_hit(put(o), put(d))
    assert all(isinstance(x, jax.Array) for x in hits)
    assert_same([np.asarray(x) for x in hits], cpu_hits(v, f, o, d))


def test_a_million_rays_from_torch(torch):
    v, f, cam = bvhforge.procedural_scene(200_000, 2)
    o, d = bvhforge.primary_rays(cam)
    accel = bvhforge.Accel(torch.from_numpy(v).cuda(), torch.from_numpy(f).cuda())
    hits = accel.closest_hit(torch.from_numpy(o).cuda(), torch.from_numpy(d).cuda())
    torch.cuda.synchronize()
    assert len(hits.t) == 1920 * 1080
    ref = bvhforge.Accel(v, f).closest_hit(o, d)
    assert np.array_equal(hits.prim.cpu().numpy(), ref.prim)


def test_ao_ranges_radius_and_denoise_equal_the_cpu(torch):
    v, f = grid_mesh(40, 40)
    cam = bvhforge.look_at((0.5, -0.6, 0.8), (0.5, 0.5, 0.0), (0, 0, 1), width=96, height=64)
    gpu = bvhforge.Accel(v, f, device="cuda")
    cpu = bvhforge.Accel(v, f, device="cpu")
    kw = dict(ao_samples=24, ao_first_sample=5, ao_radius=0.3, denoise=True, normals=True)
    g = gpu.render(cam, like=torch.empty(0, device="cuda"), **kw)
    c = cpu.render(cam, **kw)
    for name in ("face_ids", "t", "ao", "normals", "ao_noisy"):
        assert np.array_equal(getattr(g, name).cpu().numpy(), getattr(c, name)), name
