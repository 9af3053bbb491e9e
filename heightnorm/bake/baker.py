"""``heightnorm.bake``: a high-poly mesh's detail baked into a low-poly mesh's UV layout.

For every texel of the low poly's UV layout (:mod:`heightnorm.bake.raster`) and each of
``samples`` points inside it, a ray leaves the low-poly surface point P along its interpolated
(smooth) normal N, or toward the matching cage point. The high poly is searched within a
window: from ``extrusion`` in front of P (the cage) back to ``max_distance`` from there, and the
hit nearest to the low surface, in front or behind, is taken (``forward_only``: the first hit
coming from the cage, as Blender does). The high poly's interpolated normal h is written in the
low poly's MikkTSpace frame as the exact inverse of the renderer's decoding
``n = normalize(x T + y B + z N)`` with the interpolated, unnormalised T and N and the
per-pixel bitangent ``B = w cross(N, T)`` (as Blender and Unity decode). The samples that hit
are averaged; texels none of whose samples hit are *misses*: counted, optionally returned as a
mask, and filled from their neighbours. Charts then grow by ``margin`` texels (padding),
never overwriting a covered texel.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass

import numpy as np
import pyopencl as cl

from ..cl.runtime import get_runtime
from ..maps.pack import pack_normals
from ..mesh.bvh import build_bvh
from ..mesh.loading import TriangleMesh, load_mesh
from ..validate import check_choice
from .fill import dilate_mask, fill_fronts
from .raster import rasterize_uvs

__all__ = ["BAKE_MAPS", "BakeResult", "DEFAULT_EXTRUSION_FRACTION", "bake", "sample_offsets"]

#: Maps :func:`bake` can make.
BAKE_MAPS = ("normal", "height", "ao")
#: Default extrusion: this fraction of the low poly's bounding-box diagonal.
DEFAULT_EXTRUSION_FRACTION = 0.02
#: Default max_distance: this many extrusions (the window reaches as far behind the low
#: surface as in front of it).
DEFAULT_DISTANCE_FACTOR = 2.0
#: Default ambient-occlusion ray length: this fraction of the high poly's bounding-box diagonal.
DEFAULT_AO_FRACTION = 0.1
#: Texels per kernel launch (progress and cancellation granularity).
_BATCH = 1 << 18


@dataclass(frozen=True, eq=False)
class BakeResult:
    """What :func:`bake` returns."""

    normal: np.ndarray  #: float32 (H, W, 3) unit tangent-space normals, in ``convention``
    height: np.ndarray | None  #: float32 (H, W): mean signed distance high - low along the ray
    ao: np.ndarray | None  #: float32 (H, W): ambient occlusion, 1 = open
    coverage: np.ndarray  #: bool (H, W): texels of the low poly's UV layout
    miss_mask: np.ndarray  #: bool (H, W): covered texels none of whose rays hit
    convention: str
    rays: int  #: rays cast for the normal map (texels x samples)
    bvh_seconds: float  #: time to build the high poly's hierarchy
    bake_seconds: float  #: time of the kernels

    @property
    def misses(self) -> int:
        """Covered texels none of whose rays hit the high poly."""
        return int(self.miss_mask.sum())

    def packed_normal(self, bits: int = 8) -> np.ndarray:
        """The normal map packed for a file (flat = (128, 128, 255) at 8 bits)."""
        return pack_normals(self.normal, bits=bits)


def sample_offsets(samples: int) -> np.ndarray:
    """float32 (samples, 2) positions inside a texel (x right, y down, in [0, 1)).

    One sample is the centre; more follow a rotated grid (a Fibonacci lattice) so that the
    mean converges as samples grow.

    Examples
    --------
    >>> from heightnorm.bake.baker import sample_offsets
    >>> sample_offsets(1).tolist()
    [[0.5, 0.5]]
    """
    if samples == 1:
        return np.array([[0.5, 0.5]], np.float32)
    j = np.arange(samples)
    golden = (math.sqrt(5.0) - 1.0) / 2.0
    return np.stack([(j + 0.5) / samples, (0.5 + j * golden) % 1.0], axis=1).astype(np.float32)


def _as_mesh(name: str, value) -> TriangleMesh:
    if isinstance(value, TriangleMesh):
        return value
    if isinstance(value, (str, os.PathLike)):
        return load_mesh(value)
    raise TypeError(f"{name} must be a path or a TriangleMesh, not {type(value).__name__}")


def _positive(name: str, value, *, allow_none=True) -> float | None:
    if value is None and allow_none:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise TypeError(f"{name} must be a number, not {type(value).__name__}")
    value = float(value)
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive finite number, not {value!r}")
    return value


def _size(value) -> tuple[int, int]:
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        w = h = int(value)
    elif isinstance(value, (tuple, list)) and len(value) == 2:
        w, h = (int(v) for v in value)
    else:
        raise TypeError(f"size must be an int or (width, height), not {value!r}")
    if not (1 <= w <= 16384 and 1 <= h <= 16384):
        raise ValueError(f"size must be 1-16384 texels per side, not {w}x{h}")
    return w, h


def _corners4(values: np.ndarray) -> np.ndarray:
    """(M, 3, k) -> float32 (M * 3, 4), zero padded."""
    out = np.zeros((values.shape[0] * 3, 4), np.float32)
    out[:, :values.shape[2]] = values.reshape(-1, values.shape[2])
    return out


def bake(high, low, *, size=1024, extrusion=None, max_distance=None, cage=None,
         forward_only: bool = False, samples: int = 1, margin: int = 16,
         convention: str = "opengl", maps=("normal",), ao_rays: int = 16,
         ao_distance=None, device=None, progress=None) -> BakeResult:
    """Bake the high-poly mesh's normals (and height, AO) into the low poly's UV layout.

    Parameters
    ----------
    high : str, os.PathLike or TriangleMesh
        The detailed mesh (UVs not needed; STL is fine).
    low : str, os.PathLike or TriangleMesh
        The mesh whose UV layout is baked; needs UVs. Its tangents are the file's or
        MikkTSpace's.
    size : int or (int, int)
        Width and height of the maps in texels.
    extrusion : float, optional
        How far in front of the low surface (along its smooth normal) rays start, in the
        meshes' units; default 2% of the low poly's bounding-box diagonal. Ignored with a cage.
    max_distance : float, optional
        How far rays search from their start, back toward and past the low surface; default
        twice the extrusion (with a cage: twice the largest cage distance).
    cage : str, os.PathLike or TriangleMesh, optional
        A copy of the low poly (same triangles) pushed outward: rays go from the cage point
        toward the low point, so hard edges leave no gaps.
    forward_only : bool
        Take the first hit coming from the cage (Blender's rule) instead of the hit nearest to
        the low surface on either side.
    samples : int
        Rays per texel (1-64), averaged.
    margin : int
        Texels by which each UV chart is grown (padding against mip-map bleeding).
    convention : {"opengl", "directx"}
        Y+ (OpenGL, Blender, Unity, glTF) or Y- (DirectX, Unreal) normal map.
    maps : sequence of {"normal", "height", "ao"}
        Which maps to make ("normal" always is).
    ao_rays : int
        Ambient-occlusion rays per sample (cosine-weighted, from the high-poly hit).
    ao_distance : float, optional
        Length of the AO rays; default 10% of the high poly's bounding-box diagonal.
    device : optional
        OpenCL device or spec string.
    progress : callable, optional
        Called as ``progress(done, total)`` with counts of texels.

    Returns
    -------
    BakeResult
        The maps (float32), the coverage and miss masks, the miss count and timings.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> from heightnorm.mesh.loading import TriangleMesh
    >>> p = [[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]]
    >>> plane = TriangleMesh.from_arrays(p, [[0, 1, 2], [0, 2, 3]],
    ...                                  uvs=[[0, 0], [1, 0], [1, 1], [0, 1]])
    >>> result = heightnorm.bake(plane, plane, size=16)
    >>> result.packed_normal()[8, 8].tolist(), result.misses
    ([128, 128, 255], 0)
    """
    high_mesh = _as_mesh("high", high)
    low_mesh = _as_mesh("low", low)
    width, height = _size(size)
    if low_mesh.uvs is None:
        raise ValueError(f"low{' ' + low_mesh.name if low_mesh.name else ''}: has no UVs to "
                         f"bake into")
    check_choice("convention", convention, ("opengl", "directx"))
    if isinstance(maps, str):
        maps = tuple(m.strip() for m in maps.split(","))
    maps = tuple(maps)
    for m in maps:
        check_choice("maps", m, BAKE_MAPS)
    for name, value, low_v, high_v in (("samples", samples, 1, 64), ("margin", margin, 0, 4096),
                                       ("ao_rays", ao_rays, 1, 1024)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or \
                not low_v <= value <= high_v:
            raise ValueError(f"{name} must be an integer {low_v}-{high_v}, not {value!r}")
    if not isinstance(forward_only, bool):
        raise TypeError(f"forward_only must be True or False, not {forward_only!r}")
    extrusion = _positive("extrusion", extrusion)
    max_distance = _positive("max_distance", max_distance)
    ao_distance = _positive("ao_distance", ao_distance)
    cage_mesh = None if cage is None else _as_mesh("cage", cage)
    if cage_mesh is not None and (cage_mesh.triangles.shape != low_mesh.triangles.shape):
        raise ValueError(f"cage must have the low poly's triangles ({low_mesh.triangle_count}),"
                         f" not {cage_mesh.triangle_count}")

    lo, hi = low_mesh.bounds
    diagonal = float(np.linalg.norm(hi - lo)) or 1.0
    if extrusion is None:
        extrusion = DEFAULT_EXTRUSION_FRACTION * diagonal
    low_tri = low_mesh.triangles.astype(np.int64)
    low_p = low_mesh.positions[low_tri]
    cage_p = None
    if cage_mesh is not None:
        cage_p = cage_mesh.positions[cage_mesh.triangles.astype(np.int64)]
        reach = float(np.linalg.norm(cage_p - low_p, axis=-1).max())
        if max_distance is None:
            max_distance = DEFAULT_DISTANCE_FACTOR * max(reach, 1e-6 * diagonal)
    if max_distance is None:
        max_distance = DEFAULT_DISTANCE_FACTOR * extrusion
    if "ao" in maps and ao_distance is None:
        hlo, hhi = high_mesh.bounds
        ao_distance = DEFAULT_AO_FRACTION * (float(np.linalg.norm(hhi - hlo)) or 1.0)

    tri_of, _ = rasterize_uvs(low_mesh.uvs[low_tri], width, height, device=device)
    coverage = tri_of >= 0
    texels = np.flatnonzero(coverage).astype(np.int32)
    texel_tri = tri_of.reshape(-1)[texels].astype(np.int32)

    bvh = build_bvh(high_mesh.positions, high_mesh.triangles, device=device)
    high_n = high_mesh.normals[high_mesh.triangles.astype(np.int64)[bvh.tri_index]]

    rt = get_runtime(device)
    ao_count = ao_rays if "ao" in maps else 0
    defines = (bvh.stack_define, f"SAMPLES={samples}", f"AO_RAYS={ao_count}") + \
        (("CAGE",) if cage_p is not None else ())
    kernel = rt.kernel("bake/bake", "bake_texels", defines)
    tangents = low_mesh.corner_tangents()
    low_uv = np.ascontiguousarray(low_mesh.uvs[low_tri].reshape(-1, 2), np.float32)
    host_arrays = [  # kept alive while the kernels read them
        _corners4(low_p), _corners4(low_mesh.normals[low_tri]),
        np.ascontiguousarray(tangents.reshape(-1, 4), np.float32),
        _corners4(cage_p) if cage_p is not None else np.zeros(4, np.float32),
        bvh.nodes, bvh.tris, _corners4(high_n), sample_offsets(samples)]
    inputs = [rt.input_buffer(a) for a in host_arrays]
    uv_buffer = rt.input_buffer(low_uv)
    n = len(texels)
    mean_hits = np.zeros((n, 4), np.float32)  # renormalised mean normal, hits
    height_sum = np.zeros(n, np.float32)
    ao_sum = np.zeros(n, np.float32)
    start = time.perf_counter()
    for first in range(0, n, _BATCH):
        last = min(n, first + _BATCH)
        out = [mean_hits[first:last], height_sum[first:last], ao_sum[first:last]]
        out_bufs = [rt.output_buffer(a) for a in out]
        batch_in = [rt.input_buffer(texels[first:last]), rt.input_buffer(texel_tri[first:last])]
        kernel.set_args(
            *batch_in, np.int32(width), np.int32(height), uv_buffer,
            *inputs[:4], *inputs[4:7], inputs[7], np.float32(extrusion),
            np.float32(max_distance), np.int32(forward_only), np.float32(ao_distance or 1.0),
            *out_bufs)
        event = cl.enqueue_nd_range_kernel(rt.queue, kernel, (last - first,), None)
        for arr, buf in zip(out, out_bufs, strict=True):
            rt.read_into(arr, buf, wait_for=[event])
        if progress is not None:
            progress(last, n)
    bake_seconds = time.perf_counter() - start

    hits = mean_hits[:, 3]
    hit = hits > 0
    miss_mask = np.zeros(width * height, bool)
    miss_mask[texels[~hit]] = True
    miss_mask = miss_mask.reshape(height, width)
    known = np.zeros(width * height, bool)
    known[texels[hit]] = True
    known = known.reshape(height, width)
    target = dilate_mask(coverage, margin) if margin else coverage

    normal = np.zeros((height * width, 3), np.float32)
    normal[:, 2] = 1.0
    normal[texels[hit]] = mean_hits[hit, :3]  # the kernel's renormalised means
    normal = normal.reshape(height, width, 3)
    filled = fill_fronts(normal, known, target) & ~known
    means = normal[filled]  # means of unit vectors: renormalise
    length = np.linalg.norm(means, axis=1, keepdims=True)
    normal[filled] = np.where(length > 0, means / np.where(length > 0, length, 1), [0, 0, 1])
    if convention == "directx":
        normal[..., 1] = -normal[..., 1]

    def scalar_map(sum_values, fill_value):
        out = np.full((height * width, 1), fill_value, np.float32)
        out[texels[hit], 0] = sum_values[hit] / hits[hit]
        out = out.reshape(height, width, 1)
        fill_fronts(out, known, target)
        return out[..., 0]

    height_map = scalar_map(height_sum, 0.0) if "height" in maps else None
    ao_map = scalar_map(ao_sum, 1.0) if "ao" in maps else None
    return BakeResult(normal=normal, height=height_map, ao=ao_map, coverage=coverage,
                      miss_mask=miss_mask, convention=convention, rays=n * samples,
                      bvh_seconds=bvh.build_seconds, bake_seconds=bake_seconds)
