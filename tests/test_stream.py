"""Band-streamed conversion equals the whole-image result exactly."""

import numpy as np
import pytest

import heightnorm as hn
from heightnorm.batch.files import convert_file
from heightnorm.cli import main


@pytest.fixture(scope="module")
def height_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("stream")
    rng = np.random.default_rng(7)
    img = (rng.random((45, 38)) * 65535).astype(np.uint16)
    path = folder / "h.png"
    hn.write_image(path, img)
    return path, img


@pytest.mark.parametrize("filt", list(hn.FILTERS))
@pytest.mark.parametrize("edge", list(hn.EDGES))
@pytest.mark.parametrize("rows", [1, 2, 7, 44, 45, 100])
def test_bands_equal_whole(tmp_path, height_file, filt, edge, rows):
    path, img = height_file
    out = tmp_path / "n.png"
    assert convert_file(path, out, tile_rows=rows, filter=filt, edge=edge, bits=16) == "bands"
    want = hn.normal_map(img, filter=filt, edge=edge, bits=16)
    np.testing.assert_array_equal(hn.read_image(out), want)


@pytest.mark.parametrize("ext, bits", [(".tif", 8), (".exr", 32), (".png", 8)])
@pytest.mark.parametrize("shape", [(1, 9), (3, 3), (2, 17), (13, 1)])
def test_small_and_formats(tmp_path, ext, bits, shape):
    rng = np.random.default_rng(1)
    img = (rng.random(shape + (4,)) * 255).astype(np.uint8)
    src = tmp_path / f"in{ext if ext != '.exr' else '.tif'}"
    hn.write_image(src, img)
    for edge in hn.EDGES:
        out = tmp_path / f"out_{edge}{ext}"
        convert_file(src, out, tile_rows=2, edge=edge, filter="sobel5", bits=bits,
                     alpha="keep")
        whole = tmp_path / f"whole_{edge}{ext}"
        assert convert_file(src, whole, edge=edge, filter="sobel5", bits=bits,
                            alpha="keep") == "whole"
        np.testing.assert_array_equal(hn.read_image(out), hn.read_image(whole))


def test_memory_budget_triggers_bands(tmp_path, height_file):
    path, img = height_file
    out = tmp_path / "n.png"
    assert convert_file(path, out, max_memory=20_000, edge="wrap") == "bands"
    np.testing.assert_array_equal(hn.read_image(out), hn.normal_map(img))


def test_cli_tile_rows_and_max_memory(tmp_path, height_file):
    path, img = height_file
    assert main(["normal", str(path), "-o", str(tmp_path / "a.png"), "--tile-rows", "4",
                 "--alpha", "height", "-q"]) == 0
    assert main(["normal", str(path), "-o", str(tmp_path / "b.png"), "--max-memory", "16k",
                 "--alpha", "height", "-q"]) == 0
    assert main(["normal", str(path), "-o", str(tmp_path / "c.png"), "--alpha", "height",
                 "-q"]) == 0
    c = hn.read_image(tmp_path / "c.png")
    np.testing.assert_array_equal(hn.read_image(tmp_path / "a.png"), c)
    np.testing.assert_array_equal(hn.read_image(tmp_path / "b.png"), c)


@pytest.mark.parametrize("args", [["--tile-rows", "0"], ["--max-memory", "lots"],
                                  ["--max-memory", "-1G"], ["--jobs", "0"]])
def test_bad_stream_arguments(tmp_path, args, capsys):
    with pytest.raises(SystemExit) as info:
        main(["normal", "x.png", *args])
    assert info.value.code == 2
    assert "error: argument" in capsys.readouterr().err


def test_nan_in_a_band_is_reported(tmp_path):
    img = np.zeros((20, 5, 1), np.float32)
    img[17, 2] = np.nan
    hn.write_image(tmp_path / "nan.exr", img)
    with pytest.raises(ValueError, match="nan.exr.*NaN"):
        convert_file(tmp_path / "nan.exr", tmp_path / "o.png", tile_rows=3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["nan.exr"]


@pytest.mark.parametrize("edge", list(hn.EDGES))
@pytest.mark.parametrize("rows", [1, 6, 20])
@pytest.mark.parametrize("opts", [dict(blur=2.0), dict(flatten=3.0, detail=(0.5, 1, 2, 1)),
                                  dict(dequantize=True, blur=0.7)])
def test_bands_with_detail_equal_whole(tmp_path, edge, rows, opts):
    rng = np.random.default_rng(11)
    img = (rng.random((41, 23)) * 255).astype(np.uint8)
    hn.write_image(tmp_path / "h.png", img)
    convert_file(tmp_path / "h.png", tmp_path / "n.png", tile_rows=rows, edge=edge, bits=16,
                 **opts)
    want = hn.normal_map(img, edge=edge, bits=16, **opts)
    np.testing.assert_array_equal(hn.read_image(tmp_path / "n.png"), want)
