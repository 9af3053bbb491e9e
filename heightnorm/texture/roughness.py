"""Roughness mips from normal variance: the length lost by averaging normals widens the lobe.

A mip texel stands for many base texels whose normals spread; shading it with the base roughness
and the averaged normal makes distant bumpy surfaces sparkle. The averaged length L = |Na| <= 1
measures the spread, and two standard mappings turn it into extra roughness (perceptual
roughness r, alpha = r^2):

- ``"toksvig"`` (Toksvig 2005): alpha'^2 = alpha^2 + (1 - L) / L;
- ``"vmf"`` (Filament's roughness prefilter, a von Mises-Fisher fit):
  kappa = (3L - L^3) / (1 - L^2), alpha'^2 = alpha^2 + 2 / kappa.
"""

from __future__ import annotations

import numpy as np

from ..validate import check_choice
from .mips import MIP_EDGES, downsample, mip_sizes, normal_mips

__all__ = ["ROUGHNESS_METHODS", "roughness_mips", "variance_from_length"]

ROUGHNESS_METHODS = ("vmf", "toksvig")

#: Lengths this close to 1 are treated as 1 (no spread), so a flat map keeps its roughness
#: exactly despite float rounding of the averages.
_LENGTH_EPS = 1e-6


def variance_from_length(length, *, method: str = "vmf") -> np.ndarray:
    """The alpha^2 to add for averaged-normal lengths ``length`` (0 where L = 1).

    Examples
    --------
    >>> from heightnorm.texture.roughness import variance_from_length
    >>> float(variance_from_length(1.0)), round(float(variance_from_length(0.9)), 4)
    (0.0, 0.1928)
    """
    check_choice("method", method, ROUGHNESS_METHODS)
    L = np.clip(np.asarray(length, np.float64), 1e-6, 1.0)
    spread = L < 1.0 - _LENGTH_EPS
    Ls = np.where(spread, L, 0.5)
    if method == "toksvig":
        extra = (1.0 - Ls) / Ls
    else:
        kappa = (3.0 * Ls - Ls ** 3) / (1.0 - Ls ** 2)
        extra = 2.0 / kappa
    return np.where(spread, extra, 0.0)


def roughness_mips(normals, roughness, *, method: str = "vmf", edge: str = "wrap",
                   filter: str = "box") -> list[np.ndarray]:
    """Roughness per mip level of ``normals``, widened by the spread of the averaged normals.

    Parameters
    ----------
    normals : ndarray
        (H, W, 3) float unit normals or a packed uint8/uint16 map, as for
        :func:`heightnorm.normal_mips`.
    roughness : float or ndarray
        Base perceptual roughness r in [0, 1] (alpha = r^2): a scalar, or an (H, W) map (its
        alpha^2 is averaged down the chain with the same filter).
    method : {"vmf", "toksvig"}
        How the averaged length L becomes extra alpha^2: "vmf" (default, Filament) 2 / kappa with
        kappa = (3L - L^3) / (1 - L^2); "toksvig" (1 - L) / L.
    edge, filter
        As for :func:`heightnorm.normal_mips`.

    Returns
    -------
    list of ndarray
        float32 (h, w) roughness per level in [0, 1]; level 0 is ``roughness``. Each texel is at
        least the mean of the four (footprint) texels above it, so roughness never decreases
        down the chain, and a flat map keeps the base roughness exactly.

    Examples
    --------
    >>> import numpy as np, heightnorm
    >>> flat = np.zeros((4, 4, 3)); flat[..., 2] = 1
    >>> [float(r[0, 0]) for r in heightnorm.roughness_mips(flat, 0.5)]
    [0.5, 0.5, 0.5]
    """
    check_choice("method", method, ROUGHNESS_METHODS)
    check_choice("edge", edge, MIP_EDGES)
    levels, lengths = normal_mips(normals, edge=edge, filter=filter, return_lengths=True)
    shape = levels[0].shape[:2]
    if isinstance(roughness, (int, float, np.floating, np.integer)) and \
            not isinstance(roughness, bool):
        base = np.full(shape, float(roughness), np.float64)
    elif isinstance(roughness, np.ndarray):
        base = roughness.astype(np.float64)
        if base.ndim == 3 and base.shape[2] == 1:
            base = base[..., 0]
        if roughness.dtype.kind == "u":
            base = base / np.iinfo(roughness.dtype).max
        if base.shape != shape:
            raise ValueError(f"roughness map must match the normal map's size {shape[1]}x"
                             f"{shape[0]}, not shape {roughness.shape}")
    else:
        raise TypeError(f"roughness must be a number or an (H, W) array, not "
                        f"{type(roughness).__name__}")
    if not np.isfinite(base).all() or base.min() < 0 or base.max() > 1:
        raise ValueError("roughness must be in [0, 1] (perceptual roughness, alpha = r^2)")
    out = [base.astype(np.float32)]
    alpha2 = base ** 4
    previous = base
    for size, length in zip(mip_sizes(*shape)[1:], lengths[1:], strict=True):
        alpha2 = downsample(alpha2, size, filter="box", edge=edge)
        extra = variance_from_length(length, method=method)
        widened = np.clip(alpha2 + extra, 0.0, 1.0) ** 0.25
        # the mean of the footprint's roughness above: where nothing spread it is the answer
        # (so a flat map keeps its roughness exactly), elsewhere a floor (never decreasing)
        floor = downsample(previous, size, filter="box", edge=edge)
        r = np.where(extra > 0, np.maximum(widened, floor), floor)
        previous = r
        out.append(np.clip(r, 0.0, 1.0).astype(np.float32))
    return out
