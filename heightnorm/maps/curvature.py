"""Curvature, convexity and concavity of a height field (kernels/maps/curvature.cl).

Definition. As for the normals and :func:`heightnorm.ambient_occlusion`, the surface is
``z = strength * h`` pixels over the pixel grid. Its signed mean curvature, in 1/pixels, is

    H = -div(grad z / sqrt(1 + |grad z|^2)) / 2
      = -((1 + zy^2) zxx - 2 zx zy zxy + (1 + zx^2) zyy) / (2 (1 + zx^2 + zy^2)^(3/2)),

positive on bumps (convex seen from above), negative in dents, 0 on planes; the top of a sphere
of radius R pixels reads 1/R. Derivatives are central differences of the (optionally blurred)
height; ``sigma`` (a Gaussian, pixels) chooses the scale: 0 for the finest, pixel-level
curvature, a few pixels for the broad shapes. Convexity is ``max(H, 0)`` and concavity
``max(-H, 0)``, after the blur.
"""

from __future__ import annotations

import numpy as np
import pyopencl as cl

from ..cl.constants import EDGES
from ..cl.runtime import get_runtime, host_empty
from ..validate import check_choice
from .ao import check_real, check_strength
from .detail import MAX_SIGMA, blur_height
from .normals import DEFAULT_STRENGTH, _prepare_height

__all__ = ["concavity", "convexity", "curvature"]


def curvature(height, *, strength: float = DEFAULT_STRENGTH, sigma: float = 0.0,
              edge: str = "wrap", device=None) -> np.ndarray:
    """Signed mean curvature of the relief, in 1/pixels, positive on bumps.

    Parameters
    ----------
    height : ndarray
        (H, W) float array of heights (finite), the units of :func:`height_to_normal`.
    strength : float
        Heights are ``strength * height`` pixels tall (default 8, as the normal map's).
    sigma : float
        Gaussian blur of the height first, pixels (0: off, the finest curvature; larger values
        give the curvature of broader shapes), 0 to 1000.
    edge : {"wrap", "clamp", "mirror"}
        Pixels beyond the border, as for the normals.
    device : pyopencl.Device or str, optional
        OpenCL device.

    Returns
    -------
    ndarray
        float32 (H, W): the mean curvature H (1/R on a sphere of radius R pixels); see
        :mod:`heightnorm.maps.curvature` for the formula.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> y, x = np.mgrid[-5:6, -5:6]
    >>> cap = np.sqrt(100.0 - x**2 - y**2).astype(np.float32)  # a sphere of radius 10
    >>> round(float(heightnorm.curvature(cap, strength=1.0)[5, 5]), 3)
    0.1
    """
    scale = check_strength(strength)
    sigma = check_real("sigma", sigma, low=0.0, high=MAX_SIGMA)
    check_choice("edge", edge, tuple(EDGES))
    h = _prepare_height(height)
    if not np.isfinite(h).all():
        raise ValueError("height contains NaN or infinite values")
    if sigma > 0:
        h = blur_height(h, sigma=sigma, edge=edge, device=device)
    rows, cols = h.shape
    rt = get_runtime(device)
    out = host_empty((rows, cols), np.float32)
    src = rt.input_buffer(h)
    dst = rt.output_buffer(out)
    kernel = rt.kernel("maps/curvature", "mean_curvature")
    kernel.set_args(src, dst, np.int32(cols), np.int32(rows), np.int32(EDGES[edge]),
                    np.float32(scale))
    event = cl.enqueue_nd_range_kernel(rt.queue, kernel, (cols, rows), None)
    rt.read_into(out, dst, wait_for=[event])
    return out


def convexity(height, *, strength: float = DEFAULT_STRENGTH, sigma: float = 0.0,
              edge: str = "wrap", device=None) -> np.ndarray:
    """The positive part of :func:`curvature`: ``max(H, 0)``, 1/pixels, on ridges and bumps.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> float(heightnorm.convexity(np.zeros((4, 4), np.float32)).max())
    0.0
    """
    return np.maximum(curvature(height, strength=strength, sigma=sigma, edge=edge,
                                device=device), np.float32(0))


def concavity(height, *, strength: float = DEFAULT_STRENGTH, sigma: float = 0.0,
              edge: str = "wrap", device=None) -> np.ndarray:
    """The negated negative part of :func:`curvature`: ``max(-H, 0)``, 1/pixels, in dents.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> float(heightnorm.concavity(np.zeros((4, 4), np.float32)).max())
    0.0
    """
    return np.maximum(-curvature(height, strength=strength, sigma=sigma, edge=edge,
                                 device=device), np.float32(0))
