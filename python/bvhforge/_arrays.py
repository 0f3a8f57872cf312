"""The caller's arrays as bvhforge sees them: which framework and device they belong to, how to
pass them to the compiled core without a copy, and how to allocate results beside them.

PyTorch and CuPy arrays, and any object with ``__cuda_array_interface__``, travel as descriptor
tuples (pointer, element type, rows, cols, row stride and column stride in bytes, memory kind,
device): no DLPack capsule per call. NumPy, JAX and other arrays go to nanobind as they are
(buffer protocol or ``__dlpack__``). Nothing is copied either way.
"""

from __future__ import annotations

import sys
from typing import Any, Optional, Tuple

import numpy as np

# Element type codes of bvhforge::ScalarType (include/bvhforge/view.h).
FLOAT32, FLOAT64, INT32, INT64, UINT32, UINT8 = range(6)
_NUMPY_CODES = {
    np.dtype(np.float32): FLOAT32,
    np.dtype(np.float64): FLOAT64,
    np.dtype(np.int32): INT32,
    np.dtype(np.int64): INT64,
    np.dtype(np.uint32): UINT32,
    np.dtype(np.uint8): UINT8,
    np.dtype(np.bool_): UINT8,
}
_NUMPY_OF_CODE = {FLOAT32: np.float32, FLOAT64: np.float64, INT32: np.int32, INT64: np.int64, UINT32: np.uint32, UINT8: np.bool_}

# cudaStreamLegacy: how the core is told "the legacy default stream", which frameworks call 0
# (the core's own 0 means "the Accel's own stream").
LEGACY_STREAM = 1


def framework_of(x: Any) -> str:
    """'torch', 'cupy', 'jax', 'numpy', 'cai' (only __cuda_array_interface__) or 'other'."""
    module = type(x).__module__
    if module.startswith("torch"):
        return "torch"
    if module.startswith("cupy"):
        return "cupy"
    if module.startswith("jax"):
        return "jax"
    if isinstance(x, np.ndarray):
        return "numpy"
    if hasattr(x, "__cuda_array_interface__"):
        return "cai"
    return "other"


def _torch():
    return sys.modules["torch"]


_TORCH_CODES: dict = {}


def _torch_code(dtype) -> int:
    code = _TORCH_CODES.get(dtype)
    if code is not None:
        return code
    if not _TORCH_CODES:
        torch = _torch()
        _TORCH_CODES.update({torch.float32: FLOAT32, torch.float64: FLOAT64, torch.int32: INT32, torch.int64: INT64,
                             torch.uint8: UINT8, torch.bool: UINT8})
        if hasattr(torch, "uint32"):
            _TORCH_CODES[torch.uint32] = UINT32
    try:
        return _TORCH_CODES[dtype]
    except KeyError:
        raise TypeError(f"unsupported element type {dtype}; use float32, float64, int32, int64, uint32 or uint8") from None


def _check_dims(name: str, ndim: int) -> None:
    if ndim not in (1, 2):
        raise ValueError(f"{name}: expected a 1- or 2-dimensional array, got {ndim} dimensions")


def torch_descriptor(x: Any, name: str):
    """descriptor() of a torch.Tensor."""
    ndim = x.dim()
    if ndim != 1 and ndim != 2:
        _check_dims(name, ndim)
    cuda = x.is_cuda
    if not cuda and x.device.type != "cpu":
        raise ValueError(f"{name}: tensors on {x.device.type} are not supported (cpu or cuda)")
    es = x.element_size()
    st = x.stride()
    shape = x.shape
    if ndim == 2:
        return (x.data_ptr(), _torch_code(x.dtype), shape[0], shape[1], st[0] * es, st[1] * es, 1 if cuda else 0,
                x.get_device() if cuda else 0)
    return (x.data_ptr(), _torch_code(x.dtype), shape[0], 1, st[0] * es, es, 1 if cuda else 0, x.get_device() if cuda else 0)


def torch_current_stream(device_index: int) -> int:
    """PyTorch's current stream on a device, as the core takes it (the raw pointer, without a
    Stream object where this torch offers it)."""
    torch = _torch()
    raw = getattr(torch._C, "_cuda_getCurrentRawStream", None)
    s = raw(device_index) if raw else torch.cuda.current_stream(device_index).cuda_stream
    return s if s else LEGACY_STREAM


def descriptor(x: Any, name: str, device_hint: int = 0):
    """What the core takes for array `x` (see the module docstring)."""
    kind = framework_of(x)
    if kind == "torch":
        return torch_descriptor(x, name)
    if kind == "cupy":
        _check_dims(name, x.ndim)
        code = _NUMPY_CODES.get(np.dtype(x.dtype))
        if code is None:
            raise TypeError(f"{name}: unsupported element type {x.dtype}")
        st = x.strides
        return (x.data.ptr, code, x.shape[0], x.shape[1] if x.ndim == 2 else 1, st[0],
                st[1] if x.ndim == 2 else x.itemsize, 1, x.device.id)
    if kind == "cai":
        cai = x.__cuda_array_interface__
        shape = tuple(cai["shape"])
        _check_dims(name, len(shape))
        dt = np.dtype(cai["typestr"])
        code = _NUMPY_CODES.get(dt)
        if code is None:
            raise TypeError(f"{name}: unsupported element type {dt}")
        strides = cai.get("strides")
        if strides is None:  # C-contiguous
            strides = (dt.itemsize * (shape[1] if len(shape) == 2 else 1), dt.itemsize)[: len(shape)]
        return (cai["data"][0], code, shape[0], shape[1] if len(shape) == 2 else 1, strides[0],
                strides[1] if len(shape) == 2 else dt.itemsize, 1, device_hint)
    if kind == "jax":
        x.block_until_ready()  # JAX has no stream to share: its producer must be done
    return x  # NumPy, JAX and the rest: nanobind imports them


def device_of(x: Any) -> str:
    """The bvhforge device name of the memory `x` lives in ("cpu", "cuda:N")."""
    kind = framework_of(x)
    if kind == "torch":
        return "cpu" if x.device.type == "cpu" else f"cuda:{x.device.index or 0}"
    if kind == "cupy":
        return f"cuda:{x.device.id}"
    if kind == "cai":
        return "cuda:0"
    if kind == "jax":
        dev = next(iter(x.devices()))
        return "cpu" if dev.platform == "cpu" else f"cuda:{dev.id}"
    return "cpu"


def current_stream(x: Any) -> int:
    """The stream the framework of `x` is working on, as the core takes it (0: the Accel's own)."""
    kind = framework_of(x)
    if kind == "torch" and x.is_cuda:
        return torch_current_stream(x.get_device())
    if kind == "cupy":
        import cupy

        s = cupy.cuda.get_current_stream().ptr
        return s if s else LEGACY_STREAM
    return 0


def as_stream(stream: Any) -> int:
    """An explicit stream= argument: an int (cudaStream_t), or a torch / CuPy stream object."""
    if stream is None:
        return 0
    if isinstance(stream, int):
        return stream if stream else LEGACY_STREAM
    for attr in ("cuda_stream", "ptr"):
        if hasattr(stream, attr):
            s = int(getattr(stream, attr))
            return s if s else LEGACY_STREAM
    raise TypeError(f"stream: expected an int or a torch / CuPy stream, got {type(stream).__name__}")


class Allocator:
    """Results in the framework and on the device of a reference array."""

    def __init__(self, like: Any, accel_device: str):
        self.kind = framework_of(like)
        self.like = like
        self.accel_device = accel_device
        if self.kind in ("other", "cai"):
            # No allocator of its own: results where the Accel works (CuPy on a GPU if present).
            self.kind = "numpy" if accel_device == "cpu" else self._gpu_framework()
        if self.kind == "jax" and device_of(like) == "cpu":
            self.kind = "jax-cpu"

    @staticmethod
    def _gpu_framework() -> str:
        if "torch" in sys.modules:
            return "torch-default"
        if "cupy" in sys.modules:
            return "cupy-default"
        return "jax" if "jax" in sys.modules else "numpy"

    def empty(self, shape: Tuple[int, ...], code: int):
        np_type = _NUMPY_OF_CODE[code]
        if self.kind == "torch" or self.kind == "torch-default":
            torch = _torch()
            types = {FLOAT32: torch.float32, FLOAT64: torch.float64, INT32: torch.int32, INT64: torch.int64,
                     UINT8: torch.bool}
            device = self.like.device if self.kind == "torch" else self.accel_device
            return torch.empty(shape, dtype=types[code], device=device)
        if self.kind == "cupy" or self.kind == "cupy-default":
            import cupy

            if self.kind == "cupy":
                with self.like.device:
                    return cupy.empty(shape, dtype=np_type)
            return cupy.empty(shape, dtype=np_type)
        if self.kind == "jax":
            from . import _core

            dev = int(device_of(self.like).split(":")[1])
            rows, cols = (shape[0], shape[1]) if len(shape) == 2 else (shape[0], 1)
            return _core.device_empty_jax(code, rows, cols, dev)
        return np.empty(shape, dtype=np_type)

    def finish(self, x: Any) -> Any:
        """Results of kind jax-cpu come back as JAX arrays (computed in NumPy)."""
        if self.kind == "jax-cpu":
            import jax.numpy as jnp

            return jnp.asarray(x)
        return x


def optional_float_array(x: Any, name: str, device_hint: int) -> Any:
    """tmin / tmax: a Python number stays a number, an array becomes a descriptor."""
    if x is None:
        return None
    if isinstance(x, (int, float)):
        return float(x)
    return descriptor(x, name, device_hint)

