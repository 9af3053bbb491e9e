"""height_from_image against the float64 reference."""

import numpy as np
import pytest
import reference as ref

import heightnorm as hn


def _image(rng, dtype, channels):
    shape = (17, 23) if channels == 0 else (17, 23, channels)
    x = rng.random(shape)
    if dtype == np.uint8:
        return (x * 255).round().astype(dtype)
    if dtype == np.uint16:
        return (x * 65535).round().astype(dtype)
    return x.astype(dtype)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16, np.float16, np.float32, np.float64])
@pytest.mark.parametrize("channels", [0, 1, 2, 3, 4, 5])
@pytest.mark.parametrize("srgb", [False, True])
def test_sources(rng, dtype, channels, srgb):
    img = _image(rng, dtype, channels)
    for source in hn.SOURCES:
        if source == "alpha" and channels not in (2, 4, 5):
            with pytest.raises(ValueError, match="alpha"):
                hn.height_from_image(img, source=source)
            continue
        for invert in (False, True):
            got = hn.height_from_image(img, source=source, srgb=srgb, invert=invert)
            want = ref.height(img, source=source, srgb=srgb, invert=invert)
            assert got.dtype == np.float32 and got.shape == img.shape[:2]
            np.testing.assert_allclose(got, want, atol=2e-6, err_msg=f"{source} {invert}")


def test_exact_values():
    img = np.array([[[255, 0, 0], [0, 255, 0], [0, 0, 255], [255, 255, 255]]], np.uint8)
    np.testing.assert_allclose(hn.height_from_image(img)[0], [0.2126, 0.7152, 0.0722, 1.0],
                               atol=1e-6)
    assert hn.height_from_image(np.array([[65535]], np.uint16))[0, 0] == 1.0
    assert hn.height_from_image(np.array([[2.5]], np.float32))[0, 0] == 2.5  # float unscaled


@pytest.mark.parametrize("image, exc", [
    (np.zeros((4, 4), bool), TypeError),
    (np.zeros((4, 4), np.int32), TypeError),
    (np.zeros((4, 4), complex), TypeError),
    (np.zeros((4, 4), object), TypeError),
    (np.zeros(5, np.uint8), ValueError),
    (np.zeros((2, 2, 2, 2), np.uint8), ValueError),
    (np.zeros((0, 3), np.uint8), ValueError),
    (np.zeros((3, 3, 0), np.uint8), ValueError),
    (np.array([[np.inf]], np.float32), ValueError),
    ("image.png", TypeError),
])
def test_bad_images(image, exc):
    with pytest.raises(exc):
        hn.height_from_image(image)


def test_unknown_source():
    with pytest.raises(ValueError, match="source"):
        hn.height_from_image(np.zeros((2, 2), np.uint8), source="luma")
