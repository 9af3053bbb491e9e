"""``heightnorm maps`` end to end through main(): every map from one height field."""

import numpy as np
import pytest

import heightnorm as hn
from heightnorm.cli import main
from heightnorm.cli.maps import DEFAULT_CURVATURE_SCALE


@pytest.fixture
def texture(tmp_path, rng):
    """A small 8-bit RGB image with some relief."""
    from scipy import ndimage
    base = ndimage.gaussian_filter(rng.random((64, 96)), 2.0, mode="wrap")
    base = (base - base.min()) / (base.max() - base.min())
    rgb = np.stack([base, base * 0.8, base * 0.6], -1)
    path = tmp_path / "rock.png"
    hn.write_image(path, np.round(rgb * 255).astype(np.uint8))
    return path


def quantize(values, bits=8):
    top = (1 << bits) - 1
    return np.round(np.clip(values, 0, 1) * top).astype(np.uint8 if bits == 8 else np.uint16)


def test_default_set_matches_the_library(texture, capsys):
    assert main(["maps", str(texture), "--blur", "1", "--strength", "6"]) == 0
    printed = capsys.readouterr().out.split()
    names = [f"rock_{m}.png" for m in ("normal", "height", "ao", "curvature")]
    assert [p.rsplit("/", 1)[-1] for p in printed] == names
    image = hn.read_image(texture)
    height = hn.filter_height(hn.height_from_image(image), blur=1.0)
    folder = texture.parent
    np.testing.assert_array_equal(hn.read_image(folder / "rock_normal.png"),
                                  hn.pack_normals(hn.height_to_normal(height, strength=6)))
    stored_height = hn.read_image(folder / "rock_height.png")
    assert stored_height.dtype == np.uint16
    np.testing.assert_array_equal(stored_height[..., 0], quantize(height, 16))
    ao = hn.ambient_occlusion(height, strength=6)
    np.testing.assert_array_equal(hn.read_image(folder / "rock_ao.png")[..., 0], quantize(ao))
    k = hn.curvature(height, strength=6)
    np.testing.assert_array_equal(hn.read_image(folder / "rock_curvature.png")[..., 0],
                                  quantize(0.5 + DEFAULT_CURVATURE_SCALE * k))
    assert not (folder / "rock_cavity.png").exists()


def test_chosen_maps_options_and_out_dir(texture, tmp_path):
    out = tmp_path / "set"
    assert main(["maps", str(texture), "--out-dir", str(out), "--maps",
                 "convexity,concavity,cavity,ao", "--bits", "16", "--edge", "clamp",
                 "--ao-radius", "12", "--ao-directions", "8", "--cavity-radius", "3",
                 "--curvature-sigma", "1.5", "--curvature-scale", "3", "--invert-height",
                 "-q"]) == 0
    assert sorted(p.name for p in out.iterdir()) == sorted(
        f"rock_{m}.png" for m in ("convexity", "concavity", "cavity", "ao"))
    height = hn.height_from_image(hn.read_image(texture), invert=True)
    k = hn.curvature(height, sigma=1.5, edge="clamp")
    np.testing.assert_array_equal(hn.read_image(out / "rock_convexity.png")[..., 0],
                                  quantize(6 * np.maximum(k, 0), 16))
    np.testing.assert_array_equal(hn.read_image(out / "rock_concavity.png")[..., 0],
                                  quantize(6 * np.maximum(-k, 0), 16))
    np.testing.assert_array_equal(
        hn.read_image(out / "rock_cavity.png")[..., 0],
        quantize(hn.cavity(height, radius=3, directions=8, edge="clamp"), 16))
    np.testing.assert_array_equal(
        hn.read_image(out / "rock_ao.png")[..., 0],
        quantize(hn.ambient_occlusion(height, radius=12, directions=8, edge="clamp"), 16))


def test_directx_normal(texture, tmp_path):
    assert main(["maps", str(texture), "--maps", "normal", "--directx", "--out-dir",
                 str(tmp_path / "dx"), "-q"]) == 0
    want = hn.normal_map(hn.read_image(texture), convention="directx")
    got = hn.read_image(tmp_path / "dx" / "rock_normal.png")
    assert np.abs(got.astype(int) - want).max() <= 1  # fused kernel vs float path: ties


def test_refuses_existing_outputs_and_writes_nothing(texture, capsys):
    folder = texture.parent
    (folder / "rock_ao.png").write_bytes(b"keep")
    assert main(["maps", str(texture)]) == 1
    err = capsys.readouterr().err
    assert "rock_ao.png" in err and "already exists" in err and "Traceback" not in err
    assert (folder / "rock_ao.png").read_bytes() == b"keep"
    assert not (folder / "rock_normal.png").exists()
    assert main(["maps", str(texture), "--overwrite", "-q"]) == 0
    assert hn.read_image(folder / "rock_ao.png").shape == (64, 96, 1)


def test_bad_input_one_line_and_batch_goes_on(texture, tmp_path, capsys):
    bad = tmp_path / "broken.png"
    bad.write_bytes(b"not a png")
    assert main(["maps", str(bad), str(texture), "--maps", "ao", "-q"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("heightnorm: error: ") and "broken.png" in err[0]
    assert not (tmp_path / "broken_ao.png").exists()
    assert (texture.parent / "rock_ao.png").exists()


def test_folder_input_skips_earlier_maps(texture, capsys):
    assert main(["maps", str(texture), "--maps", "ao,curvature", "-q"]) == 0
    assert main(["maps", str(texture.parent), "--maps", "cavity"]) == 0
    out = capsys.readouterr().out.split()
    assert [p.rsplit("/", 1)[-1] for p in out] == ["rock_cavity.png"]


@pytest.mark.parametrize("argv, message", [
    (["--maps", "ao,roughness"], "--maps"),
    (["--ao-radius", "0"], "--ao-radius"),
    (["--ao-directions", "0"], "--ao-directions"),
    (["--curvature-sigma", "-1"], "--curvature-sigma"),
])
def test_bad_options(texture, capsys, argv, message):
    with pytest.raises(SystemExit) as exc:
        main(["maps", str(texture), *argv])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
    assert not (texture.parent / "rock_normal.png").exists()


def test_preview_and_gltf(texture, tmp_path, capsys):
    preview = tmp_path / "sphere.png"
    assert main(["maps", str(texture), "--maps", "normal", "--gltf", "--preview", str(preview),
                 "--preview-size", "96x64", "-q"]) == 0
    image = hn.read_image(preview)
    assert image.shape == (64, 96, 3)
    assert (texture.parent / "rock.glb").read_bytes()[:4] == b"glTF"
    # The preview is the library's, shaded by the AO of the same height.
    height = hn.height_from_image(hn.read_image(texture))
    normals = hn.pack_normals(hn.height_to_normal(height))
    want = hn.render_preview(normals, albedo=hn.read_image(texture), shape="sphere",
                             size=(96, 64), occlusion=hn.ambient_occlusion(height))
    np.testing.assert_array_equal(image, want)


def test_preview_takes_one_input(texture, tmp_path, capsys):
    other = tmp_path / "other.png"
    other.write_bytes(texture.read_bytes())
    assert main(["maps", str(texture), str(other), "--preview", str(tmp_path / "p.png")]) == 1
    assert "--preview" in capsys.readouterr().err
    assert not (tmp_path / "p.png").exists() and not (tmp_path / "rock_normal.png").exists()


def test_help_lists_the_maps(capsys):
    with pytest.raises(SystemExit):
        main(["maps", "--help"])
    text = capsys.readouterr().out
    for word in ("--ao-radius", "--curvature-scale", "--gltf", "cavity", "16-bit"):
        assert word in text


def test_preview_command_takes_the_ao(texture, tmp_path):
    assert main(["maps", str(texture), "--maps", "normal,ao", "-q"]) == 0
    folder = texture.parent
    plain, shaded = tmp_path / "plain.png", tmp_path / "shaded.png"
    assert main(["preview", str(folder / "rock_normal.png"), "-o", str(plain), "--size",
                 "64", "-q"]) == 0
    assert main(["preview", str(folder / "rock_normal.png"), "--ao", str(folder / "rock_ao.png"),
                 "-o", str(shaded), "--size", "64", "-q"]) == 0
    want = hn.render_preview(hn.read_image(folder / "rock_normal.png"), size=(64, 64),
                             float_encoding="packed",
                             occlusion=hn.read_image(folder / "rock_ao.png")[..., 0])
    np.testing.assert_array_equal(hn.read_image(shaded), want)
    a, b = hn.read_image(plain).astype(int), hn.read_image(shaded).astype(int)
    assert (b <= a).all() and (b < a).any()  # occlusion only darkens


@pytest.mark.parametrize("maps", ["normal", "ao,cavity", "height,curvature,convexity"])
def test_progress_stages_match_the_work(texture, maps):
    from heightnorm.cli import build_parser
    from heightnorm.cli.maps import compute_set, stages
    args = build_parser().parse_args(["maps", str(texture), "--maps", maps])
    calls = []
    compute_set(hn.read_image(texture), args, step=lambda: calls.append(1))
    assert len(calls) == stages(args)


@pytest.mark.parametrize("bits, extra", [(16, []), (8, ["--srgb"])])
def test_same_height_as_the_normal_command(tmp_path, rng, bits, extra):
    """With --dequantize (levels of the input, sRGB-encoded domain with --srgb) and the other
    detail options, the maps' normal map is the one 'heightnorm normal' makes."""
    from scipy import ndimage
    base = ndimage.gaussian_filter(rng.random((48, 64)), 3.0, mode="wrap")
    base = (base - base.min()) / (base.max() - base.min())
    top = (1 << bits) - 1
    image = np.round(np.stack([base] * 3, -1) * top).astype(np.uint8 if bits == 8 else np.uint16)
    path = tmp_path / "photo.png"
    hn.write_image(path, image)
    options = ["--dequantize", "--blur", "0.8", "--flatten", "12", "--invert-height", "-s", "100",
               *extra]
    assert main(["maps", str(path), "--maps", "normal", "-q", *options]) == 0
    assert main(["normal", str(path), "-o", str(tmp_path / "n.png"), "-q", *options]) == 0
    got = hn.read_image(tmp_path / "photo_normal.png").astype(int)
    want = hn.read_image(tmp_path / "n.png").astype(int)
    assert np.abs(got - want).max() <= 1  # the fused packing may round a tie the other way
