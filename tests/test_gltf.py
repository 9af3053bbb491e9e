"""write_gltf: the .glb read back with pygltflib, checked against the glTF 2.0 rules, and opened
in Blender's glTF importer when Blender is installed."""

import json
import shutil
import struct
import subprocess
from pathlib import Path

import numpy as np
import pytest
from conftest import bpy_python, needs_bpy

import heightnorm as hn

pygltflib = pytest.importorskip("pygltflib")

INSPECT = Path(__file__).parent / "blender" / "inspect_glb.py"


@pytest.fixture
def material(rng):
    albedo = rng.integers(0, 256, (24, 40, 3), dtype=np.uint8)
    height = rng.random((24, 40)).astype(np.float32)
    normal = hn.pack_normals(hn.height_to_normal(height))
    ao = hn.ambient_occlusion(height, radius=8)
    return albedo, normal, ao


def decode_png(data: bytes, tmp_path: Path, name: str) -> np.ndarray:
    path = tmp_path / name
    path.write_bytes(data)
    return hn.read_image(path)


def test_round_trip_and_khronos_rules(material, tmp_path):
    albedo, normal, ao = material
    path = tmp_path / "m.glb"
    hn.write_gltf(path, albedo=albedo, normal=normal, occlusion=ao)
    raw = path.read_bytes()
    magic, version, length = struct.unpack_from("<4sII", raw)
    assert (magic, version, length) == (b"glTF", 2, len(raw))
    g = pygltflib.GLTF2().load(str(path))
    blob = g.binary_blob()
    assert g.asset.version == "2.0" and g.buffers[0].uri is None  # embedded, no side files
    prim = g.meshes[0].primitives[0]
    attrs = prim.attributes

    def read(index, dtype, width):
        acc = g.accessors[index]
        view = g.bufferViews[acc.bufferView]
        assert view.byteOffset % 4 == 0
        data = np.frombuffer(blob, dtype, acc.count * width, view.byteOffset)
        return data.reshape(acc.count, width) if width > 1 else data

    pos = read(attrs.POSITION, np.float32, 3)
    acc = g.accessors[attrs.POSITION]
    np.testing.assert_allclose(acc.min, pos.min(0))  # POSITION needs min/max
    np.testing.assert_allclose(acc.max, pos.max(0))
    assert np.ptp(pos[:, 0]) / np.ptp(pos[:, 1]) == pytest.approx(40 / 24)
    np.testing.assert_array_equal(read(attrs.NORMAL, np.float32, 3), [[0, 0, 1]] * 4)
    tangents = read(attrs.TANGENT, np.float32, 4)
    assert (np.abs(tangents[:, 3]) == 1).all()
    np.testing.assert_allclose(np.linalg.norm(tangents[:, :3], axis=1), 1)
    uv = read(attrs.TEXCOORD_0, np.float32, 2)
    indices = read(prim.indices, np.uint16, 1)
    # Front faces counter-clockwise seen from +Z.
    for a, b, c in indices.reshape(-1, 3):
        assert np.cross(pos[b] - pos[a], pos[c] - pos[a])[2] > 0
    # T points toward +u, and the bitangent w * cross(N, T) toward -v (glTF's v is down the
    # image), which is +Y up: the OpenGL convention glTF uses.
    for k in range(4):
        assert (uv[k, 0] > 0.5) == (pos[k, 0] > 0) and (uv[k, 1] > 0.5) == (pos[k, 1] < 0)
    mat = g.materials[0]
    textures = {name: g.images[g.textures[info.index].source] for name, info in (
        ("base", mat.pbrMetallicRoughness.baseColorTexture), ("normal", mat.normalTexture),
        ("occlusion", mat.occlusionTexture),
        ("mr", mat.pbrMetallicRoughness.metallicRoughnessTexture))}
    images = {}
    for name, image in textures.items():
        assert image.mimeType == "image/png" and image.uri is None
        view = g.bufferViews[image.bufferView]
        images[name] = decode_png(blob[view.byteOffset:view.byteOffset + view.byteLength],
                                  tmp_path, f"{name}.png")
    np.testing.assert_array_equal(images["base"], albedo)
    np.testing.assert_array_equal(images["normal"], normal)
    orm = images["occlusion"]
    np.testing.assert_array_equal(orm[..., 0], np.round(ao * 255).astype(np.uint8))
    assert (orm[..., 1] == 255).all() and (orm[..., 2] == 0).all()  # roughness 1, metal 0
    assert textures["mr"] is textures["occlusion"]


def test_without_occlusion_and_grey_albedo(material, tmp_path):
    albedo, normal, _ = material
    path = tmp_path / "plain.glb"
    hn.write_gltf(path, albedo=albedo[..., 0], normal=normal)
    g = pygltflib.GLTF2().load(str(path))
    assert g.materials[0].occlusionTexture is None and len(g.images) == 2
    assert g.materials[0].pbrMetallicRoughness.metallicFactor == 0.0


def test_refusals(material, tmp_path):
    albedo, normal, ao = material
    path = tmp_path / "m.glb"
    path.write_bytes(b"keep")
    with pytest.raises(FileExistsError, match="m.glb"):
        hn.write_gltf(path, albedo=albedo, normal=normal)
    assert path.read_bytes() == b"keep"
    with pytest.raises(ValueError, match=".glb"):
        hn.write_gltf(tmp_path / "m.gltf", albedo=albedo, normal=normal)
    with pytest.raises(ValueError, match="normal"):
        hn.write_gltf(tmp_path / "n.glb", albedo=albedo, normal=normal[..., 0])
    with pytest.raises(ValueError, match="occlusion"):
        hn.write_gltf(tmp_path / "n.glb", albedo=albedo, normal=normal, occlusion=normal)
    assert not (tmp_path / "n.glb").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.glb"]  # no temporary left


def _blender_report(command, tmp_path, *extra):
    out = tmp_path / "report.json"
    subprocess.run(command + [str(tmp_path / "m.glb"), str(out), *extra], check=True,
                   capture_output=True, timeout=240, cwd=tmp_path)
    return json.loads(out.read_text())


def _check_nodes(report):
    nodes = report["materials"]["heightnorm"]
    by_image = {n.get("image"): n for n in nodes if n["type"] == "ShaderNodeTexImage"}
    normal = by_image["normal"]
    assert normal["colorspace"] == "Non-Color"
    assert ["ShaderNodeNormalMap", "Color"] in normal["links_out"]
    normal_map = next(n for n in nodes if n["type"] == "ShaderNodeNormalMap")
    assert ["ShaderNodeBsdfPrincipled", "Normal"] in normal_map["links_out"]
    assert by_image["albedo"]["colorspace"] == "sRGB"
    assert ["ShaderNodeBsdfPrincipled", "Base Color"] in by_image["albedo"]["links_out"]
    assert by_image["orm"]["colorspace"] == "Non-Color"
    assert report["uv_layers"] and report["vertices"] == 4


@pytest.mark.skipif(shutil.which("blender") is None, reason="Blender is not installed")
def test_blender_importer_puts_the_normal_map_on_a_normal_map_node(material, tmp_path):
    albedo, normal, ao = material
    hn.write_gltf(tmp_path / "m.glb", albedo=albedo, normal=normal, occlusion=ao)
    _check_nodes(_blender_report(["blender", "-b", "--factory-startup", "--python",
                                  str(INSPECT), "--"], tmp_path))


@needs_bpy
def test_blender_render_shows_the_relief(tmp_path):
    """Cycles (the bpy wheel) renders the brick set's quad under a grazing light: with the
    normal map linked it differs clearly from the same quad without it."""
    image = hn.read_image(Path(__file__).parent.parent / "examples" / "brick.png")
    height = hn.height_from_image(image)[:128, :128]
    hn.write_gltf(tmp_path / "m.glb", albedo=image[:128, :128],
                  normal=hn.pack_normals(hn.height_to_normal(height)),
                  occlusion=hn.ambient_occlusion(height))
    report = _blender_report([bpy_python(), str(INSPECT)], tmp_path, str(tmp_path))
    _check_nodes(report)
    assert report["render_difference_rms"] > 0.02, report
