"""Property-based tests (hypothesis) over shapes, dtypes and parameters."""

import numpy as np
import reference as ref
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

import heightnorm as hn

SETTINGS = settings(max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

shapes = st.tuples(st.integers(1, 160), st.integers(1, 160))
filters = st.sampled_from(list(hn.FILTERS))
edges = st.sampled_from(list(hn.EDGES))
strengths = st.floats(-50, 50, allow_nan=False)


def heights(dtype=np.float32):
    return shapes.flatmap(lambda s: arrays(dtype, s, elements=st.floats(
        -4, 4, allow_nan=False, width=32)))


@SETTINGS
@given(h=heights(), filt=filters, edge=edges, s=strengths)
def test_finite_unit_length(h, filt, edge, s):
    n = hn.height_to_normal(h, strength=s, filter=filt, edge=edge)
    assert np.isfinite(n).all()
    np.testing.assert_allclose(np.linalg.norm(n.astype(np.float64), axis=-1), 1, atol=2e-6)
    assert (n[..., 2] > 0).all()


@SETTINGS
@given(shape=shapes, value=st.floats(-1e3, 1e3, allow_nan=False), filt=filters, edge=edges)
def test_constant_is_flat(shape, value, filt, edge):
    n = hn.height_to_normal(np.full(shape, value, np.float32), filter=filt, edge=edge)
    np.testing.assert_array_equal(n, np.broadcast_to(np.float32([0, 0, 1]), n.shape))


@SETTINGS
@given(h=heights(), filt=filters, edge=edges, s=strengths)
def test_left_right_mirror_negates_x(h, filt, edge, s):
    n = hn.height_to_normal(h, strength=s, filter=filt, edge=edge)
    m = hn.height_to_normal(h[:, ::-1], strength=s, filter=filt, edge=edge)
    np.testing.assert_allclose(m[:, ::-1] * [-1, 1, 1], n, atol=1e-6)


@SETTINGS
@given(h=heights(), filt=filters, edge=edges, s=strengths)
def test_directx_is_opengl_with_y_negated(h, filt, edge, s):
    gl = hn.height_to_normal(h, strength=s, filter=filt, edge=edge)
    dx = hn.height_to_normal(h, strength=s, filter=filt, edge=edge, convention="directx")
    np.testing.assert_array_equal(dx * [1, -1, 1], gl)


@SETTINGS
@given(h=heights(), filt=filters, dy=st.integers(-200, 200), dx=st.integers(-200, 200))
def test_wrap_shift_equivariant(h, filt, dy, dx):
    n = hn.height_to_normal(h, filter=filt, edge="wrap")
    r = hn.height_to_normal(np.roll(h, (dy, dx), (0, 1)), filter=filt, edge="wrap")
    np.testing.assert_array_equal(r, np.roll(n, (dy, dx), (0, 1)))


@SETTINGS
@given(data=st.data(), dtype=st.sampled_from([np.uint8, np.uint16, np.float16, np.float32]),
       channels=st.sampled_from([None, 1, 2, 3, 4]), bits=st.sampled_from([8, 16, 32]),
       filt=filters, edge=edges)
def test_image_dtypes_pack_consistently(data, dtype, channels, bits, filt, edge):
    shape = data.draw(shapes) + (() if channels is None else (channels,))
    if np.dtype(dtype).kind == "u":
        img = data.draw(arrays(dtype, shape))
    else:
        img = data.draw(arrays(dtype, shape, elements=st.floats(0, 1, width=16)))
    packed = hn.normal_map(img, bits=bits, filter=filt, edge=edge)
    n = hn.height_to_normal(hn.height_from_image(img), filter=filt, edge=edge)
    ref.assert_packs_normals(packed, n, hn.pack_normals(n, bits=bits), bits)


def test_ci_runs_are_derandomised():
    """Under CI (see conftest.py) every property test draws the same examples each run."""
    import os

    ci = os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")
    profile = os.environ.get("HYPOTHESIS_PROFILE") or ("ci" if ci else "dev")
    assert SETTINGS.derandomize == (profile == "ci")
