"""Finite heights, however large, give finite and correctly signed normals.

A ridge of h = +-3e38 (near float32's largest value) has slopes whose squares overflow float32,
and differences of neighbours that overflow too; a kernel that scales the slope vector before
squaring it (and takes differences in a range that cannot overflow) still gets the direction
right: the normal leans fully away from the ridge on each side, (-1, 0, ~0) on the rising side
and (+1, 0, ~0) on the falling one. The reference is the float64 reference implementation, in
which these values are ordinary numbers. ``np.testing.assert_allclose`` is called with
``equal_nan=False`` and the outputs are also checked with ``np.isfinite``, so a NaN fails.

Both kernel layouts (``heightnorm.maps.normals_launch.KERNEL_LAYOUT``: the CPU "vector" kernels
and the per-pixel "pixel" kernels a GPU runs) and every output (float normals, 8/16/32-bit packed
maps) are checked.
"""

import numpy as np
import pytest
import reference as ref

import heightnorm as hn
from heightnorm.maps import normals_launch as normals

BIG = np.float32(3e38)
SHAPE = (12, 40)
RIDGE = 20  # the ridge's column (or row)


def ridge(axis: int) -> np.ndarray:
    """-3e38 everywhere but one column (axis 1) or row (axis 0) of +3e38."""
    h = np.full(SHAPE, -BIG, np.float32)
    if axis == 1:
        h[:, RIDGE] = BIG
    else:
        h[RIDGE // 2, :] = BIG
    return h


@pytest.fixture(params=["vector", "pixel"])
def layout(request, monkeypatch):
    monkeypatch.setattr(normals, "KERNEL_LAYOUT", request.param)
    return request.param


def _reference(h, filt, edge):
    return ref.normals(h.astype(np.float64), strength=hn.DEFAULT_STRENGTH, filt=filt, edge=edge)


def _check_float(h, filt):
    got = hn.height_to_normal(h, filter=filt)
    assert np.isfinite(got).all(), f"{np.count_nonzero(~np.isfinite(got))} values not finite"
    np.testing.assert_allclose(got, _reference(h, filt, "wrap"), rtol=0, atol=2e-6,
                               equal_nan=False)


def _check_packed(h, filt, bits):
    got = hn.normal_map(h, bits=bits, filter=filt)
    want = ref.pack(_reference(h, filt, "wrap"), bits)
    assert np.isfinite(got.astype(np.float64)).all()
    # z is ~1e-39 on the flanks: (z + 1) / 2 * top sits on a rounding tie, so one level either way
    tolerance = 1.2e-7 if bits == 32 else 1
    np.testing.assert_allclose(got.astype(np.float64), want.astype(np.float64), rtol=0,
                               atol=tolerance, equal_nan=False)
    top = 1.0 if bits == 32 else 2**bits - 1
    row = got[SHAPE[0] // 2].astype(np.float64)
    # the rising side leans to -x (red 0), the falling side to +x (red full), the crest is flat
    np.testing.assert_allclose([row[RIDGE - 1, 0], row[RIDGE + 1, 0]], [0, top], rtol=0,
                               atol=tolerance)
    np.testing.assert_allclose(row[RIDGE, :2], top / 2, rtol=0, atol=0.5 + 1e-7)


#: one filter of each footprint and weighting is enough: the overflow is in the shared code
FILTERS = ["central", "sobel3", "sobel5"]


@pytest.mark.parametrize("axis", [1, 0])
@pytest.mark.parametrize("filt", FILTERS)
def test_huge_ridge_float_normals(layout, filt, axis):
    _check_float(ridge(axis), filt)


@pytest.mark.parametrize("bits", [8, 16, 32])
@pytest.mark.parametrize("filt", FILTERS)
def test_huge_ridge_packed_maps(layout, filt, bits):
    _check_packed(ridge(1), filt, bits)


@pytest.mark.parametrize("bits", [None, 8, 16, 32])
@pytest.mark.parametrize("filt", FILTERS)
def test_large_finite_ridge_passes_the_same_checks(layout, filt, bits):
    """Far from overflow (h = +-1e18: squares of 1e37) both layouts already pass the checks
    above, which shows that the checks hold for a correct kernel."""
    h = (ridge(1) / BIG * np.float32(1e18)).astype(np.float32)
    if bits is None:
        _check_float(h, filt)
        _check_float((ridge(0) / BIG * np.float32(1e18)).astype(np.float32), filt)
    else:
        _check_packed(h, filt, bits)
