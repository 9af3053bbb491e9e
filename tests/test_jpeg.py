"""JPEG normal maps: full-resolution chroma and high quality, with a bounded angular error.

The bounds are measured on the bundled sample (examples/gravel.png, 512x512), against the exact
float normals: 8-bit PNG (rounding only) 0.17 degrees mean, 0.37 max; JPEG at OpenImageIO's
defaults (quality 98, 4:2:0 chroma) 8.2 mean, 55 max; what heightnorm writes (quality 98, 4:4:4)
0.93 mean, 2.4 at the 99th percentile, 5.0 max. The bounds sit between the last two, so either
a return to 4:2:0 or a lower quality (95: 1.96 mean, 9.9 max) fails.
"""

import numpy as np
import OpenImageIO as oiio
import pytest

import heightnorm as hn
from heightnorm.cli import main
from heightnorm.formats.images import JPEG_QUALITY, JPEG_SUBSAMPLING

MEAN_DEGREES = 1.1
P99_DEGREES = 3.0
MAX_DEGREES = 6.5


def angles_degrees(packed: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """Angle between each stored 8-bit normal (unpacked, renormalised) and the exact one."""
    unit = packed[..., :3].astype(np.float64) / 255 * 2 - 1
    unit /= np.linalg.norm(unit, axis=-1, keepdims=True)
    cos = np.clip((unit * exact.astype(np.float64)).sum(axis=-1), -1, 1)
    return np.degrees(np.arccos(cos))


@pytest.fixture(scope="module")
def exact(sample_image):
    return hn.height_to_normal(hn.height_from_image(sample_image))


@pytest.fixture(scope="module")
def sample_image():
    from conftest import SAMPLE
    return hn.read_image(SAMPLE)


def _jpeg_attributes(path):
    reader = oiio.ImageInput.open(str(path))
    try:
        spec = reader.spec()
        return (spec.get_string_attribute("jpeg:subsampling"),
                spec.get_string_attribute("Compression"))
    finally:
        reader.close()


@pytest.mark.parametrize("name", ["gravel_normal.jpg", "gravel_normal.jpeg"])
def test_cli_jpeg_within_bounds(sample, exact, name, tmp_path):
    out = tmp_path / name
    assert main(["normal", str(sample), "-o", str(out), "-q"]) == 0
    subsampling, _ = _jpeg_attributes(out)
    assert subsampling == JPEG_SUBSAMPLING == "4:4:4"
    got = hn.read_image(out)
    assert got.shape == (512, 512, 3) and got.dtype == np.uint8
    error = angles_degrees(got, exact)
    assert error.mean() < MEAN_DEGREES
    assert np.percentile(error, 99) < P99_DEGREES
    assert error.max() < MAX_DEGREES


def test_format_jpg_and_banded_writing_agree(sample, tmp_path):
    assert main(["normal", str(sample), "--out-dir", str(tmp_path / "a"), "--format", "jpg",
                 "-q"]) == 0
    assert main(["normal", str(sample), "--out-dir", str(tmp_path / "b"), "--format", "jpg",
                 "--tile-rows", "100", "-q"]) == 0
    a = hn.read_image(tmp_path / "a" / "gravel_normal.jpg")
    b = hn.read_image(tmp_path / "b" / "gravel_normal.jpg")
    np.testing.assert_array_equal(a, b)  # the same pixels go to the same encoder settings


def test_write_image_jpeg_settings(sample_image, exact, tmp_path):
    packed = hn.normal_map(sample_image)
    hn.write_image(tmp_path / "n.jpg", packed)
    assert _jpeg_attributes(tmp_path / "n.jpg")[0] == "4:4:4"
    assert JPEG_QUALITY >= 98
    error = angles_degrees(hn.read_image(tmp_path / "n.jpg"), exact)
    assert error.mean() < MEAN_DEGREES and error.max() < MAX_DEGREES
    # what the bounds guard against: the same map with chroma at half resolution
    spec = oiio.ImageSpec(512, 512, 3, "uint8")
    spec.attribute("jpeg:subsampling", "4:2:0")
    path = str(tmp_path / "half_chroma.jpg")
    out = oiio.ImageOutput.create(path)
    assert out.open(path, spec) and out.write_image(packed) and out.close()
    worse = angles_degrees(hn.read_image(path), exact)
    assert worse.mean() > 4 * MEAN_DEGREES and worse.max() > 4 * MAX_DEGREES
