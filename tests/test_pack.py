import numpy as np
import pytest
import reference as ref

import heightnorm as hn


def test_flat_values():
    flat = np.array([[[0.0, 0.0, 1.0]]], np.float32)
    assert hn.pack_normals(flat, bits=8).tolist() == [[[128, 128, 255]]]
    assert hn.pack_normals(flat, bits=16).tolist() == [[[32768, 32768, 65535]]]
    assert hn.pack_normals(flat, bits=32).tolist() == [[[0.5, 0.5, 1.0]]]
    assert hn.pack_normals(flat).dtype == np.uint8


@pytest.mark.parametrize("bits", [8, 16])
def test_round_to_nearest_and_round_trip(rng, bits):
    v = rng.normal(size=(50, 50, 3))
    v[..., 2] = np.abs(v[..., 2])
    n = (v / np.linalg.norm(v, axis=-1, keepdims=True)).astype(np.float32)
    packed = hn.pack_normals(n, bits=bits)
    want = ref.pack(n.astype(np.float64), bits)
    level = (n.astype(np.float64) + 1) / 2 * (2**bits - 1)
    near_tie = np.abs(level - np.floor(level) - 0.5) < 0.02
    assert np.abs(packed.astype(int) - want.astype(int)).max() <= 1
    np.testing.assert_array_equal(packed[~near_tie], want[~near_tie])
    back = hn.unpack_normals(packed)
    np.testing.assert_allclose(np.linalg.norm(back, axis=-1), 1, atol=1e-6)
    step = 2.0 / (2**bits - 1)
    assert np.abs(back - n).max() < 1.5 * step
    top = 2**bits - 1  # before normalisation, unpacking is the exact inverse of packing
    np.testing.assert_array_equal(hn.pack_normals(packed / top * 2 - 1, bits=bits), packed)


def test_unpack_float_and_two_channel():
    n = np.array([[[0.6, 0.0, 0.8]]], np.float32)
    np.testing.assert_allclose(hn.unpack_normals(hn.pack_normals(n, bits=32)), n, atol=1e-6)
    two = hn.pack_normals(n, bits=32)[..., :2]
    np.testing.assert_allclose(hn.unpack_normals(two), n, atol=1e-6)
    assert hn.unpack_normals(np.zeros((1, 1, 3), np.float32) + 0.5).tolist() == [[[0, 0, 1]]]


def test_bad_input():
    with pytest.raises(ValueError):
        hn.pack_normals(np.zeros((2, 2), np.float32))
    with pytest.raises(TypeError):
        hn.pack_normals(np.zeros((2, 2, 3), np.uint8))
    with pytest.raises(ValueError, match="bits"):
        hn.pack_normals(np.zeros((2, 2, 3), np.float32), bits=10)
    with pytest.raises(TypeError):
        hn.unpack_normals(np.zeros((2, 2, 3), np.int32))
