"""BC4 / BC5: our decoder against texture2ddecoder and OpenImageIO, exact blocks, quality
against the exhaustive optimum, float input, padding, SNORM."""

import numpy as np
import pytest
from texture_maps import fbm_normals

import heightnorm
from heightnorm.formats.dds import dds_bytes
from heightnorm.formats.texformats import TEXTURE_FORMATS
from heightnorm.texture.bc import exhaustive_bc

t2d = pytest.importorskip("texture2ddecoder")
oiio = pytest.importorskip("OpenImageIO")


def rmse(a, b):
    return float(np.sqrt(np.mean((np.asarray(a, float) - np.asarray(b, float)) ** 2)))


@pytest.fixture(scope="module")
def packed():
    return heightnorm.pack_normals(fbm_normals(64))


def t2d_bc5(data, w, h):
    bgra = np.frombuffer(t2d.decode_bc5(data, w, h), np.uint8).reshape(h, w, 4)
    return np.stack([bgra[..., 2], bgra[..., 1]], -1)


def oiio_read(path):
    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    try:
        return inp.read_image("uint8")
    finally:
        inp.close()


def test_decoders_agree_within_one_level(packed, tmp_path):
    data = heightnorm.encode_bc5(packed)
    ours = heightnorm.decode_bc5(data, 64, 64).astype(int)
    theirs = t2d_bc5(data, 64, 64).astype(int)
    assert np.abs(ours - theirs).max() <= 1
    path = tmp_path / "n.dds"
    path.write_bytes(dds_bytes([data], 64, 64, TEXTURE_FORMATS["bc5"]))
    via_oiio = oiio_read(path)
    assert via_oiio.shape == (64, 64, 2)
    assert np.abs(ours - via_oiio.astype(int)).max() <= 1
    # and the encoding is close to the input (a sign or channel swap would not be)
    assert rmse(ours, packed[..., :2]) < 3.0


def test_bc4_decoders_agree(packed):
    values = packed[..., 0]
    data = heightnorm.encode_bc4(values)
    assert len(data) == 16 * 16 * 8
    ours = heightnorm.decode_bc4(data, 64, 64).astype(int)
    bgra = np.frombuffer(t2d.decode_bc4(data, 64, 64), np.uint8).reshape(64, 64, 4)
    assert np.abs(ours - bgra[..., 2].astype(int)).max() <= 1
    assert rmse(ours, values) < 3.0


def test_one_and_two_value_blocks_are_exact(rng):
    image = np.empty((32, 32), np.uint8)
    for by in range(8):
        for bx in range(8):
            a, b = rng.integers(0, 256, 2)
            mask = rng.random((4, 4)) < 0.5
            if (by + bx) % 3 == 0:
                b = a
            image[by * 4:by * 4 + 4, bx * 4:bx * 4 + 4] = np.where(mask, a, b)
    image[:4, :4] = 0  # the extremes, too
    image[:4, 4:8] = 255
    image[4:8, :4] = np.where(np.eye(4) > 0, 0, 255)
    decoded = heightnorm.decode_bc4(heightnorm.encode_bc4(image), 32, 32)
    assert (decoded == image).all()
    two = np.stack([image, image.T], -1)
    assert (heightnorm.decode_bc5(heightnorm.encode_bc5(two), 32, 32) == two).all()


def test_both_interpolation_modes_are_used():
    # a block with 0, 255 and mid values: the 6-value mode (e0 <= e1) is exact
    block = np.array([0, 255, 100, 120] * 4, np.uint8).reshape(4, 4)
    data = heightnorm.encode_bc4(block)
    assert data[0] <= data[1]
    assert (heightnorm.decode_bc4(data, 4, 4) == block).all()
    ramp = np.linspace(40, 200, 16).astype(np.uint8).reshape(4, 4)
    assert heightnorm.encode_bc4(ramp)[0] > heightnorm.encode_bc4(ramp)[1]


def test_close_to_the_exhaustive_optimum(packed):
    crop = np.ascontiguousarray(packed[:16, :16])
    best, err = exhaustive_bc(crop)
    optimum = np.sqrt(err.mean() / 16)
    assert optimum == pytest.approx(rmse(heightnorm.decode_bc5(best, 16, 16), crop[..., :2]),
                                    rel=1e-5)
    ours = rmse(heightnorm.decode_bc5(heightnorm.encode_bc5(crop), 16, 16), crop[..., :2])
    fast = rmse(heightnorm.decode_bc5(heightnorm.encode_bc5(crop, quality="fast"), 16, 16),
                crop[..., :2])
    assert optimum <= ours <= 1.05 * optimum
    assert ours <= fast <= 1.12 * optimum
    # plain min/max endpoints are clearly worse: the search matters
    blocks = crop[..., :2].reshape(4, 4, 4, 4, 2).transpose(0, 2, 4, 1, 3).reshape(-1, 16)
    lo = blocks.min(1, keepdims=True).astype(float)
    hi = blocks.max(1, keepdims=True).astype(float)
    k = np.arange(8) / 7.0
    palette = np.floor(hi + (lo - hi) * k + 0.5)
    minmax = np.sqrt(np.min((blocks[:, :, None] - palette[:, None, :]) ** 2, -1).mean())
    assert ours < 0.97 * minmax


def test_float_normals_are_encoded_without_rounding_first():
    n = fbm_normals(64, seed=3)
    target = n[..., :2] * 127.5 + 127.5  # what the ideal UNORM texel holds
    from_float = heightnorm.decode_bc5(heightnorm.encode_bc5(n), 64, 64)
    from_bytes = heightnorm.decode_bc5(heightnorm.encode_bc5(heightnorm.pack_normals(n)), 64, 64)
    assert rmse(from_float, target) <= rmse(from_bytes, target) + 0.02
    assert rmse(from_float, target) < 3.0


def test_sizes_not_a_multiple_of_4_repeat_the_edge(packed):
    crop = np.ascontiguousarray(packed[:7, :5])
    data = heightnorm.encode_bc5(crop)
    assert len(data) == 2 * 2 * 16
    decoded = heightnorm.decode_bc5(data, 5, 7)
    assert decoded.shape == (7, 5, 2)
    padded = np.pad(crop, ((0, 1), (0, 3), (0, 0)), mode="edge")
    assert (heightnorm.decode_bc5(data, 8, 8)[:7, :5] == decoded).all()
    assert rmse(heightnorm.decode_bc5(data, 8, 8), padded[..., :2]) < 3.0
    one = heightnorm.encode_bc5(np.full((1, 1, 3), (10, 250, 255), np.uint8))
    assert heightnorm.decode_bc5(one, 1, 1).tolist() == [[[10, 250]]]


def test_uint16_input(packed):
    wide = packed.astype(np.uint16) * 257
    assert heightnorm.encode_bc5(wide) == heightnorm.encode_bc5(packed)


def test_snorm_round_trip():
    n = fbm_normals(32, seed=5)
    data = heightnorm.encode_bc5(n, signed=True)
    decoded = heightnorm.decode_bc5(data, 32, 32, signed=True)
    assert decoded.dtype == np.int8
    assert rmse(decoded, n[..., :2] * 127) < 3.0
    flat = np.zeros((4, 4, 3), np.float32)
    flat[..., 2] = 1
    assert (heightnorm.decode_bc5(heightnorm.encode_bc5(flat, signed=True), 4, 4,
                                  signed=True) == 0).all()


def test_z_rebuilt_from_two_channels_within_one_level(rng):
    # gentle tilts (up to ~45 degrees), where z is well conditioned by x, y
    v = rng.normal(size=(32, 32, 3)) * [0.4, 0.4, 0] + [0, 0, 1]
    n = (v / np.linalg.norm(v, axis=-1, keepdims=True)).astype(np.float32)
    packed = heightnorm.pack_normals(n)
    rebuilt = heightnorm.pack_normals(heightnorm.unpack_normals(packed[..., :2]))
    assert np.abs(rebuilt[..., 2].astype(int) - packed[..., 2]).max() <= 1


def test_bad_input():
    with pytest.raises(ValueError, match="normals"):
        heightnorm.encode_bc5(np.zeros((4, 4), np.uint8))
    with pytest.raises(TypeError, match="int32"):
        heightnorm.encode_bc5(np.zeros((4, 4, 3), np.int32))
    with pytest.raises(ValueError, match="NaN"):
        heightnorm.encode_bc5(np.full((4, 4, 3), np.nan, np.float32))
    with pytest.raises(ValueError, match="quality"):
        heightnorm.encode_bc4(np.zeros((4, 4), np.uint8), quality="best")
    with pytest.raises(ValueError, match="needs 32"):
        heightnorm.decode_bc5(bytes(16), 8, 4)
    with pytest.raises(ValueError, match="width"):
        heightnorm.decode_bc4(bytes(8), 0, 4)


def test_bc4_snorm_and_uint16(rng):
    values = rng.uniform(-1, 1, size=(8, 8)).astype(np.float32)
    values[:4, :4] = np.where(np.eye(4) > 0, -1.0, 0.5)  # two values: exact
    decoded = heightnorm.decode_bc4(heightnorm.encode_bc4(values, signed=True), 8, 8,
                                    signed=True)
    assert decoded.dtype == np.int8
    assert (decoded[:4, :4] == np.round(values[:4, :4] * 127)).all()
    assert rmse(decoded, values * 127) < 8.0  # random noise: the format's own limit
    wide = (rng.random((8, 8)) * 65535).astype(np.uint16)
    from_wide = heightnorm.decode_bc4(heightnorm.encode_bc4(wide), 8, 8)
    assert rmse(from_wide, wide / 257.0) < 12.0  # random noise again
    assert heightnorm.encode_bc4(np.full((4, 4), 257 * 77, np.uint16))[:2] == bytes([77, 77])


def test_default_within_two_percent_of_the_optimum(packed):
    # the target, on a 32^2 crop (64 blocks, both channels) of the fBm map
    crop = np.ascontiguousarray(packed[16:48, 16:48])
    optimum = np.sqrt(exhaustive_bc(crop)[1].mean() / 16)
    ours = rmse(heightnorm.decode_bc5(heightnorm.encode_bc5(crop), 32, 32), crop[..., :2])
    high = rmse(heightnorm.decode_bc5(heightnorm.encode_bc5(crop, quality="high"), 32, 32),
                crop[..., :2])
    assert optimum <= high <= ours <= 1.02 * optimum


@pytest.mark.parametrize("fix", [0, 1, 4])
def test_every_search_arithmetic_near_the_optimum(packed, fix):
    # the search measured in floats (BC_FIX=0), in integer texels (1, the 8-bit UNORM path)
    # and in quarter levels (4, the path of float and 16-bit input), forced on one crop
    from heightnorm.texture.bc import BC_QUALITIES, _encode, _source
    crop = np.ascontiguousarray(packed[16:48, 16:48])
    optimum = np.sqrt(exhaustive_bc(crop)[1].mean() / 16)
    array, scale, offset = _source(crop, 2, "normals", False, "unit")
    search = {**BC_QUALITIES["normal"], "BC_FIX": fix}
    data = _encode(array, 2, False, scale, offset, None, search=search)[0]
    ours = rmse(heightnorm.decode_bc5(data, 32, 32), crop[..., :2])
    assert optimum <= ours <= 1.025 * optimum
    # blocks of one or two values stay exact on every path
    two = np.where(np.indices((8, 8)).sum(0) % 3 == 0, 200, 31).astype(np.uint8)
    two = np.ascontiguousarray(np.stack([two, two[::-1], two], -1))
    array, scale, offset = _source(two, 2, "normals", False, "unit")
    data = _encode(array, 2, False, scale, offset, None, search=search)[0]
    assert (heightnorm.decode_bc5(data, 8, 8) == two[..., :2]).all()


def test_integer_searches_hold_on_high_contrast_blocks():
    """Uniform noise and blocks with single 0 / 255 spikes, the largest distances the 16-bit
    searches meet (whose squares must not wrap): each is as close to the optimum as the float
    search."""
    from heightnorm.texture.bc import BC_QUALITIES, _encode, _source
    gen = np.random.default_rng(3)
    noise = gen.integers(0, 256, (32, 32, 3)).astype(np.uint8)
    spikes = np.full((32, 32, 3), 128, np.uint8)
    spikes[..., :2] = gen.integers(120, 136, (32, 32, 2))
    spikes[::4, ::4, :2] = gen.choice([0, 255], (8, 8, 2))
    for crop in (noise, spikes):
        optimum = np.sqrt(exhaustive_bc(crop)[1].mean() / 16)
        array, scale, offset = _source(crop, 2, "normals", False, "unit")
        errors = {}
        for fix in (0, 1, 4):
            data = _encode(array, 2, False, scale, offset, None,
                           search={**BC_QUALITIES["normal"], "BC_FIX": fix})[0]
            errors[fix] = rmse(heightnorm.decode_bc5(data, 32, 32), crop[..., :2])
        assert optimum <= errors[0] <= 1.1 * optimum
        assert errors[1] <= errors[0] * 1.005 and errors[4] <= errors[0] * 1.005


def test_integer_search_measures_the_decoders_palette():
    # BC_FIX=1 measures candidates with the decoder's own rounding: on 8-bit input it is at
    # least as close as the float search, which approximates that rounding
    from heightnorm.texture.bc import BC_QUALITIES, _encode, _source
    crop = heightnorm.pack_normals(fbm_normals(64, seed=5))
    array, scale, offset = _source(crop, 2, "normals", False, "unit")
    errors = {}
    for fix in (0, 1):
        data = _encode(array, 2, False, scale, offset, None,
                       search={**BC_QUALITIES["normal"], "BC_FIX": fix})[0]
        errors[fix] = rmse(heightnorm.decode_bc5(data, 64, 64), crop[..., :2])
    assert errors[1] <= errors[0] * 1.003
