"""Every option of ``heightnorm normal`` and ``heightnorm preview`` tested by what it changes.

Each test runs the command with one option and checks the effect that option must have (a
different picture equal to the library's result with that setting, a file name, a bit depth, a
band size, a worker count), never only that the output equals the default path's. The table
:data:`COVERAGE` names the test of every parser option, and :func:`test_every_option_has_a_test`
fails when an option has no entry, so an option added without a test, or dropped by a
restructure, fails the suite.
"""

import concurrent.futures
import importlib
import os
import shutil

import numpy as np
import OpenImageIO as oiio
import pytest

import heightnorm as hn
from heightnorm.cli import build_parser, main
from heightnorm.formats.dds import read_dds
from heightnorm.formats.images import ImageWriter
from heightnorm.formats.ktx2 import read_ktx2

PREVIEW_SIZE = (48, 40)  # small previews keep each render a few milliseconds
PREVIEW_SIZE_ARG = "48x40"


def _subparsers() -> dict:
    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return {"": parser, **sub.choices}


def _option_names(parser) -> set[str]:
    names = set()
    for action in parser._actions:
        if action.__class__.__name__ == "_SubParsersAction":
            continue
        names.add(max(action.option_strings, key=len) if action.option_strings else action.dest)
    return names


def _colour_image() -> np.ndarray:
    """(40, 48, 4) uint8 whose channels are different smooth surfaces plus a little noise, so
    luminance, max, min, each channel and alpha give different heights; not tileable, so the
    edge modes differ; 8-bit, so dequantize has stairs to smooth."""
    y, x = np.mgrid[0:40, 0:48].astype(np.float64)
    rng = np.random.default_rng(16)
    channels = [0.5 + 0.4 * np.sin(x / 5.0) * np.cos(y / 7.0),
                0.3 + 0.2 * x / 48 + 0.2 * np.sin(y / 3.0),
                0.6 - 0.3 * np.hypot(x - 20, y - 14) / 40,
                0.2 + 0.6 * y / 40]
    image = np.stack(channels, axis=-1) + rng.normal(0, 0.01, (40, 48, 4))
    return np.clip(np.round(image * 255), 0, 255).astype(np.uint8)


@pytest.fixture(scope="module")
def colour_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli_options") / "colour.png"
    image = _colour_image()
    hn.write_image(path, image)
    return path, image


@pytest.fixture(scope="module")
def map_file(tmp_path_factory, colour_file):
    """An 8-bit normal map (of the colour image) for the preview command."""
    path = tmp_path_factory.mktemp("cli_preview") / "n.png"
    packed = hn.normal_map(colour_file[1], strength=4)
    hn.write_image(path, packed)
    return path, packed


def _normal(colour_file, tmp_path, *options, name="n.png"):
    """Run ``heightnorm normal`` on the colour image with ``options``; return the output."""
    out = tmp_path / name
    assert main(["normal", str(colour_file[0]), "-o", str(out), "-q", *options]) == 0
    return hn.read_image(out)


def _differs(a, b) -> bool:
    return a.shape != b.shape or not np.array_equal(a, b)


# -- heightnorm normal: options that reach normal_map ------------------------------------------

LIBRARY_OPTIONS = {
    "--source": (["--source", "max"], dict(source="max")),
    "--srgb": (["--srgb"], dict(srgb=True)),
    "--invert-height": (["--invert-height"], dict(invert=True)),
    "--strength": (["--strength", "2.5"], dict(strength=2.5)),
    "-s": (["-s", "-3"], dict(strength=-3.0)),
    "--filter": (["--filter", "sobel5"], dict(filter="sobel5")),
    "--edge": (["--edge", "clamp"], dict(edge="clamp")),
    "--edge mirror": (["--edge", "mirror"], dict(edge="mirror")),
    "--directx": (["--directx"], dict(convention="directx")),
    "--invert-x": (["--invert-x"], dict(invert_x=True)),
    "--invert-y": (["--invert-y"], dict(invert_y=True)),
    "--dequantize": (["--dequantize"], dict(dequantize=True)),
    "--flatten": (["--flatten", "4"], dict(flatten=4.0)),
    "--blur": (["--blur", "1.5"], dict(blur=1.5)),
    "--detail": (["--detail", "0.5,1,1.5,2"], dict(detail=(0.5, 1.0, 1.5, 2.0))),
    "--detail negative": (["--detail=-1,1,1,1"], dict(detail=(-1.0, 1.0, 1.0, 1.0))),
    "--bits": (["--bits", "16"], dict(bits=16)),
}


@pytest.mark.parametrize("key", list(LIBRARY_OPTIONS))
def test_option_reaches_normal_map(colour_file, tmp_path, key):
    argv, kwargs = LIBRARY_OPTIONS[key]
    image = colour_file[1]
    got = _normal(colour_file, tmp_path, *argv, name="n.tif")
    want = hn.normal_map(image, **kwargs)
    np.testing.assert_array_equal(got, want)
    assert _differs(want, hn.normal_map(image)), f"{key} must change this image's map"


@pytest.mark.parametrize("source", [s for s in hn.SOURCES if s != "luminance"])
def test_every_source_differs_from_luminance(colour_file, tmp_path, source):
    image = colour_file[1]
    got = _normal(colour_file, tmp_path, "--source", source)
    np.testing.assert_array_equal(got, hn.normal_map(image, source=source))
    assert _differs(got, hn.normal_map(image))


def test_bits_32_is_float(colour_file, tmp_path):
    got = _normal(colour_file, tmp_path, "--bits", "32", name="n.exr")
    assert got.dtype == np.float32
    np.testing.assert_array_equal(got, hn.normal_map(colour_file[1], bits=32))


def test_alpha_modes_set_the_fourth_channel(colour_file, tmp_path):
    image = colour_file[1]
    assert _normal(colour_file, tmp_path, "--alpha", "none", name="a.png").shape[2] == 3
    kept = _normal(colour_file, tmp_path, "--alpha", "keep", name="k.png")
    np.testing.assert_array_equal(kept[..., 3], image[..., 3])
    height = _normal(colour_file, tmp_path, "--alpha", "height", name="h.png")
    want = np.floor(hn.height_from_image(image).astype(np.float64) * 255 + 0.5)
    assert np.abs(height[..., 3].astype(np.float64) - want).max() <= 1
    assert _differs(height[..., 3], kept[..., 3])


def test_png_compression_sets_the_zlib_level(colour_file, tmp_path):
    sizes = {}
    for level in ("0", "9"):
        got = _normal(colour_file, tmp_path, "--png-compression", level, name=f"z{level}.png")
        np.testing.assert_array_equal(got, hn.normal_map(colour_file[1]))
        sizes[level] = os.path.getsize(tmp_path / f"z{level}.png")
    # level 0 stores the rows uncompressed: at least the 40 * (1 + 48 * 3) raw bytes
    assert sizes["0"] >= 40 * (1 + 48 * 3) > sizes["9"]


def test_output_and_out_dir_and_suffix(colour_file, tmp_path, capsys):
    target = tmp_path / "exact name.png"
    assert main(["normal", str(colour_file[0]), "-o", str(target)]) == 0
    assert capsys.readouterr().out.strip() == str(target) and target.is_file()
    assert main(["normal", str(colour_file[0]), "--out-dir", str(tmp_path / "new"),
                 "--suffix", "_nrm", "-q"]) == 0
    assert os.listdir(tmp_path / "new") == ["colour_nrm.png"]


#: --format choice -> the format name OpenImageIO reads back
FORMAT_NAMES = {"bmp": "bmp", "exr": "openexr", "jpeg": "jpeg", "jpg": "jpeg", "png": "png",
                "tga": "targa", "tif": "tiff", "tiff": "tiff", "dds": "dds"}


def _format_choices():
    normal = _subparsers()["normal"]
    return next(a for a in normal._actions if "--format" in a.option_strings).choices


@pytest.mark.parametrize("fmt", _format_choices())
def test_format_picks_the_file_type(colour_file, tmp_path, fmt):
    bits = ["--bits", "16"] if fmt == "exr" else []
    assert main(["normal", str(colour_file[0]), "--out-dir", str(tmp_path), "--format", fmt,
                 "-q", *bits]) == 0
    out = tmp_path / f"colour_normal.{fmt}"
    assert os.listdir(tmp_path) == [out.name]
    if fmt == "ktx2":  # OpenImageIO has no KTX2 reader
        assert read_ktx2(out.read_bytes())["vk_format"] == 141  # BC5 UNORM
        return
    reader = oiio.ImageInput.open(str(out))
    try:
        assert reader.format_name() == FORMAT_NAMES[fmt]
    finally:
        reader.close()


def test_skip_existing_and_overwrite(colour_file, tmp_path, capsys):
    out = tmp_path / "colour_normal.png"
    out.write_bytes(b"kept")
    shutil.copy(colour_file[0], tmp_path / "colour.png")
    argv = ["normal", str(tmp_path / "colour.png")]
    assert main(argv) == 1 and out.read_bytes() == b"kept"
    assert "already exists" in capsys.readouterr().err
    assert main(argv + ["--skip-existing"]) == 0 and out.read_bytes() == b"kept"
    assert "skipped" in capsys.readouterr().err
    assert main(argv + ["--overwrite", "-q"]) == 0
    np.testing.assert_array_equal(hn.read_image(out), hn.normal_map(colour_file[1]))


def test_quiet_silences_the_paths(colour_file, tmp_path, capsys):
    assert main(["normal", str(colour_file[0]), "-o", str(tmp_path / "a.png")]) == 0
    assert capsys.readouterr().out.strip() == str(tmp_path / "a.png")
    assert main(["normal", str(colour_file[0]), "-o", str(tmp_path / "b.png"), "-q"]) == 0
    assert capsys.readouterr().out == ""


# -- heightnorm normal: how the work is done ---------------------------------------------------

@pytest.fixture
def rows_written(monkeypatch):
    """The row count of every ImageWriter.write_rows call: one call is a whole image, several
    are bands."""
    calls = []
    original = ImageWriter.write_rows

    def spy(self, y0, rows):
        calls.append(rows.shape[0])
        return original(self, y0, rows)
    monkeypatch.setattr(ImageWriter, "write_rows", spy)
    return calls


def test_tile_rows_makes_bands(colour_file, tmp_path, rows_written):
    got = _normal(colour_file, tmp_path, "--tile-rows", "7")
    assert rows_written == [7, 7, 7, 7, 7, 5]
    np.testing.assert_array_equal(got, hn.normal_map(colour_file[1]))
    rows_written.clear()
    _normal(colour_file, tmp_path, name="whole.png")
    assert rows_written == [40]


def test_max_memory_makes_bands(colour_file, tmp_path, rows_written):
    got = _normal(colour_file, tmp_path, "--max-memory", "20k")
    assert len(rows_written) > 1 and sum(rows_written) == 40
    np.testing.assert_array_equal(got, hn.normal_map(colour_file[1]))
    rows_written.clear()
    _normal(colour_file, tmp_path, "--max-memory", "1M", name="whole.png")
    assert rows_written == [40]


@pytest.mark.parametrize("jobs", [1, 3])
def test_jobs_sets_the_pool_size(colour_file, tmp_path, monkeypatch, jobs):
    for k in range(4):
        shutil.copy(colour_file[0], tmp_path / f"c{k}.png")
    workers = []
    original = concurrent.futures.ThreadPoolExecutor.__init__

    def spy(self, max_workers=None, *args, **kwargs):
        workers.append(max_workers)
        original(self, max_workers, *args, **kwargs)
    monkeypatch.setattr(concurrent.futures.ThreadPoolExecutor, "__init__", spy)
    assert main(["normal", str(tmp_path), "--out-dir", str(tmp_path / "o"), "-q",
                 "--jobs", str(jobs)]) == 0
    assert jobs in workers, workers  # a pool of --jobs workers (other pools may exist)
    assert len(os.listdir(tmp_path / "o")) == 4


def test_device_reaches_device_choice(colour_file, tmp_path, capsys):
    out = tmp_path / "n.png"
    assert main(["normal", str(colour_file[0]), "-o", str(out), "--device",
                 "no-such-device"]) == 1
    err = capsys.readouterr().err
    assert "no-such-device" in err and err.count("\n") == 1 and not out.exists()
    assert main(["normal", str(colour_file[0]), "-o", str(out), "--device", "pocl", "-q"]) == 0


# -- heightnorm normal --preview ---------------------------------------------------------------

def _normal_preview(colour_file, tmp_path, *options):
    out, preview = tmp_path / "n.png", tmp_path / "p.png"
    assert main(["normal", str(colour_file[0]), "-o", str(out), "--preview", str(preview),
                 "--preview-size", PREVIEW_SIZE_ARG, "-q", *options]) == 0
    return hn.read_image(out), hn.read_image(preview)


NORMAL_PREVIEW_OPTIONS = {
    "--preview-shape": (["--preview-shape", "cube"], dict(shape="cube")),
    "--preview-light": (["--preview-light", "-1,0,0.5"], dict(light=(-1.0, 0.0, 0.5))),
    "--preview-background": (["--preview-background", "#ff0000"],
                             dict(background=(255, 0, 0))),
    "--directx": (["--directx"], dict(convention="directx")),
}


@pytest.mark.parametrize("key", list(NORMAL_PREVIEW_OPTIONS))
def test_normal_preview_option_reaches_render(colour_file, tmp_path, key):
    argv, kwargs = NORMAL_PREVIEW_OPTIONS[key]
    packed, got = _normal_preview(colour_file, tmp_path, *argv)
    base = dict(shape="sphere", size=PREVIEW_SIZE, float_encoding="packed")
    want = hn.render_preview(packed, **{**base, **kwargs})
    np.testing.assert_array_equal(got[..., :3], want)
    # the same map rendered without the option: the option must reach the renderer
    assert _differs(want, hn.render_preview(packed, **base)), key


def test_normal_preview_default_and_size(colour_file, tmp_path):
    packed, got = _normal_preview(colour_file, tmp_path)
    assert got.shape == (PREVIEW_SIZE[1], PREVIEW_SIZE[0], 3)
    np.testing.assert_array_equal(got, hn.render_preview(packed, shape="sphere", size=PREVIEW_SIZE,
                                                         float_encoding="packed"))


def test_normal_preview_albedo(colour_file, tmp_path):
    packed, got = _normal_preview(colour_file, tmp_path, "--preview-albedo", "input")
    image = colour_file[1]
    want = hn.render_preview(packed, albedo=image, shape="sphere", size=PREVIEW_SIZE,
                             float_encoding="packed")
    np.testing.assert_array_equal(got, want)
    albedo = tmp_path / "albedo.png"
    hn.write_image(albedo, image[..., ::-1][..., 1:])  # a different colour texture
    _, other = _normal_preview(colour_file, tmp_path, "--overwrite", "--preview-albedo",
                               str(albedo))
    np.testing.assert_array_equal(other, hn.render_preview(
        packed, albedo=image[..., ::-1][..., 1:], shape="sphere", size=PREVIEW_SIZE,
        float_encoding="packed"))
    assert _differs(other, got)


# -- heightnorm preview ------------------------------------------------------------------------

def _preview(map_file, tmp_path, *options, name="p.png"):
    out = tmp_path / name
    assert main(["preview", str(map_file[0]), "-o", str(out), "--size", PREVIEW_SIZE_ARG, "-q",
                 *options]) == 0
    return hn.read_image(out)


PREVIEW_OPTIONS = {
    "--shape": (["--shape", "sphere"], dict(shape="sphere")),
    "--light": (["--light", "1,-1,0.5"], dict(light=(1.0, -1.0, 0.5))),
    "--yaw": (["--yaw", "30"], dict(yaw=30.0)),
    "--pitch": (["--pitch", "-25"], dict(pitch=-25.0)),
    "--roll": (["--roll", "15"], dict(roll=15.0)),
    "--directx": (["--directx"], dict(convention="directx")),
    "--strength": (["--strength", "2"], dict(strength=2.0)),
    "--ambient": (["--ambient", "0.5"], dict(ambient=0.5)),
    "--specular": (["--specular", "0.8"], dict(specular=0.8)),
    "--shininess": (["--shininess", "4"], dict(shininess=4.0)),
    "--background": (["--background", "10,200,30", "--shape", "sphere"],
                     dict(background=(10, 200, 30), shape="sphere")),
    "--compare": (["--compare"], dict(compare=True)),
}


@pytest.mark.parametrize("key", list(PREVIEW_OPTIONS))
def test_preview_option_reaches_render(map_file, tmp_path, key):
    argv, kwargs = PREVIEW_OPTIONS[key]
    got = _preview(map_file, tmp_path, *argv)
    base = dict(size=PREVIEW_SIZE, float_encoding="packed")
    want = hn.render_preview(map_file[1], **{**base, **kwargs})
    np.testing.assert_array_equal(got, want)
    default = hn.render_preview(map_file[1], **{**base, **({"shape": "sphere"}
                                                         if key == "--background" else {})})
    assert _differs(want, default), f"{key} must change the picture"


def test_preview_size_and_default_name(map_file, tmp_path, capsys):
    source = tmp_path / "m.png"
    shutil.copy(map_file[0], source)
    assert main(["preview", str(source), "--size", "30x20"]) == 0
    out = tmp_path / "m_preview.png"
    assert capsys.readouterr().out.strip() == str(out)
    assert hn.read_image(out).shape == (20, 30, 3)


def test_preview_albedo(map_file, tmp_path):
    albedo = tmp_path / "albedo.png"
    colours = _colour_image()[..., :3]
    hn.write_image(albedo, colours)
    got = _preview(map_file, tmp_path, "--albedo", str(albedo))
    want = hn.render_preview(map_file[1], albedo=colours, size=PREVIEW_SIZE,
                             float_encoding="packed")
    np.testing.assert_array_equal(got, want)
    assert _differs(got, hn.render_preview(map_file[1], size=PREVIEW_SIZE,
                                           float_encoding="packed"))


def _gif_frames(path):
    reader = oiio.ImageInput.open(str(path))
    try:
        fps = reader.spec().getattribute("FramesPerSecond")
        count = 0
        while reader.seek_subimage(count, 0):
            count += 1
    finally:
        reader.close()
    return count, fps


def test_preview_frames_and_fps(map_file, tmp_path):
    out = tmp_path / "a.gif"
    assert main(["preview", str(map_file[0]), "-o", str(out), "--size", PREVIEW_SIZE_ARG,
                 "--frames", "3", "--fps", "5", "-q"]) == 0
    count, fps = _gif_frames(out)
    assert count == 3
    assert fps is not None and abs(float(fps[0]) / float(fps[1]) - 5) < 0.01
    assert main(["preview", str(map_file[0]), "-o", str(out), "--size", PREVIEW_SIZE_ARG,
                 "--frames", "2", "--fps", "20", "-q", "--overwrite"]) == 0
    count, fps = _gif_frames(out)
    assert count == 2 and abs(float(fps[0]) / float(fps[1]) - 20) < 0.01


def test_preview_png_frames(map_file, tmp_path):
    out = tmp_path / "f.png"
    assert main(["preview", str(map_file[0]), "-o", str(out), "--size", PREVIEW_SIZE_ARG,
                 "--frames", "3", "--png-frames", "-q"]) == 0
    assert sorted(os.listdir(tmp_path)) == ["f_000.png", "f_001.png", "f_002.png"]
    frames = hn.render_preview_frames(map_file[1], frames=3, size=PREVIEW_SIZE,
                                      float_encoding="packed")
    for k, frame in enumerate(frames):
        np.testing.assert_array_equal(hn.read_image(tmp_path / f"f_{k:03d}.png"), frame)
    assert _differs(frames[0], frames[1])


def test_preview_overwrite_quiet_and_device(map_file, tmp_path, capsys):
    out = tmp_path / "p.png"
    out.write_bytes(b"kept")
    argv = ["preview", str(map_file[0]), "-o", str(out), "--size", PREVIEW_SIZE_ARG]
    assert main(argv) == 1 and out.read_bytes() == b"kept"
    assert "already exists" in capsys.readouterr().err
    assert main(argv + ["--overwrite"]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    assert main(argv + ["--overwrite", "-q"]) == 0
    assert capsys.readouterr().out == ""
    out.unlink()
    assert main(argv + ["--device", "no-such-device"]) == 1
    err = capsys.readouterr().err
    assert "no-such-device" in err and err.count("\n") == 1 and not out.exists()


# -- the top-level parser ----------------------------------------------------------------------

def test_version_help_and_debug(capsys, tmp_path):
    with pytest.raises(SystemExit) as info:
        main(["--version"])
    assert info.value.code == 0 and capsys.readouterr().out.startswith("heightnorm ")
    for argv in (["-h"], ["normal", "-h"], ["preview", "-h"]):
        with pytest.raises(SystemExit) as info:
            main(argv)
        assert info.value.code == 0 and "usage:" in capsys.readouterr().out
    with pytest.raises(FileNotFoundError):
        main(["--debug", "normal", str(tmp_path / "missing.png")])
    assert main(["normal", str(tmp_path / "missing.png")]) == 1


# -- texture outputs (.dds / .ktx2) ------------------------------------------------------------

def _texture(colour_file, tmp_path, name, *argv):
    out = tmp_path / name
    assert main(["normal", str(colour_file[0]), "-o", str(out), "-q", *argv]) == 0
    return read_ktx2(out.read_bytes()) if name.endswith(".ktx2") else read_dds(out.read_bytes())


def test_texture_options_change_the_file(colour_file, tmp_path):
    base = _texture(colour_file, tmp_path, "base.dds")
    assert base["dxgi_format"] == 83 and base["mip_count"] > 1  # BC5 UNORM, full chain
    assert _texture(colour_file, tmp_path, "rg8.dds", "--texture", "rg8")["format"] == "rg8"
    assert _texture(colour_file, tmp_path, "one.dds", "--no-mipmaps")["mip_count"] == 1
    assert _texture(colour_file, tmp_path, "leg.dds", "--legacy-dds")["fourcc"] == b"ATI2"
    kaiser = _texture(colour_file, tmp_path, "kaiser.dds", "--mip-filter", "kaiser")
    assert kaiser["levels"][0] == base["levels"][0]  # the base level is the map itself
    assert kaiser["levels"][1] != base["levels"][1]
    # edges matter where the filter reaches past them (the box of an even size does not)
    clamp = _texture(colour_file, tmp_path, "clamp.dds", "--mip-filter", "kaiser",
                     "--mip-edge", "clamp")
    assert clamp["levels"][1] != kaiser["levels"][1]
    fast = _texture(colour_file, tmp_path, "fast.dds", "--bc-quality", "fast")
    assert fast["levels"][0] != base["levels"][0]
    assert _texture(colour_file, tmp_path, "z.ktx2", "--zstd")["supercompression"] == 2


def test_roughness_options_write_bc4_mips(colour_file, tmp_path):
    files = {}
    for method in ("vmf", "toksvig"):
        rough = tmp_path / f"r_{method}.dds"
        _texture(colour_file, tmp_path, f"n_{method}.dds", "--roughness", "0.3",
                 "--roughness-method", method, "--roughness-out", str(rough))
        files[method] = read_dds(rough.read_bytes())
        assert files[method]["dxgi_format"] == 80 and files[method]["mip_count"] > 1  # BC4
    assert files["vmf"]["levels"][0] == files["toksvig"]["levels"][0]  # the base roughness
    assert files["vmf"]["levels"][-1] != files["toksvig"]["levels"][-1]


# -- the table ---------------------------------------------------------------------------------

#: command -> option (its longest spelling, or the positional's dest) -> the test that checks it
COVERAGE = {
    "": {"--help": "test_version_help_and_debug", "--version": "test_version_help_and_debug",
         "--debug": "test_version_help_and_debug"},
    "normal": {
        "--help": "test_version_help_and_debug",
        "inputs": "test_jobs_sets_the_pool_size",
        "--output": "test_output_and_out_dir_and_suffix",
        "--out-dir": "test_output_and_out_dir_and_suffix",
        "--suffix": "test_output_and_out_dir_and_suffix",
        "--format": "test_format_picks_the_file_type",
        "--jobs": "test_jobs_sets_the_pool_size",
        "--skip-existing": "test_skip_existing_and_overwrite",
        "--max-memory": "test_max_memory_makes_bands",
        "--tile-rows": "test_tile_rows_makes_bands",
        "--quiet": "test_quiet_silences_the_paths",
        "--source": "test_every_source_differs_from_luminance",
        "--srgb": "test_option_reaches_normal_map",
        "--invert-height": "test_option_reaches_normal_map",
        "--strength": "test_option_reaches_normal_map",
        "--filter": "test_option_reaches_normal_map",
        "--edge": "test_option_reaches_normal_map",
        "--directx": "test_option_reaches_normal_map",
        "--invert-x": "test_option_reaches_normal_map",
        "--invert-y": "test_option_reaches_normal_map",
        "--dequantize": "test_option_reaches_normal_map",
        "--flatten": "test_option_reaches_normal_map",
        "--blur": "test_option_reaches_normal_map",
        "--detail": "test_option_reaches_normal_map",
        "--bits": "test_bits_32_is_float",
        "--alpha": "test_alpha_modes_set_the_fourth_channel",
        "--png-compression": "test_png_compression_sets_the_zlib_level",
        "--overwrite": "test_skip_existing_and_overwrite",
        "--device": "test_device_reaches_device_choice",
        "--preview": "test_normal_preview_default_and_size",
        "--preview-shape": "test_normal_preview_option_reaches_render",
        "--preview-size": "test_normal_preview_default_and_size",
        "--preview-light": "test_normal_preview_option_reaches_render",
        "--preview-albedo": "test_normal_preview_albedo",
        "--preview-background": "test_normal_preview_option_reaches_render",
        "--like": "test_toolkit_cli::test_like_reuses_settings_explicit_options_win",
        "--texture": "test_texture_options_change_the_file",
        "--no-mipmaps": "test_texture_options_change_the_file",
        "--mip-filter": "test_texture_options_change_the_file",
        "--mip-edge": "test_texture_options_change_the_file",
        "--bc-quality": "test_texture_options_change_the_file",
        "--legacy-dds": "test_texture_options_change_the_file",
        "--zstd": "test_texture_options_change_the_file",
        "--roughness": "test_roughness_options_write_bc4_mips",
        "--roughness-method": "test_roughness_options_write_bc4_mips",
        "--roughness-out": "test_roughness_options_write_bc4_mips",
    },
    "preview": {
        "--help": "test_version_help_and_debug",
        "normal_map": "test_preview_size_and_default_name",
        "--output": "test_preview_overwrite_quiet_and_device",
        "--albedo": "test_preview_albedo",
        "--shape": "test_preview_option_reaches_render",
        "--light": "test_preview_option_reaches_render",
        "--yaw": "test_preview_option_reaches_render",
        "--pitch": "test_preview_option_reaches_render",
        "--roll": "test_preview_option_reaches_render",
        "--size": "test_preview_size_and_default_name",
        "--directx": "test_preview_option_reaches_render",
        "--strength": "test_preview_option_reaches_render",
        "--ambient": "test_preview_option_reaches_render",
        "--specular": "test_preview_option_reaches_render",
        "--shininess": "test_preview_option_reaches_render",
        "--background": "test_preview_option_reaches_render",
        "--compare": "test_preview_option_reaches_render",
        "--frames": "test_preview_frames_and_fps",
        "--fps": "test_preview_frames_and_fps",
        "--png-frames": "test_preview_png_frames",
        "--overwrite": "test_preview_overwrite_quiet_and_device",
        "--quiet": "test_preview_overwrite_quiet_and_device",
        "--device": "test_preview_overwrite_quiet_and_device",
        "--ao": "test_maps_cli::test_preview_command_takes_the_ao",
        "--mesh": "test_preview_mesh::test_cli_preview_mesh",
        "--quads": "test_preview_mesh::test_cli_quads_picks_the_triangulation",
    },
}


@pytest.mark.parametrize("command", list(COVERAGE))
def test_every_option_has_a_test(command):
    parsers = _subparsers()
    options = _option_names(parsers[command])
    missing = sorted(options - set(COVERAGE[command]))
    stale = sorted(set(COVERAGE[command]) - options)
    assert not missing, f"'heightnorm {command}' options without a test in COVERAGE: {missing}"
    assert not stale, f"COVERAGE lists options 'heightnorm {command}' no longer has: {stale}"
    for test in COVERAGE[command].values():  # "name" here, or "module::name" in tests/
        module, _, name = test.rpartition("::")
        where = vars(importlib.import_module(module)) if module else globals()
        assert callable(where.get(name)), test
    # every table of library options names options that exist
    for table, sub in ((LIBRARY_OPTIONS, "normal"), (NORMAL_PREVIEW_OPTIONS, "normal"),
                       (PREVIEW_OPTIONS, "preview")):
        if sub == command:
            for argv, _ in table.values():
                flag = argv[0].split("=")[0]
                assert any(flag in a.option_strings for a in parsers[sub]._actions), flag
