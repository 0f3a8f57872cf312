"""The course pipeline from Python: mesh files, cameras, frames and images, equal to what the C++
command writes."""

from __future__ import annotations

import os
import subprocess

import numpy as np
import pytest

import bvhforge

CLI = os.environ.get("BVHF_CLI")


def test_load_mesh_reads_obj_and_reports_errors(tmp_path):
    path = tmp_path / "quad.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n")
    v, f = bvhforge.load_mesh(str(path))
    assert v.dtype == np.float32 and v.shape == (4, 3)
    assert f.dtype == np.uint32 and f.tolist() == [[0, 1, 2], [0, 2, 3]]
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nv 1 0 0\nf 1 2 7\n")
    with pytest.raises(bvhforge.Error, match="bad.obj"):
        bvhforge.load_mesh(str(bad))
    # A gzip file that inflates past the limit is refused, naming the file and the limit.
    import gzip
    packed = tmp_path / "many.obj.gz"
    packed.write_bytes(gzip.compress(b"v 0 0 0\nv 1 0 0\nv 1 1 0\n" + b"# padding\n" * 200000 + b"f 1 2 3\n"))
    assert bvhforge.load_mesh(str(packed))[1].shape == (1, 3)
    with pytest.raises(bvhforge.Error, match="many.obj.gz.*limit"):
        bvhforge.load_mesh(str(packed), max_decompressed_bytes=1 << 20)


@pytest.mark.skipif(not bvhforge.gltf_supported(), reason="this build reads no glTF (no tinygltf / meshoptimizer)")
def test_load_mesh_scene_gives_gltf_meshes_and_instances(tmp_path):
    import base64
    import json
    # One triangle, shown by two nodes: one untransformed, one translated by (0, 0, 5) under a
    # parent scaled by 2 (so the child moves to z = 10 and doubles).
    xyz = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0]], np.float32).tobytes()
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": len(xyz), "uri": "data:application/octet-stream;base64," + base64.b64encode(xyz).decode()}],
        "bufferViews": [{"buffer": 0, "byteLength": len(xyz)}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
        "nodes": [{"mesh": 0, "name": "plain"}, {"scale": [2, 2, 2], "children": [2]}, {"mesh": 0, "translation": [0, 0, 5], "name": "moved"}],
        "scenes": [{"nodes": [0, 1]}],
    }
    path = tmp_path / "two.gltf"
    path.write_text(json.dumps(doc))
    scene = bvhforge.load_mesh_scene(str(path))
    assert len(scene.meshes) == 1 and scene.meshes[0][1].tolist() == [[0, 1, 2]]
    assert scene.mesh.tolist() == [0, 0] and scene.names == ["plain", "moved"]
    assert scene.transforms.shape == (2, 3, 4) and scene.transforms.dtype == np.float64
    np.testing.assert_array_equal(scene.transforms[1], [[2, 0, 0, 0], [0, 2, 0, 0], [0, 0, 2, 10]])
    v, f = bvhforge.load_mesh(str(path))
    np.testing.assert_array_equal(v, [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 10], [2, 0, 10], [0, 2, 10]])
    assert f.tolist() == [[0, 1, 2], [3, 4, 5]]
    doc["accessors"][0]["count"] = 4
    path.write_text(json.dumps(doc))
    with pytest.raises(bvhforge.Error, match="two.gltf.*accessor 0"):
        bvhforge.load_mesh(str(path))


def test_cameras_round_trip_and_reject_bad_input(tmp_path):
    cam = bvhforge.look_at((1, 2, 3), (0, 0, 0), fov=50, width=320, height=200)
    assert (cam.width, cam.height) == (320, 200) and cam.centre == pytest.approx((1, 2, 3))
    path = str(tmp_path / "cam.xml")
    bvhforge.save_camera(cam, path)
    back = bvhforge.load_camera(path)
    assert back.width == 320 and back.fx == pytest.approx(cam.fx, rel=1e-5)
    assert back.rotation == pytest.approx(cam.rotation, abs=1e-6)
    with pytest.raises(bvhforge.Error, match="coincide"):
        bvhforge.look_at((0, 0, 0), (0, 0, 0))
    o, d = bvhforge.primary_rays(cam)
    assert o.shape == (320 * 200, 3) and np.allclose(np.linalg.norm(d, axis=1), 1, atol=1e-6)


def test_frames_equal_brute_force_and_images_are_written(tmp_path):
    v, f, cam = bvhforge.procedural_scene(5000, 3)
    cam.width, cam.height = 96, 54  # keep the focal length: a smaller viewport of the same view
    cam.cx, cam.cy, cam.fx, cam.fy = cam.cx * 0.05, cam.cy * 0.05, cam.fx * 0.05, cam.fy * 0.05
    accel = bvhforge.Accel(v, f)
    frame = accel.render(cam)
    oracle = accel.render(cam, brute_force=True)
    assert np.array_equal(frame.face_ids, oracle.face_ids) and np.array_equal(frame.ao, oracle.ao)
    assert frame.face_ids.shape == (54, 96) and (frame.face_ids >= 0).mean() > 0.5
    assert np.all(frame.ao[frame.face_ids < 0] == 1) and np.all(np.isinf(frame.t[frame.face_ids < 0]))
    bvhforge.write_face_id_png(frame.face_ids, str(tmp_path / "ids.png"))
    bvhforge.write_ao_png(frame.ao, str(tmp_path / "ao.png"))
    assert (tmp_path / "ids.png").read_bytes()[:4] == b"\x89PNG"
    # A write that cannot happen is a WriteError (an OSError too) naming the file; nothing is left.
    with pytest.raises(bvhforge.WriteError, match="missing/ids.png"):
        bvhforge.write_face_id_png(frame.face_ids, str(tmp_path / "missing" / "ids.png"))
    with pytest.raises(OSError):
        bvhforge.write_ao_png(frame.ao, str(tmp_path))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["ao.png", "ids.png"]


@pytest.mark.skipif(not CLI, reason="BVHF_CLI (the bvhforge command) not set")
def test_frames_equal_the_command_line_renderer_bit_for_bit(tmp_path):
    out = tmp_path / "out"
    cam_file = tmp_path / "cam.xml"
    v, f, view = bvhforge.procedural_scene(20000, 4)
    view.width, view.height = 160, 90
    bvhforge.save_camera(view, str(cam_file))  # both sides read this file
    subprocess.run([CLI, "render", "procedural:triangles=20000,seed=4", "--device", "cpu", "--camera", str(cam_file),
                    "--builder", "lbvh", "--out", str(out)], check=True, capture_output=True)
    accel = bvhforge.Accel(v, f, builder="lbvh")
    frame = accel.render(bvhforge.load_camera(str(cam_file)))
    assert np.array_equal(np.load(out / "face_ids.npy"), frame.face_ids)
    assert np.array_equal(np.load(out / "ao.npy"), frame.ao)


def test_workload_scenes_load_with_their_cameras(shared_dir):
    if shared_dir is None:
        pytest.skip("shared data folder not found (set BVHF_SHARED_DIR)")
    v, f, cam = bvhforge.load_workload_scene("bunny", shared_dir)
    assert len(f) == 69451 and cam is not None and cam.width == 1920
    accel = bvhforge.Accel(v, f)
    cam.width, cam.height, cam.cx, cam.cy, cam.fx, cam.fy = 192, 108, cam.cx / 10, cam.cy / 10, cam.fx / 10, cam.fy / 10
    assert (accel.render(cam, ao_samples=0).face_ids >= 0).mean() > 0.05


def test_ao_rays_are_the_frames_own():
    # Traced with any_hit (brute force, so no tree is trusted), the AO rays give the frame's AO bit
    # for bit: they are the rays the frame traced.
    v, f, cam = bvhforge.procedural_scene(3000, 5)
    cam.width, cam.height = 48, 27
    cam.cx, cam.cy, cam.fx, cam.fy = cam.cx * 0.025, cam.cy * 0.025, cam.fx * 0.025, cam.fy * 0.025
    accel = bvhforge.Accel(v, f, device="cpu")
    frame = accel.render(cam)
    o, d, pixel = bvhforge.ao_rays(cam, frame, v, f, samples=8)
    hit = np.asarray(frame.face_ids).reshape(-1) >= 0
    assert hit.sum() > 100 and len(o) == 8 * hit.sum()
    assert np.array_equal(np.unique(pixel), np.nonzero(hit)[0])
    face = np.asarray(frame.face_ids).reshape(-1)[pixel]
    occluded = np.asarray(accel.any_hit(o, d, 1e-4, ignore=face.astype(np.int32), brute_force=True)).astype(np.float32)
    hits = np.bincount(pixel, weights=occluded, minlength=hit.size).astype(np.float32)
    ao = np.where(hit, np.float32(1) - hits / np.float32(8), np.float32(1)).astype(np.float32)
    assert np.asarray(frame.ao).reshape(-1).tobytes() == ao.tobytes()
    assert (ao < 1).sum() > 10, "the scene must occlude something"
    with pytest.raises(bvhforge.Error, match="ao_rays"):
        bvhforge.ao_rays(bvhforge.look_at((0, 0, 1), (0, 0, 0), width=40, height=32), frame, v, f)
    with pytest.raises(bvhforge.Error, match="past the mesh"):
        bvhforge.ao_rays(cam, frame, v[:3], f)


def test_progressive_ao_radius_and_denoise():
    # Frames of consecutive sample ranges average to the frame of all their samples; the AO rays of
    # a range and radius traced with any_hit give that frame's AO; the denoised frame is
    # denoise_ao of its noisy frame, and lowers the error against many samples.
    v, f, cam = bvhforge.procedural_scene(3000, 5)
    cam.width, cam.height = 64, 36
    cam.cx, cam.cy, cam.fx, cam.fy = cam.cx / 30, cam.cy / 30, cam.fx / 30, cam.fy / 30
    accel = bvhforge.Accel(v, f, device="cpu")
    parts = [accel.render(cam, ao_samples=8, ao_first_sample=8 * k) for k in range(4)]
    whole = accel.render(cam, ao_samples=32)
    assert np.array_equal(np.mean([p.ao for p in parts], axis=0, dtype=np.float64).astype(np.float32), whole.ao)
    near = accel.render(cam, ao_samples=8, ao_first_sample=16, ao_radius=0.5)
    o, d, pixel = bvhforge.ao_rays(cam, near, v, f, samples=8, first_sample=16, radius=0.5)
    tmax = np.full(len(o), 0.5, np.float32)
    occluded = accel.any_hit(o, d, tmin=np.full(len(o), 1e-4, np.float32), tmax=tmax,
                             ignore=np.asarray(near.face_ids).reshape(-1)[pixel].astype(np.int32))
    visible = np.ones(cam.width * cam.height)
    np.add.at(visible, pixel, -np.asarray(occluded, dtype=np.float64) / 8)
    assert np.array_equal(visible.astype(np.float32).reshape(near.ao.shape), near.ao)
    assert near.ao.mean() > whole.ao.mean()  # a radius lets light in
    denoised = accel.render(cam, denoise=True, normals=True)
    assert np.array_equal(denoised.ao_noisy, accel.render(cam).ao)
    assert denoised.normals.shape == (36, 64, 3)
    assert np.array_equal(bvhforge.denoise_ao(cam, denoised, denoised.ao_noisy, 8), denoised.ao)
    reference = accel.render(cam, ao_samples=1024).ao
    assert np.mean((denoised.ao - reference) ** 2) < np.mean((denoised.ao_noisy - reference) ** 2) / 2
    with pytest.raises(bvhforge.Error):
        accel.render(cam, ao_radius=0.0)
    with pytest.raises(bvhforge.Error):
        accel.render(cam, ao_samples=0, denoise=True)
