"""normal_mips and roughness_mips against float64 references and analytic maps."""

import numpy as np
import pytest
from texture_maps import angle_deg, fbm_normals, unit

import heightnorm
from heightnorm.texture.mips import mip_sizes
from heightnorm.texture.roughness import variance_from_length

FILTER_EDGES = [("box", "wrap"), ("box", "clamp"), ("kaiser", "wrap"), ("kaiser", "clamp")]


@pytest.mark.parametrize("shape", [(64, 64), (37, 50), (1, 9), (5, 1)])
def test_level_sizes(shape):
    flat = np.zeros(shape + (3,), np.float32)
    flat[..., 2] = 1
    levels = heightnorm.normal_mips(flat)
    assert [lv.shape[:2] for lv in levels] == mip_sizes(*shape)
    assert levels[-1].shape[:2] == (1, 1)
    assert all(lv.dtype == np.float32 for lv in levels)


@pytest.mark.parametrize("filter,edge", FILTER_EDGES)
@pytest.mark.parametrize("shape", [(32, 32), (23, 40)])
def test_flat_stays_exactly_flat(filter, edge, shape):
    flat = np.zeros(shape + (3,), np.float32)
    flat[..., 2] = 1
    for level in heightnorm.normal_mips(flat, filter=filter, edge=edge):
        assert (level == np.array([0, 0, 1], np.float32)).all()
    for level in heightnorm.roughness_mips(flat, 0.35, filter=filter, edge=edge):
        assert (level == np.float32(0.35)).all()


@pytest.mark.parametrize("filter,edge", FILTER_EDGES)
def test_constant_tilt_within_half_a_degree(filter, edge):
    n = unit([0.3, -0.2, 0.9])
    packed = heightnorm.pack_normals(np.broadcast_to(n, (40, 24, 3)).astype(np.float32))
    for level in heightnorm.normal_mips(packed, filter=filter, edge=edge):
        # the packed input is 8-bit: its own tilt error is part of the budget
        assert angle_deg(level, n).max() < 0.5


def test_box_levels_equal_the_float64_mean_renormalised(rng):
    n = unit(rng.normal(size=(16, 16, 3)) + [0, 0, 3])
    levels, lengths = heightnorm.normal_mips(n.astype(np.float32), return_lengths=True)
    ref = n
    for k in range(1, len(levels)):
        mean = ref.reshape(ref.shape[0] // 2, 2, ref.shape[1] // 2, 2, 3).mean(axis=(1, 3))
        ref = unit(mean)
        np.testing.assert_allclose(levels[k], ref, atol=1e-6)
        # lengths: the base normals averaged over the level's footprint
        f = 2 ** k
        base_mean = n.reshape(16 // f, f, 16 // f, f, 3).mean(axis=(1, 3))
        np.testing.assert_allclose(lengths[k], np.linalg.norm(base_mean, axis=-1), atol=2e-7)
    assert (lengths[0] == 1).all()


def test_odd_sizes_weigh_by_area():
    # 3 texels -> 1: weights 1/3 each (the box spans the whole row)
    n = np.array([[[0.6, 0, 0.8], [0, 0, 1], [-0.6, 0, 0.8]]], np.float32)
    levels = heightnorm.normal_mips(n)
    assert levels[1].shape == (1, 1, 3)
    np.testing.assert_allclose(levels[1][0, 0], [0, 0, 1], atol=1e-7)
    # 5 -> 2: texel 2 is split between both outputs
    n5 = unit([[[k - 2.0, 0, 4.0] for k in range(5)]])
    out = heightnorm.normal_mips(n5.astype(np.float32))[1]
    w = np.array([[1, 1, 0.5, 0, 0], [0, 0, 0.5, 1, 1]]) / 2.5
    np.testing.assert_allclose(out[0], unit(w @ n5[0]), atol=1e-6)


@pytest.mark.parametrize("filter", ["box", "kaiser"])
def test_tiling_map_mips_tile(filter):
    y, x = np.mgrid[0:64, 0:64] / 64.0
    n = unit(np.stack([0.4 * np.sin(2 * np.pi * x), 0.3 * np.cos(4 * np.pi * y),
                       np.ones_like(x)], -1)).astype(np.float32)
    for level in heightnorm.normal_mips(n, filter=filter, edge="wrap")[1:-2]:
        inner = max(angle_deg(level[:, 1:], level[:, :-1]).max(),
                    angle_deg(level[1:], level[:-1]).max())
        seam = max(angle_deg(level[:, 0], level[:, -1]).max(),
                   angle_deg(level[0], level[-1]).max())
        assert seam <= 1.05 * inner


def test_clamp_and_wrap_differ_for_kaiser_only(rng):
    n = fbm_normals(32)
    box_w = heightnorm.normal_mips(n, filter="box", edge="wrap")
    box_c = heightnorm.normal_mips(n, filter="box", edge="clamp")
    kai_w = heightnorm.normal_mips(n, filter="kaiser", edge="wrap")
    kai_c = heightnorm.normal_mips(n, filter="kaiser", edge="clamp")
    assert all((a == b).all() for a, b in zip(box_w, box_c, strict=True))
    assert np.abs(kai_w[1] - kai_c[1]).max() > 1e-3
    assert np.abs(kai_w[1] - box_w[1]).max() > 1e-3


def test_variance_formulas():
    L = np.array([1.0, 0.99, 0.9, 0.5])
    np.testing.assert_allclose(variance_from_length(L, method="toksvig"), (1 - L) / L)
    kappa = (3 * L[1:] - L[1:] ** 3) / (1 - L[1:] ** 2)
    np.testing.assert_allclose(variance_from_length(L, method="vmf")[1:], 2 / kappa)
    assert variance_from_length(L, method="vmf")[0] == 0


@pytest.mark.parametrize("method", ["vmf", "toksvig"])
def test_roughness_of_a_2x2_map_by_hand(method):
    n = unit([[[0.5, 0, 1], [-0.5, 0, 1]], [[0, 0.5, 1], [0, -0.5, 1]]]).astype(np.float32)
    r = heightnorm.roughness_mips(n, 0.4, method=method)
    L = np.linalg.norm(unit(n.reshape(-1, 3).astype(np.float64)).mean(0))
    extra = (1 - L) / L if method == "toksvig" else 2 / ((3 * L - L ** 3) / (1 - L ** 2))
    assert r[0].shape == (2, 2) and (r[0] == np.float32(0.4)).all()
    np.testing.assert_allclose(r[1][0, 0], (0.4 ** 4 + extra) ** 0.25, rtol=1e-6)


@pytest.mark.parametrize("method", ["vmf", "toksvig"])
def test_roughness_never_decreases(method, rng):
    n = fbm_normals(64)
    base = rng.uniform(0.1, 0.9, size=(64, 64))
    levels = heightnorm.roughness_mips(n, base, method=method)
    np.testing.assert_allclose(levels[0], base.astype(np.float32))
    for above, below in zip(levels[:-1], levels[1:], strict=True):
        h, w = below.shape
        mean = above[:2 * h, :2 * w].reshape(h, 2, w, 2).mean(axis=(1, 3))
        assert (below >= mean - 1e-6).all()
        assert below.max() <= 1.0
    scalar = heightnorm.roughness_mips(n, 0.3, method=method)
    assert all(level.min() >= np.float32(0.3) for level in scalar)
    assert scalar[-1].max() > 0.35


def test_bad_arguments():
    flat = np.zeros((4, 4, 3), np.float32)
    flat[..., 2] = 1
    with pytest.raises(ValueError, match="filter"):
        heightnorm.normal_mips(flat, filter="lanczos")
    with pytest.raises(ValueError, match="edge"):
        heightnorm.normal_mips(flat, edge="mirror")
    with pytest.raises(ValueError, match="normals"):
        heightnorm.normal_mips(np.zeros((4, 4)))
    with pytest.raises(ValueError, match="NaN"):
        heightnorm.normal_mips(np.full((4, 4, 3), np.nan, np.float32))
    with pytest.raises(ValueError, match="roughness"):
        heightnorm.roughness_mips(flat, 1.5)
    with pytest.raises(ValueError, match="method"):
        heightnorm.roughness_mips(flat, 0.5, method="unreal")
    with pytest.raises(ValueError, match="size"):
        heightnorm.roughness_mips(flat, np.zeros((3, 4)))


@pytest.mark.parametrize("shape", [(64, 64), (32, 8), (1, 16), (4, 40)])
def test_device_box_chain_equals_numpy(shape):
    from heightnorm.texture.mips import as_unit_normals, mips_of_unit
    n = as_unit_normals(fbm_normals(64, seed=2)[:shape[0], :shape[1]])
    on_host = mips_of_unit(n, device=False)
    on_device = mips_of_unit(n, device=None)
    assert len(on_device) == len(on_host)
    for a, b in zip(on_host, on_device, strict=True):
        assert a.shape == b.shape
        np.testing.assert_allclose(a, b, atol=3e-7)
    flat = np.zeros(shape + (3,), np.float32)
    flat[..., 2] = 1
    assert all((level == np.array([0, 0, 1], np.float32)).all()
               for level in mips_of_unit(flat, device=None))


@pytest.mark.parametrize("dtype,channels", [(np.uint8, 3), (np.uint8, 4), (np.uint16, 3)])
def test_device_unpacking_equals_numpy(dtype, channels, rng):
    from heightnorm.texture.mips import as_unit_normals, unit_normals_on_device
    top = np.iinfo(dtype).max
    packed = rng.integers(0, top + 1, size=(17, 9, channels)).astype(dtype)
    packed[0, 0, :3] = top // 2 + 1  # a near-zero vector
    on_device = unit_normals_on_device(packed)
    np.testing.assert_allclose(on_device, as_unit_normals(packed), atol=3e-7)
    assert on_device.dtype == np.float32 and on_device.shape == (17, 9, 3)


@pytest.mark.parametrize("dtype,channels,shape", [(np.uint8, 3, (32, 32)), (np.uint8, 4, (16, 64)),
                                                  (np.uint16, 3, (8, 2)), (np.uint8, 3, (6, 10))])
def test_levels_below_a_packed_map_equal_unpacking_first(dtype, channels, shape, rng):
    """mip_box_packed (the first level straight from the packed texels) gives the levels that
    unpacking to unit normals and then averaging give, to float rounding."""
    from heightnorm.texture.mips import mips_below_packed, mips_of_unit, unit_normals_on_device
    top = np.iinfo(dtype).max
    packed = rng.integers(0, top + 1, size=shape + (channels,)).astype(dtype)
    packed[0, 0, :3] = top // 2 + 1  # a near-zero vector
    packed[1, :2, :2] = top // 2 + 1  # flat pairs
    want = mips_of_unit(unit_normals_on_device(packed), device=None)[1:]
    got = mips_below_packed(packed)
    assert len(got) == len(want) == len(heightnorm.normal_mips(packed)) - 1
    for a, b in zip(got, want, strict=True):
        assert a.shape == b.shape and a.dtype == np.float32
        np.testing.assert_allclose(a, b, atol=3e-7)


def test_texture_levels_compress_a_packed_map_as_it_is():
    """The base level of a packed map's BC5 chain is encode_bc5 of its bytes (no unpacking and
    re-rounding first); the levels below match the unit-normal chain's."""
    from heightnorm.texture.bc import decode_bc5
    from heightnorm.texture.write import texture_levels
    packed = heightnorm.pack_normals(fbm_normals(64, seed=4))
    levels = texture_levels(packed)
    assert levels[0] == heightnorm.encode_bc5(packed)
    unit = heightnorm.normal_mips(packed)
    for data, level in zip(levels[1:], unit[1:], strict=True):
        h, w = level.shape[:2]
        decoded = decode_bc5(data, w, h).astype(np.float64) / 127.5 - 1
        assert np.abs(decoded - level[..., :2]).max() < 0.05
    assert len(texture_levels(packed, mipmaps=False)) == 1


@pytest.mark.parametrize("dtype,channels,signed", [(np.uint8, 3, False), (np.uint8, 4, True),
                                                   (np.uint16, 3, False)])
def test_pipelined_chain_equals_level_by_level(dtype, channels, signed, rng):
    """texture_levels keeps a packed map's box chain on the device and waits once; its bytes
    are those of encoding each level of mips_below_packed on its own."""
    from heightnorm.texture.mips import mips_below_packed
    from heightnorm.texture.write import _encode_level, texture_levels
    top = np.iinfo(dtype).max
    packed = rng.integers(0, top + 1, size=(64, 32, channels)).astype(dtype)
    texture = "bc5s" if signed else "bc5"
    levels = texture_levels(packed, texture=texture)
    assert levels[0] == heightnorm.encode_bc5(packed, signed=signed)
    below = mips_below_packed(packed)
    assert len(levels) == len(below) + 1 == 7
    for data, level in zip(levels[1:], below, strict=True):
        assert data == _encode_level(level, texture, "normal", None)


def test_pipelined_chain_of_float_normals_equals_level_by_level():
    from heightnorm.texture.mips import mips_of_unit, unit_normals_on_device
    from heightnorm.texture.write import _encode_level, texture_levels
    normals = fbm_normals(32, seed=6) * np.float32(1.5)  # not unit: renormalised first
    levels = texture_levels(normals)
    unit = unit_normals_on_device(normals)
    np.testing.assert_array_equal(unit, heightnorm.texture.mips.as_unit_normals(normals))
    want = [_encode_level(level, "bc5", "normal", None) for level in mips_of_unit(unit)]
    assert levels == want


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("where", [(5, 5, 0), (6, 8, 2), (6, 2, 1), (2, 2, 1)])
def test_device_renormalising_refuses_non_finite_normals(bad, where):
    """The kernel's own check (normalise_normals' nonfinite flag), in the vector lanes and the
    texels past the last whole group of eight; large finite values are not refused."""
    from heightnorm.texture.mips import unit_normals_on_device
    from heightnorm.texture.write import texture_levels
    n = np.zeros((7, 9, 3), np.float32)  # 63 texels: 7 groups of eight, then 7
    n[..., 2] = 1
    bent = n.copy()
    bent[where] = bad
    with pytest.raises(ValueError, match="NaN or infinite"):
        unit_normals_on_device(bent)
    with pytest.raises(ValueError, match="NaN or infinite"):
        texture_levels(bent)
    n[0, 0] = [3e38, 0, 0]
    assert (unit_normals_on_device(n)[1:] == np.float32([0, 0, 1])).all()
