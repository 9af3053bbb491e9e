"""detect_convention on synthetic surfaces as OpenGL and flipped, and on maps with no signal."""

import numpy as np
import pytest
from scipy import ndimage

import heightnorm as hn


def fbm(shape, seed, beta=2.0):
    rng = np.random.default_rng(seed)
    fy = np.fft.fftfreq(shape[0])[:, None]
    fx = np.fft.fftfreq(shape[1])[None, :]
    f = np.hypot(fx, fy)
    f[0, 0] = 1.0
    spectrum = (rng.normal(size=shape) + 1j * rng.normal(size=shape)) / f ** (beta / 2 + 1)
    spectrum[0, 0] = 0
    h = np.fft.ifft2(spectrum).real
    return (h - h.min()) / np.ptp(h)


def bumps(shape, seed, count=25, sign=1.0):
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:shape[0], 0:shape[1]]
    h = np.zeros(shape)
    for _ in range(count):
        cy, cx = rng.uniform(0, shape[0]), rng.uniform(0, shape[1])
        r = rng.uniform(4, 16)
        h += sign * np.exp(-((x - cx) ** 2 + (y - cy) ** 2) / (2 * r * r))
    return h / np.abs(h).max() * 0.5 + 0.5


def craters(shape, seed, count=12):
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:shape[0], 0:shape[1]]
    h = np.zeros(shape)
    for _ in range(count):
        cy, cx = rng.uniform(0, shape[0]), rng.uniform(0, shape[1])
        r = rng.uniform(8, 24)
        d = np.hypot(x - cx, y - cy) / r
        h += np.where(d < 1, d ** 2 - 1, 0.4 * np.exp(-8 * (d - 1) ** 2))  # bowl and rim
    return (h - h.min()) / np.ptp(h)


def rotated(h, angle):
    return ndimage.rotate(h, angle, reshape=False, mode="reflect", order=3)


SHAPE = (128, 128)
SURFACES = {
    **{f"fbm{s}": (lambda s=s: fbm(SHAPE, s)) for s in range(4)},
    "fbm-rough": lambda: fbm(SHAPE, 9, beta=1.2),
    **{f"bumps{s}": (lambda s=s: bumps(SHAPE, s)) for s in range(3)},
    "dents": lambda: bumps(SHAPE, 5, sign=-1.0),
    **{f"craters{s}": (lambda s=s: craters(SHAPE, s)) for s in range(3)},
    **{f"fbm-rot{a}": (lambda a=a: rotated(fbm(SHAPE, 11), a)) for a in (17, 45, 120, 200)},
    "craters-rot30": lambda: rotated(craters(SHAPE, 7), 30),
}


@pytest.mark.parametrize("bits", [8, 16, 32])
@pytest.mark.parametrize("name", sorted(SURFACES))
def test_opengl_and_flipped(name, bits):
    h = SURFACES[name]().astype(np.float32)
    packed = hn.normal_map(h, bits=bits, strength=4.0)
    kwargs = dict(float_encoding="packed") if bits == 32 else {}
    guess = hn.detect_convention(packed, **kwargs)
    assert guess.convention == "opengl", guess
    assert 0.3 < guess.confidence <= 1.0
    flipped = hn.detect_convention(hn.flip_green(packed, **kwargs), **kwargs)
    assert flipped.convention == "directx", flipped
    directx = hn.detect_convention(hn.normal_map(h, bits=bits, strength=4.0,
                                                 convention="directx"), **kwargs)
    assert directx.convention == "directx"


def test_gentle_8bit_map_needs_the_coarse_scales():
    h = fbm((256, 256), 21).astype(np.float32) * 0.2  # slopes of a few levels per pixel
    packed = hn.normal_map(h, strength=1.0)
    guess = hn.detect_convention(packed)
    assert guess.convention == "opengl", guess


def test_unit_float_input_and_named_tuple():
    n = hn.height_to_normal(fbm((64, 64), 3).astype(np.float32))
    guess = hn.detect_convention(n)
    assert isinstance(guess, hn.ConventionGuess) and guess.convention == "opengl"
    convention, confidence = guess
    assert confidence == guess.confidence


@pytest.mark.parametrize("kind", ["planks", "stripes-x", "stripes-y", "separable-fbm"])
def test_separable_textures_have_no_signal(kind):
    rng = np.random.default_rng(4)
    y, x = np.mgrid[0:128, 0:128]
    if kind == "planks":  # boards along x, each with its own grain profile across
        h = 0.5 + 0.3 * np.sin(y * 2 * np.pi / 16) ** 8 + 0.05 * np.sin(x * 0.37)
    elif kind == "stripes-x":
        h = 0.5 + 0.4 * np.sin(x * 2 * np.pi / 13)
    elif kind == "stripes-y":
        h = 0.5 + 0.4 * np.sin(y * 2 * np.pi / 9)
    else:
        f = np.cumsum(rng.normal(size=128)) * 0.02
        g = np.cumsum(rng.normal(size=128)) * 0.02
        h = 0.5 + f[None, :] + g[:, None]
    for bits in (8, 16):
        guess = hn.detect_convention(hn.normal_map(h.astype(np.float32), bits=bits))
        assert guess.convention is None, (kind, bits, guess)
        assert guess.confidence < 0.2


@pytest.mark.parametrize("strength", [2.0, 8.0, 32.0])
def test_steep_maps_after_bc5_compression(strength):
    """Two-channel BC5 maps rebuild z from compressed x and y: on steep pixels the slopes are
    mostly compression error, and a few of them must not drown the signal (the gravel photo's
    map at strength 8 gave None, confidence 0.07, before they were left out)."""
    from pathlib import Path

    from heightnorm.formats.images import read_image
    gravel = read_image(Path(__file__).parent.parent / "examples" / "gravel.png")[..., 0]
    n = hn.normal_map(gravel, strength=strength)
    decoded = hn.decode_bc5(hn.encode_bc5(n), n.shape[1], n.shape[0])
    guess = hn.detect_convention(decoded)
    assert guess.convention == "opengl" and guess.confidence > 0.5, guess
    assert hn.detect_convention(hn.flip_green(decoded)).convention == "directx"


@pytest.mark.parametrize("seed", range(5))
def test_noise_has_no_signal(seed):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(128, 128, 3)) * (0.3, 0.3, 0.0) + (0, 0, 1)
    n = (v / np.linalg.norm(v, axis=2, keepdims=True)).astype(np.float32)
    guess = hn.detect_convention(hn.pack_normals(n))
    assert guess.convention is None and guess.confidence < 0.2, guess
    flat = np.full((64, 64, 3), (128, 128, 255), np.uint8)
    assert hn.detect_convention(flat) == (None, 0.0)


def test_errors():
    with pytest.raises(ValueError, match="8x8"):
        hn.detect_convention(np.zeros((4, 4, 3), np.uint8))
    with pytest.raises(ValueError, match="normal_map"):
        hn.detect_convention(np.zeros((16, 16), np.uint8))
