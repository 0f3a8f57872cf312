"""bvhforge: real-time BVHs over triangle meshes on NVIDIA GPUs and multi-core CPUs.

Build an acceleration structure over your own arrays (NumPy, PyTorch, CuPy, JAX; float32 or
float64 vertices, int32 / int64 / uint32 faces, any strides) and cast rays against it::

    import torch, bvhforge
    accel = bvhforge.Accel(vertices, faces)               # on the device the arrays live on
    hits = accel.closest_hit(origins, directions)        # torch CUDA in, torch CUDA out
    hits.t, hits.prim, hits.u, hits.v                    # prim == -1 where nothing was hit
    accel.refit(moved_vertices)                          # same triangles, new positions

Arrays already on the device the Accel uses are used in place (no copy); results come back in the
framework and on the device of the inputs. GPU work is enqueued on the caller's current stream
(PyTorch's or CuPy's, or ``stream=``) and the call returns without waiting for it, except where a
method says it waits. Bad input raises :class:`bvhforge.Error` (a ``ValueError``) naming the
argument and element; the Accel stays usable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Dict, List, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from . import _arrays
from ._core import Camera, Error, OutOfMemoryError, WriteError
from . import _core

__all__ = [
    "Accel", "Instances", "InstanceHits", "InstancePoints", "AllHits", "ClosestPoints", "Hits", "RefitReport", "Overlaps", "Frame", "Camera", "Error", "OutOfMemoryError", "WriteError",
    "cuda_available", "cuda_device_count", "device_description", "load_mesh", "load_mesh_scene", "MeshScene", "gltf_supported", "simd8_supported", "load_camera", "save_camera", "ao_rays",
    "look_at", "primary_rays", "procedural_scene", "load_workload_scene", "write_face_id_png", "write_ao_png",
    "denoise_ao",
]
__version__ = "0.2.0"

_INF = math.inf


class AllHits(NamedTuple):
    """Every hit of each ray: ``count`` (int32) triangles crossed, and the first K of them by t
    (equal t by id) in ``t``, ``prim``, ``u``, ``v`` (N, K); columns past a ray's count hold misses
    (``inf``, -1, 0, 0). ``more`` is how many rays had more hits than K: their counts say how many."""

    count: Any
    t: Any
    prim: Any
    u: Any
    v: Any
    more: int


class ClosestPoints(NamedTuple):
    """Closest points, one element per query point: ``distance`` (float32, ``inf`` where no
    triangle lies within the radius), triangle id ``prim`` (int32, -1 there), the barycentric
    weights ``u``, ``v`` of the triangle's second and third vertex (0 there) and the ``point`` on the
    mesh (N, 3) float32 (NaN there). With a ``sign`` (``"pseudo-normal"`` or ``"ray-parity"``),
    ``distance`` is negative inside and ``inside`` (bool) says which points are; else ``inside`` is
    None."""

    distance: Any
    prim: Any
    u: Any
    v: Any
    point: Any
    inside: Any = None


class Hits(NamedTuple):
    """Closest hits, one element per ray: distance ``t`` (float32, ``inf`` for a miss), triangle id
    ``prim`` (int32, -1 for a miss) and the barycentric weights ``u``, ``v`` of the triangle's second
    and third vertex (0 for a miss)."""

    t: Any
    prim: Any
    u: Any
    v: Any

    @property
    def hit(self) -> Any:
        """A boolean array: where something was hit."""
        return self.prim >= 0


class InstanceHits(NamedTuple):
    """Closest hits through instances: as :class:`Hits`, and ``instance`` (int32, -1 on a miss),
    the instance whose mesh's triangle ``prim`` was hit."""

    t: Any
    prim: Any
    u: Any
    v: Any
    instance: Any


class InstancePoints(NamedTuple):
    """Closest points through instances: as :class:`ClosestPoints` (unsigned), and ``instance``
    (int32, -1 where none lies within the radius)."""

    distance: Any
    prim: Any
    u: Any
    v: Any
    point: Any
    instance: Any


class RefitReport(NamedTuple):
    """The SAH cost (C_i = 1.2, C_t = 1, normalised by the root's area) after a refit and when the
    tree was built; traversal time grows with it, so a rising ``degradation`` says a rebuild would
    pay off."""

    sah_cost: float
    sah_cost_at_build: float

    @property
    def degradation(self) -> float:
        return self.sah_cost / self.sah_cost_at_build


class Overlaps(NamedTuple):
    """Overlapping pairs, ``pairs`` (P, 2) uint32 sorted by row; ``complete`` is False (and ``pairs``
    empty) when ``total`` exceeded ``max_pairs``."""

    pairs: np.ndarray
    total: int
    complete: bool
    phases: Dict[str, float]


class Frame(NamedTuple):
    """The course's frame: ``face_ids`` (H, W) int32 (-1 for background), ``t`` (H, W) float32 (the
    primary hit's distance, inf for background) and ``ao`` (H, W) float32 (1 for background; the
    filtered AO when rendered with ``denoise=True``). With ``normals=True``, ``normals`` (H, W, 3)
    float32 (the geometric normal facing the camera, 0 for background); with ``denoise=True``,
    ``ao_noisy`` (H, W), the AO before the filter."""

    face_ids: Any
    t: Any
    ao: Any
    normals: Any = None
    ao_noisy: Any = None


_BUILD_DEFAULTS = dict(builder="hploc", morton_bits=30, morton_layout="auto", sah_bins=32, max_leaf_size=8,
                       hploc_kernel="standard", layout="auto", treelet_rounds=0, split_budget=0.0)


class Accel:
    """A BVH over triangles, on the CPU or one CUDA GPU.

    Parameters
    ----------
    vertices:
        (V, 3) array of float32 or float64. With ``faces=None`` a triangle soup: (3T, 3), triangle i
        being rows 3i, 3i + 1, 3i + 2.
    faces:
        (T, 3) array of int32, int64 or uint32 vertex indices, or None.
    device:
        "cpu", "cuda", "cuda:N", or None for the device the vertices live on ("cpu" for NumPy).
    builder:
        "hploc" (the default: H-PLOC, Benthin et al. 2024), "lbvh" (Karras 2012; the course's
        tree), "sah" (binned SAH, built on the CPU) or "sweep" (full-sweep SAH, built on the CPU:
        the quality reference).
    stream:
        CUDA stream to enqueue the build on (an int, or a torch / CuPy stream); default: the
        current stream of the vertices' framework.
    morton_bits, morton_layout, sah_bins, max_leaf_size, hploc_kernel:
        builder settings (see the C++ bvhforge::BuildOptions).
    treelet_rounds:
        rounds of treelet restructuring after the builder (TRBVH, Karras and Aila 2013), 0..8
        (default 0: none); 3 lowers the SAH cost of an LBVH or H-PLOC tree for a longer build.
    split_budget:
        triangle splitting before the build (Karras and Aila 2013): up to split_budget * N extra
        references, 0..4 (default 0: none; 0.3 is the paper's). Long triangles then sit in several
        leaves, each bounding a part of them; hits are unchanged (the GPU's kernels are not yet
        verified on a GPU). ``all_hits`` and the overlap queries refuse trees built with it.
    layout:
        what rays traverse: "auto" (the default: "simd8" on the CPU, "bvh2" on the GPU for now),
        "bvh2" (the binary tree), "wide8" (the compressed 8-wide BVH of Ylitie et al. 2017) or
        "simd8" (the CPU's 8-wide BVH, traced with SIMD instructions; CPU only). Hits are the
        same bit for bit whichever is traced; ``Accel.layout`` says which one is.

    The build waits for its input check (so bad input raises here), not for the build itself.
    """

    def __init__(self, vertices: Any = None, faces: Any = None, *, device: Optional[str] = None,
                 builder: str = "hploc", stream: Any = None, **options: Any) -> None:
        if vertices is None:
            self._core = _core.Accel(device or "cpu")
            return
        self._core = _core.Accel(device or _arrays.device_of(vertices))
        self.build(vertices, faces, builder=builder, stream=stream, **options)

    @classmethod
    def from_boxes(cls, boxes: Any, *, device: Optional[str] = None, builder: str = "hploc", stream: Any = None,
                   **options: Any) -> "Accel":
        """An Accel over axis-aligned boxes, (N, 6) as lo.x, lo.y, lo.z, hi.x, hi.y, hi.z or (N, 2, 3),
        e.g. for the broad phase of collision detection (self_overlaps, query_overlaps)."""
        self = cls(device=device or _arrays.device_of(boxes))
        boxes = _as_rows6(boxes)
        opts = _build_options(builder, options)
        self._core.build_boxes(self._desc(boxes, "boxes"), **opts, stream=self._stream(boxes, stream))
        return self

    @classmethod
    def _wrap(cls, core: Any) -> "Accel":
        self = cls.__new__(cls)
        self._core = core
        return self

    # ---- building -------------------------------------------------------------------------

    def build(self, vertices: Any, faces: Any = None, *, builder: str = "hploc", stream: Any = None,
              **options: Any) -> None:
        """Builds over new geometry, reusing this Accel's memory where it suffices."""
        opts = _build_options(builder, options)
        self._core.build(self._desc(vertices, "vertices"), None if faces is None else self._desc(faces, "faces"),
                         **opts, stream=self._stream(vertices, stream))

    def rebuild(self, vertices: Any = None, *, builder: Optional[str] = None, stream: Any = None) -> None:
        """A full rebuild in place: over new vertex positions (same count, same triangles) if given,
        else over the current ones (those of the last refit)."""
        self._core.rebuild(None if vertices is None else self._desc(vertices, "vertices"), builder,
                           self._stream(vertices, stream))

    def refit(self, vertices: Any, *, report_sah: bool = True, stream: Any = None) -> Optional[RefitReport]:
        """New vertex positions (V, 3), same triangles: the boxes are refitted bottom-up, the topology
        kept; much cheaper than a build. With ``report_sah`` (default) the SAH costs are computed and
        returned (on a GPU the call then waits for the refit); without, it returns None at once."""
        sah, at_build = self._core.refit(self._desc(vertices, "vertices"), report_sah, self._stream(vertices, stream))
        return RefitReport(sah, at_build) if report_sah else None

    # ---- queries ----------------------------------------------------------------------------

    def all_hits(self, origins: Any, directions: Any, tmin: Any = 0.0, tmax: Any = _INF, *, max_hits: int = 16,
                 test: str = "watertight", brute_force: bool = False, stream: Any = None) -> AllHits:
        """Every triangle each ray origin + t * direction crosses for t in [tmin, tmax]: counted,
        and the first ``max_hits`` kept in order (``max_hits=0``: counts only). A ray through an
        edge shared by two triangles hits both. Synchronises (``more`` comes back to the host).
        """
        n = _rows(origins)
        alloc = _arrays.Allocator(origins, self.device)
        dev = self._device_id()
        tmin_, tmax_ = _arrays.optional_float_array(tmin, "tmin", dev), _arrays.optional_float_array(tmax, "tmax", dev)
        count = alloc.empty((n,), _arrays.INT32)
        k = int(max_hits)
        t, u, v = (alloc.empty((n, k), _arrays.FLOAT32) if k > 0 else None for _ in range(3))
        prim = alloc.empty((n, k), _arrays.INT32) if k > 0 else None
        desc = lambda a, name: None if a is None else self._desc(a, name)  # noqa: E731
        more = self._core.all_hits(self._desc(origins, "origins"), self._desc(directions, "directions"), tmin_, tmax_,
                                   self._desc(count, "count"), desc(t, "t"), desc(prim, "prim"), desc(u, "u"), desc(v, "v"),
                                   test, brute_force, self._stream(origins, stream))
        fin = lambda a: None if a is None else alloc.finish(a)  # noqa: E731
        return AllHits(fin(count), fin(t), fin(prim), fin(u), fin(v), int(more))

    def closest_point(self, points: Any, *, max_distance: float = _INF, sign: str = "none", brute_force: bool = False,
                      stream: Any = None) -> ClosestPoints:
        """The nearest point of the mesh to each query point, by exact point-triangle distance.

        points: (N, 3) float32 or float64. Points farther than ``max_distance`` from every triangle,
        and NaN or infinite points, get no answer (distance ``inf``, prim -1). Equal distances
        resolve to the lower triangle id, so results do not depend on the tree or the device.
        ``sign`` signs the distance (negative inside). ``"pseudo-normal"``: the side of the angle-
        weighted pseudo-normal of the closest face, edge or vertex (Baerentzen and Aanaes 2005; no
        extra rays, normals made once per geometry): exact for closed, consistently oriented meshes
        (vertices welded by position), wrong near holes and flipped faces. ``"ray-parity"``: a vote
        of 5 rays from each point counting surface crossings: exact for closed meshes and robust to
        small holes and non-manifold edges, about 5 ray casts dearer; meaningless for open surfaces.
        ``brute_force`` measures every triangle (the oracle; slow). Results are in the framework and
        on the device of ``points``.
        """
        n = _rows(points)
        alloc = _arrays.Allocator(points, self.device)
        distance, u, v = (alloc.empty((n,), _arrays.FLOAT32) for _ in range(3))
        prim = alloc.empty((n,), _arrays.INT32)
        point = alloc.empty((n, 3), _arrays.FLOAT32)
        inside = alloc.empty((n,), _arrays.UINT8) if sign != "none" else None
        self._core.closest_point(self._desc(points, "points"), self._desc(distance, "distance"), self._desc(prim, "prim"),
                                 self._desc(u, "u"), self._desc(v, "v"), self._desc(point, "point"),
                                 None if inside is None else self._desc(inside, "inside"), float(max_distance), sign,
                                 brute_force, self._stream(points, stream))
        if alloc.kind == "jax":
            self._core.synchronize()
        return ClosestPoints(*(alloc.finish(a) for a in (distance, prim, u, v, point)),
                             None if inside is None else alloc.finish(inside))

    def closest_hit(self, origins: Any, directions: Any, tmin: Any = 0.0, tmax: Any = _INF, *,
                    test: str = "watertight", brute_force: bool = False, stream: Any = None,
                    out: Optional[Hits] = None) -> Hits:
        """The closest hit of each ray origin + t * direction, t in [tmin, tmax].

        origins, directions: (N, 3) float32 or float64 (directions need not be unit length);
        tmin, tmax: numbers or (N) arrays. Rays with a NaN, an infinite origin, a zero direction or
        tmin > tmax hit nothing. Equal t resolves to the lower triangle id, so results do not depend
        on the tree or the device. ``brute_force`` tests every triangle (the oracle; slow).
        Results are in the framework and on the device of ``origins``; ``out``, the Hits of an
        earlier call for as many rays there, is written over instead of allocating new arrays.
        """
        if type(origins).__module__.startswith("torch"):
            return self._closest_hit_torch(origins, directions, tmin, tmax, test, brute_force, stream, out)
        n = _rows(origins)
        alloc = _arrays.Allocator(origins, self.device)
        dev = self._device_id()
        tmin_, tmax_ = _arrays.optional_float_array(tmin, "tmin", dev), _arrays.optional_float_array(tmax, "tmax", dev)
        stream_ = self._stream(origins, stream)
        if alloc.kind == "jax":  # separate device arrays of our own (JAX lends no writable buffer)
            t, u, v = (alloc.empty((n,), _arrays.FLOAT32) for _ in range(3))
            prim = alloc.empty((n,), _arrays.INT32)
            self._core.closest_hit(self._desc(origins, "origins"), self._desc(directions, "directions"), tmin_, tmax_,
                                   self._desc(t, "t"), self._desc(prim, "prim"), self._desc(u, "u"), self._desc(v, "v"),
                                   test, brute_force, stream_)
            self._core.synchronize()
            return Hits(t, prim, u, v)
        # One (4, N) float32 allocation: rows t, u, v and the ids as int32 bits.
        buf = _hits_buffer(out, n) if out is not None else alloc.empty((4, n), _arrays.FLOAT32)
        self._core.closest_hit_packed(self._desc(origins, "origins"), self._desc(directions, "directions"), tmin_, tmax_,
                                      self._desc(buf, "out"), test, brute_force, stream_)
        if out is not None:
            return out
        t, u, v, bits = buf.unbind(0) if alloc.kind.startswith("torch") else (buf[0], buf[1], buf[2], buf[3])
        return Hits(alloc.finish(t), alloc.finish(_view_int32(bits)), alloc.finish(u), alloc.finish(v))

    def _closest_hit_torch(self, origins: Any, directions: Any, tmin: Any, tmax: Any, test: str, brute_force: bool,
                           stream: Any, out: Optional[Hits]) -> Hits:
        """closest_hit for PyTorch tensors, with as few Python-level steps as the call allows: the
        Python-call overhead is most of the cost of a small batch."""
        torch = _arrays._torch()
        if origins.dim() != 2:
            raise ValueError(f"origins: expected an (N, 3) array, got shape {tuple(origins.shape)}")
        if out is not None:
            buf = _hits_buffer(out, origins.shape[0])
        else:
            buf = torch.empty((4, origins.shape[0]), dtype=torch.float32, device=origins.device)
        tensor_desc = _arrays.torch_descriptor
        if stream is not None:
            stream_ = _arrays.as_stream(stream)
        elif origins.is_cuda:
            stream_ = _arrays.torch_current_stream(origins.get_device())
        else:
            stream_ = 0
        self._core.closest_hit_packed(
            tensor_desc(origins, "origins"), _arrays.descriptor(directions, "directions"),
            _arrays.optional_float_array(tmin, "tmin", self._device_id()),
            _arrays.optional_float_array(tmax, "tmax", self._device_id()),
            tensor_desc(buf, "out"), test, brute_force, stream_)
        if out is not None:
            return out
        t, u, v, bits = buf.unbind(0)
        return Hits(t, bits.view(torch.int32), u, v)

    def any_hit(self, origins: Any, directions: Any, tmin: Any = 0.0, tmax: Any = _INF, *, ignore: Any = None,
                test: str = "watertight", brute_force: bool = False, stream: Any = None) -> Any:
        """Whether each ray hits anything in [tmin, tmax] (a boolean array, like ``origins``).
        ``ignore`` (N) int32 / int64, if given, names a triangle per ray that does not count (-1:
        none), e.g. the surface a shadow ray leaves."""
        n = _rows(origins)
        alloc = _arrays.Allocator(origins, self.device)
        occluded = alloc.empty((n,), _arrays.UINT8)
        self._core.any_hit(self._desc(origins, "origins"), self._desc(directions, "directions"),
                           _arrays.optional_float_array(tmin, "tmin", self._device_id()),
                           _arrays.optional_float_array(tmax, "tmax", self._device_id()),
                           self._desc(occluded, "occluded"), None if ignore is None else self._desc(ignore, "ignore"),
                           test, brute_force, self._stream(origins, stream))
        if alloc.kind == "jax":
            self._core.synchronize()
        return alloc.finish(occluded)

    def render(self, camera: Camera, *, ao_samples: int = 8, ao_first_sample: int = 0, ao_radius: float = math.inf,
               test: str = "watertight", brute_force: bool = False, denoise: bool = False, denoise_levels: int = 5,
               normals: bool = False, like: Any = None, stream: Any = None) -> Frame:
        """The course's frame for a camera (bvhforge.load_camera, bvhforge.look_at): a primary ray
        per pixel centre, then ``ao_samples`` ambient-occlusion rays per hit pixel (up to 65536;
        the first 8 are the course's). ``ao_first_sample``: the index of the first, so that frames
        of consecutive ranges (0, 8, 16, ...) are independent and their AO means average to the
        frame of all their samples; the variance of a pixel's mean of n samples is
        ao (1 - ao) / (n - 1). ``ao_radius``: AO rays end there (default: unbounded, the
        course's). ``denoise``: the edge-aware a-trous filter (SVGF's spatial filter,
        ``denoise_levels`` levels), the same image on every device. The arrays are NumPy's, or of
        the framework and device of ``like``."""
        alloc = _arrays.Allocator(like if like is not None else np.empty(0), self.device)
        shape = (camera.height, camera.width)
        face_ids = alloc.empty(shape, _arrays.INT32)
        t = alloc.empty(shape, _arrays.FLOAT32)
        ao = alloc.empty(shape, _arrays.FLOAT32)
        normal_array = alloc.empty((camera.height * camera.width, 3), _arrays.FLOAT32) if normals else None
        noisy = alloc.empty(shape, _arrays.FLOAT32) if denoise else None
        stream_ = _arrays.as_stream(stream) if stream is not None else (
            _arrays.current_stream(like) if like is not None else 0)
        self._core.render(camera, ao_samples, ao_first_sample, ao_radius, test, brute_force, denoise, denoise_levels,
                          self._desc(face_ids, "face_ids"), self._desc(t, "t"), self._desc(ao, "ao"),
                          None if normal_array is None else self._desc(normal_array, "normals"),
                          None if noisy is None else self._desc(noisy, "ao_noisy"), stream_)
        if alloc.kind == "jax":
            self._core.synchronize()
        normal_out = None
        if normal_array is not None:
            normal_out = alloc.finish(normal_array).reshape(camera.height, camera.width, 3)
        return Frame(alloc.finish(face_ids), alloc.finish(t), alloc.finish(ao), normal_out,
                     None if noisy is None else alloc.finish(noisy))

    def self_overlaps(self, *, margin: float = 0.0, max_pairs: Optional[int] = None,
                      skip_shared_vertex: bool = False) -> Overlaps:
        """Every pair i < j of primitives whose boxes overlap (gap at most ``margin`` on every axis);
        waits for the result."""
        return Overlaps(*self._core.self_overlaps(margin, max_pairs, skip_shared_vertex))

    def query_overlaps(self, boxes: Any, *, margin: float = 0.0, max_pairs: Optional[int] = None) -> Overlaps:
        """For each query box ((N, 6) or (N, 2, 3)), the primitives it overlaps: pairs (query, primitive)."""
        return Overlaps(*self._core.query_overlaps(self._desc(_as_rows6(boxes), "boxes"), margin, max_pairs))

    # ---- the tree ---------------------------------------------------------------------------

    def sah_cost(self) -> float:
        """SAH cost of the tree as it is now (waits)."""
        return self._core.sah_cost()

    def stats(self) -> Dict[str, Any]:
        """SAH cost, node and leaf counts, depth, bytes (waits)."""
        return self._core.stats()

    def validate(self) -> None:
        """Raises bvhforge.Error at the first structural violation of the tree (waits)."""
        self._core.validate()

    def download_tree(self) -> Tuple[np.ndarray, np.ndarray, np.ndarray, int]:
        """The BVH2 on the host: boxes (nodes, 6) float32, links (nodes, 2) uint32 (inner: left and
        right child; leaf: first slot and 0x80000000 | count), prim_ids (slot -> triangle id), and
        the depth bound."""
        return self._core.download_tree()

    def last_phases(self) -> Dict[str, float]:
        """Milliseconds per phase of the last build, refit or collapse (waits for it)."""
        return self._core.last_phases()

    def collapse_leaves(self, max_leaf_size: int = 8) -> Dict[str, float]:
        """SAH-driven leaf collapsing in place (leaves of up to max_leaf_size triangles)."""
        return self._core.collapse_leaves(max_leaf_size)

    def convert_to_wide(self, width: int = 8) -> Dict[str, Any]:
        """Figures of the BVH4 or BVH8 this tree converts to (the BVH2 stays the one traced)."""
        return self._core.convert_to_wide(width)

    def to(self, device: str) -> "Accel":
        """A copy on another device ("cpu", "cuda:N")."""
        return Accel._wrap(self._core.to(device))

    def synchronize(self) -> None:
        """Waits for the work this Accel enqueued."""
        self._core.synchronize()

    @property
    def device(self) -> str:
        return self._core.device

    @property
    def num_triangles(self) -> int:
        return self._core.num_triangles

    @property
    def num_vertices(self) -> int:
        return self._core.num_vertices

    @property
    def memory_bytes(self) -> int:
        """Bytes of memory the Accel holds (device memory on a GPU)."""
        return self._core.memory_bytes

    @property
    def trace_bytes(self) -> int:
        """Of memory_bytes, what ray queries read: the traced layout's nodes and triangles."""
        return self._core.trace_bytes

    @property
    def built(self) -> bool:
        return self._core.built

    @property
    def layout(self) -> str:
        """The layout rays traverse: "bvh2", "wide8" or "simd8"."""
        return self._core.layout

    def __repr__(self) -> str:
        return f"bvhforge.Accel({self.num_triangles} triangles on {self.device}, builder {self._core.builder})"

    # ---- internals ----------------------------------------------------------------------------

    def _device_id(self) -> int:
        cached = getattr(self, "_device_index", None)
        if cached is None:
            d = self.device
            cached = self._device_index = int(d.split(":")[1]) if d.startswith("cuda:") else 0
        return cached

    def _desc(self, x: Any, name: str) -> Any:
        if x is None:
            return None
        return _arrays.descriptor(x, name, self._device_id())

    def _stream(self, x: Any, stream: Any) -> int:
        if stream is not None:
            return _arrays.as_stream(stream)
        return _arrays.current_stream(x) if x is not None else 0


class Instances:
    """Many placements of meshes in one structure: a top-level BVH over the world boxes of
    instances, instance i being ``meshes[mesh[i]]`` (built :class:`Accel` objects on one device)
    seen through the row-major affine transform ``transforms[i]`` ((N, 3, 4) or (N, 12), float32
    or float64, host arrays)::

        scene = bvhforge.Instances([dragon, bunny], mesh=[0, 0, 1], transforms=T)
        hits = scene.closest_hit(origins, directions)    # hits.instance, hits.prim, hits.t, ...
        scene.set_transforms(T2)                         # rebuilds the top level alone

    Rays are carried into each instance's frame (t stays in world units). The meshes are kept
    alive by this object; after rebuilding or refitting one, call :meth:`build` again.
    """

    def __init__(self, meshes: Sequence[Accel], mesh: Any, transforms: Any, *, builder: str = "hploc",
                 stream: Any = None) -> None:
        meshes = list(meshes)
        if not meshes:
            raise Error("meshes: no meshes")
        self.device = meshes[0].device
        self._core = _core.Instances(self.device)
        self.build(meshes, mesh, transforms, builder=builder, stream=stream)

    def build(self, meshes: Sequence[Accel], mesh: Any, transforms: Any, *, builder: str = "hploc",
              stream: Any = None) -> None:
        """Places the meshes anew (see the class)."""
        meshes = list(meshes)
        ids = np.ascontiguousarray(np.asarray(mesh), dtype=np.int64).reshape(-1)
        self._meshes = []  # a failed build leaves no instances, and holds no meshes
        self._core.build([m._core for m in meshes], _arrays.descriptor(ids, "mesh", 0),
                         _arrays.descriptor(_transform_rows(transforms), "transforms", 0), builder,
                         _arrays.as_stream(stream) if stream is not None else 0)
        self._meshes = meshes

    def set_transforms(self, transforms: Any, *, stream: Any = None) -> None:
        """New transforms for the same instances; only the top level is rebuilt."""
        self._core.set_transforms(_arrays.descriptor(_transform_rows(transforms), "transforms", 0),
                                  _arrays.as_stream(stream) if stream is not None else 0)

    @property
    def num_instances(self) -> int:
        return self._core.num_instances

    @property
    def phases(self) -> Dict[str, float]:
        """The last build's or set_transforms' top-level phases (ms)."""
        return self._core.phases

    def closest_hit(self, origins: Any, directions: Any, tmin: Any = 0.0, tmax: Any = _INF, *, test: str = "watertight",
                    brute_force: bool = False, stream: Any = None) -> InstanceHits:
        """The closest hit of each ray through every instance (as :meth:`Accel.closest_hit`; equal
        t goes to the lower instance, then the lower triangle). ``brute_force``: every triangle of
        every instance (the oracle; slow)."""
        n = _rows(origins)
        alloc = _arrays.Allocator(origins, self.device)
        t, u, v = (alloc.empty((n,), _arrays.FLOAT32) for _ in range(3))
        prim, instance = alloc.empty((n,), _arrays.INT32), alloc.empty((n,), _arrays.INT32)
        dev = _device_index(self.device)
        d = lambda x, name: _arrays.descriptor(x, name, dev)  # noqa: E731
        self._core.closest_hit(d(origins, "origins"), d(directions, "directions"),
                               _arrays.optional_float_array(tmin, "tmin", dev), _arrays.optional_float_array(tmax, "tmax", dev),
                               d(t, "t"), d(prim, "prim"), d(u, "u"), d(v, "v"), d(instance, "instance"), test, brute_force,
                               _stream_of(origins, stream))
        if alloc.kind == "jax":
            self._core.synchronize()
        return InstanceHits(alloc.finish(t), alloc.finish(prim), alloc.finish(u), alloc.finish(v), alloc.finish(instance))

    def closest_point(self, points: Any, *, max_distance: float = _INF, brute_force: bool = False,
                      stream: Any = None) -> "InstancePoints":
        """The nearest point of any instance to each point, in world space and exact for any affine
        transform: as :meth:`Accel.closest_point` (unsigned), with ``instance`` (int32, -1 where no
        triangle lies within ``max_distance``)."""
        n = _rows(points)
        alloc = _arrays.Allocator(points, self.device)
        distance, u, v = (alloc.empty((n,), _arrays.FLOAT32) for _ in range(3))
        prim, instance = alloc.empty((n,), _arrays.INT32), alloc.empty((n,), _arrays.INT32)
        point = alloc.empty((n, 3), _arrays.FLOAT32)
        dev = _device_index(self.device)
        d = lambda x, name: _arrays.descriptor(x, name, dev)  # noqa: E731
        self._core.closest_point(d(points, "points"), d(distance, "distance"), d(prim, "prim"), d(u, "u"), d(v, "v"),
                                 d(point, "point"), d(instance, "instance"), float(max_distance), brute_force,
                                 _stream_of(points, stream))
        if alloc.kind == "jax":
            self._core.synchronize()
        fin = alloc.finish
        return InstancePoints(fin(distance), fin(prim), fin(u), fin(v), fin(point), fin(instance))

    def any_hit(self, origins: Any, directions: Any, tmin: Any = 0.0, tmax: Any = _INF, *, test: str = "watertight",
                brute_force: bool = False, stream: Any = None) -> Any:
        """Whether each ray hits any instance in [tmin, tmax] (a boolean array, like ``origins``)."""
        n = _rows(origins)
        alloc = _arrays.Allocator(origins, self.device)
        occluded = alloc.empty((n,), _arrays.UINT8)
        dev = _device_index(self.device)
        self._core.any_hit(_arrays.descriptor(origins, "origins", dev), _arrays.descriptor(directions, "directions", dev),
                           _arrays.optional_float_array(tmin, "tmin", dev), _arrays.optional_float_array(tmax, "tmax", dev),
                           _arrays.descriptor(occluded, "occluded", dev), test, brute_force, _stream_of(origins, stream))
        if alloc.kind == "jax":
            self._core.synchronize()
        return alloc.finish(occluded)

    def __repr__(self) -> str:
        return f"bvhforge.Instances({self.num_instances} instances of {len(self._meshes)} meshes on {self.device})"


def _transform_rows(transforms: Any) -> np.ndarray:
    m = np.asarray(transforms)
    if m.ndim == 3 and m.shape[1:] == (3, 4):
        m = m.reshape(m.shape[0], 12)
    if m.ndim != 2 or m.shape[1] != 12:
        raise Error(f"transforms: expected (N, 3, 4) or (N, 12), got shape {m.shape}")
    return np.ascontiguousarray(m, dtype=np.float64 if m.dtype == np.float64 else np.float32)


def _device_index(device: str) -> int:
    return int(device.split(":")[1]) if device.startswith("cuda:") else 0


def _stream_of(x: Any, stream: Any) -> int:
    if stream is not None:
        return _arrays.as_stream(stream)
    return _arrays.current_stream(x) if x is not None else 0


def _build_options(builder: str, options: Dict[str, Any]) -> Dict[str, Any]:
    unknown = set(options) - set(_BUILD_DEFAULTS)
    if unknown:
        raise TypeError(f"unknown build options: {', '.join(sorted(unknown))}")
    opts = dict(_BUILD_DEFAULTS, **options)
    opts["builder"] = builder
    return opts


def _rows(x: Any) -> int:
    shape = getattr(x, "shape", None)
    if shape is None and hasattr(x, "__cuda_array_interface__"):
        shape = x.__cuda_array_interface__["shape"]
    if shape is None:
        raise TypeError(f"expected an array, got {type(x).__name__}")
    if len(shape) != 2:
        raise ValueError(f"expected an (N, 3) array, got shape {tuple(shape)}")
    return int(shape[0])


def _hits_buffer(out: Hits, n: int) -> Any:
    """The (4, N) array an earlier closest_hit returned its Hits in (t, u, v and prim are its rows)."""
    t = out.t
    base = getattr(t, "_base", None) if _arrays.framework_of(t) == "torch" else getattr(t, "base", None)
    shape = tuple(getattr(base, "shape", ()))
    if base is None or shape != (4, n) or base.dtype != t.dtype:
        raise ValueError(f"out: expected the Hits of an earlier closest_hit of {n} rays (in the same framework)")
    return base


def _view_int32(x: Any) -> Any:
    kind = _arrays.framework_of(x)
    if kind == "torch":
        return x.view(_arrays._torch().int32)
    return x.view(np.int32)


def _as_rows6(boxes: Any) -> Any:
    """(N, 2, 3) boxes as an (N, 6) view (a reshape, no copy, for the usual layouts)."""
    shape = getattr(boxes, "shape", None)
    if shape is not None and len(shape) == 3 and tuple(shape[1:]) == (2, 3):
        return boxes.reshape(shape[0], 6)
    return boxes


# ---- devices -----------------------------------------------------------------------------------

def cuda_available() -> bool:
    """True when this build has the CUDA backend and a usable GPU is present."""
    return _core.cuda_available()[0]


def cuda_device_count() -> int:
    return _core.cuda_device_count()


def device_description(device: str = "cpu") -> str:
    """The hardware behind a device name, for reports."""
    return _core.device_description(device)


# ---- files, cameras, scenes, images (bvhforge's tools) ------------------------------------------

def load_mesh(path: str, max_decompressed_bytes: int = 4 << 30) -> Tuple[np.ndarray, np.ndarray]:
    """An OBJ, PLY (ascii or binary) or glTF 2.0 file (.gltf or .glb; any of them optionally
    gzip-compressed): (vertices (V, 3) float32, faces (T, 3) uint32). A glTF scene comes flattened:
    every node's mesh placed by the node's world transform (see :func:`load_mesh_scene` for the
    meshes and their placements apart). Raises bvhforge.Error naming the file and line or glTF
    object on malformed input, or when a gzip file inflates to more than max_decompressed_bytes
    (4 GiB by default)."""
    return _core.load_mesh(path, max_decompressed_bytes)


class MeshScene(NamedTuple):
    """Meshes and their placements (:func:`load_mesh_scene`)."""
    meshes: List[Tuple[np.ndarray, np.ndarray]]  #: (vertices (V, 3) float32, faces (T, 3) uint32) per mesh
    mesh: np.ndarray        #: (I,) uint32, the mesh each instance places
    transforms: np.ndarray  #: (I, 3, 4) float64, row-major object-to-world affine transforms
    names: List[str]        #: the glTF node name of each instance ("" where it has none)


def load_mesh_scene(path: str, max_decompressed_bytes: int = 4 << 30) -> MeshScene:
    """A mesh file as meshes and instances: a glTF file gives each glTF mesh shown in its default
    scene once, and one instance per node that shows it, with the node's world transform
    (EXT_meshopt_compression and KHR_mesh_quantization are read; images are not). An OBJ or PLY
    file gives one mesh placed once, untransformed. Errors as :func:`load_mesh`."""
    meshes, mesh, transforms, names = _core.load_mesh_scene(path, max_decompressed_bytes)
    return MeshScene(meshes, mesh, transforms, names)


def simd8_supported() -> bool:
    """Whether this build traces the CPU's SIMD layout "simd8" (it was built with Google Highway)."""
    return _core.simd8_supported()


def gltf_supported() -> bool:
    """Whether this build reads glTF files (it was built with tinygltf and meshoptimizer)."""
    return _core.gltf_supported()


def load_camera(path: str) -> Camera:
    """A MeshLab camera file (the course's ViewState XML)."""
    return _core.load_camera(path)


def save_camera(camera: Camera, path: str) -> None:
    _core.save_camera(camera, path)


def look_at(eye: Sequence[float], target: Sequence[float], up: Sequence[float] = (0.0, 1.0, 0.0), *,
            fov: float = 45.0, width: int = 1920, height: int = 1080) -> Camera:
    """A pinhole camera at ``eye`` looking at ``target`` (vertical field of view ``fov`` degrees)."""
    return _core.camera_look_at(tuple(eye), tuple(target), tuple(up), fov, width, height)


def primary_rays(camera: Camera) -> Tuple[np.ndarray, np.ndarray]:
    """The camera's rays through each pixel centre (pixel (i, j) at row j * W + i): origins and
    directions (W * H, 3) float32, exactly the rays the frame traces."""
    return _core.primary_rays(camera)


def ao_rays(camera: Camera, frame: "Frame", vertices: Any, faces: Any, samples: int = 8, *, first_sample: int = 0,
            radius: float = math.inf) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The ambient-occlusion rays a frame traces from its primary hits, exactly (the course's
    sampling): origins and directions (n, 3) float32 and each ray's pixel (n,) uint32, a hit
    pixel's `samples` rays from sample `first_sample` in a row, t from 1e-4 to `radius`. `frame`
    is :meth:`Accel.render`'s for this camera over this mesh. For tracing the course's rays with
    another library."""
    return _core.ao_rays(camera, np.ascontiguousarray(_host(frame.face_ids), dtype=np.int32).reshape(-1),
                         np.ascontiguousarray(_host(frame.t), dtype=np.float32).reshape(-1),
                         np.ascontiguousarray(vertices, dtype=np.float32), np.ascontiguousarray(faces, dtype=np.uint32),
                         samples, first_sample, radius)


def procedural_scene(triangles: int = 300_000, seed: int = 1) -> Tuple[np.ndarray, np.ndarray, Optional[Camera]]:
    """The embedded procedural scene (an interior hall with detailed objects): vertices, faces and
    the camera it is meant to be seen from (1920 x 1080)."""
    v, f, view = _core.procedural_scene(triangles, seed)
    camera = None
    if view is not None:
        eye, target, up, fov = view
        camera = look_at(eye, target, up, fov=fov)
    return v, f, camera


def load_workload_scene(name: str, shared_dir: str) -> Tuple[np.ndarray, np.ndarray, Optional[Camera]]:
    """A scene of the standard benchmark workload (sponza, bunny, dragon9, ...) from the shared data
    folder, with its camera."""
    v, f, camera_path = _core.load_workload_scene(name, shared_dir)
    return v, f, (load_camera(camera_path) if camera_path else None)


def denoise_ao(camera: Camera, frame: "Frame", ao: Any = None, samples: int = 8, *, levels: int = 5,
               sigma_ao: float = 4.0, normal_power: int = 16, sigma_plane: float = 1.0) -> np.ndarray:
    """The AO denoiser on the host over a frame rendered with ``normals=True``: its face ids, t and
    normals guide the filter of ``ao`` (default the frame's), an estimate from ``samples`` samples
    per pixel, such as the mean of accumulated frames. With the default parameters, the image
    ``render(denoise=True)`` gives for one frame. ``sigma_ao``: AO differences in standard
    deviations; ``normal_power``: the normal weight's exponent (a power of two); ``sigma_plane``:
    distance from the centre's plane in pixel footprints per pixel of offset. Returns (H, W)
    float32."""
    if frame.normals is None:
        raise Error("denoise_ao: the frame needs its normals (render with normals=True)")
    shape = (camera.height, camera.width)
    return _core.denoise_ao(camera, np.ascontiguousarray(_host(frame.face_ids), dtype=np.int32).reshape(shape),
                            np.ascontiguousarray(_host(frame.t), dtype=np.float32).reshape(shape),
                            np.ascontiguousarray(_host(frame.normals), dtype=np.float32).reshape(shape + (3,)),
                            np.ascontiguousarray(_host(frame.ao if ao is None else ao), dtype=np.float32).reshape(shape),
                            samples, levels, sigma_ao, normal_power, sigma_plane)


def write_face_id_png(face_ids: Any, path: str) -> None:
    """face_ids (H, W) int32 as a PNG, a random colour per id."""
    _core.write_face_id_png(np.ascontiguousarray(_host(face_ids), dtype=np.int32), path)


def write_ao_png(ao: Any, path: str) -> None:
    """ao (H, W) float32 as a greyscale PNG."""
    _core.write_ao_png(np.ascontiguousarray(_host(ao), dtype=np.float32), path)


def _host(x: Any) -> np.ndarray:
    kind = _arrays.framework_of(x)
    if kind == "torch":
        return x.detach().cpu().numpy()
    if kind == "cupy":
        return x.get()
    return np.asarray(x)
