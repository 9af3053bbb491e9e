"""heightnorm.load_mesh: OBJ (read here) and PLY, glTF/GLB, STL (through trimesh)."""

import numpy as np
import pytest

import heightnorm
from heightnorm.mesh.loading import TriangleMesh

trimesh = pytest.importorskip("trimesh")

QUAD_OBJ = """# a quad whose 1-3 UV diagonal is shorter, and a triangle with negative indices
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
v 2 0 0
vt 0 0
vt 1 0
vt 1.5 1.5
vt 0 1
vn 0 0 1
f 1/1/1 2/2/1 3/3/1 4/4/1
f -4/-3/-1 -1/-4/-1 -3/-2/-1
"""


def test_obj_quads_split_like_mikktspace(tmp_path):
    path = tmp_path / "quad.obj"
    path.write_text(QUAD_OBJ)
    mesh = heightnorm.load_mesh(path, quads="mikktspace")
    assert mesh.triangle_count == 3
    p = mesh.positions[mesh.triangles]
    # quad 1 2 3 4 splits along 2-4 (positions (1,0,0)-(0,1,0)) because that UV diagonal is shorter
    assert p[0].tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    assert p[1].tolist() == [[1, 0, 0], [1, 1, 0], [0, 1, 0]]
    assert p[2].tolist() == [[1, 0, 0], [2, 0, 0], [1, 1, 0]]
    np.testing.assert_array_equal(mesh.normals, np.tile([0, 0, 1], (len(mesh.normals), 1)))
    assert mesh.uvs is not None and mesh.tangents is None
    assert mesh.corner_tangents().shape == (3, 3, 4)


def test_obj_quads_split_fixed_with_the_quads_mikktspace_tangents(tmp_path):
    """By default quads split along 0-2 (as Blender renders and bakes them), and each corner
    keeps the tangent MikkTSpace gives that corner of the quad (its split along 2-4 here)."""
    path = tmp_path / "quad.obj"
    path.write_text(QUAD_OBJ)
    mesh = heightnorm.load_mesh(path)
    p = mesh.positions[mesh.triangles]
    assert p[0].tolist() == [[0, 0, 0], [1, 0, 0], [1, 1, 0]]
    assert p[1].tolist() == [[0, 0, 0], [1, 1, 0], [0, 1, 0]]
    assert p[2].tolist() == [[1, 0, 0], [2, 0, 0], [1, 1, 0]]
    mikk = heightnorm.load_mesh(path, quads="mikktspace")
    assert mesh.tangent_triangles is not None and mikk.tangent_triangles is None
    face_of_row = [0, 0, 1]  # the quad's two triangles, then the triangle
    by_corner = {}
    for face, tri, tangents in zip(face_of_row, mikk.triangles, mikk.corner_tangents(),
                                   strict=True):
        for v, t in zip(tri, tangents, strict=True):
            by_corner.setdefault((face, int(v)), t.tolist())
    for face, tri, tangents in zip(face_of_row, mesh.triangles, mesh.corner_tangents(),
                                   strict=True):
        for v, t in zip(tri, tangents, strict=True):
            assert t.tolist() == by_corner[face, int(v)]
    # a quad MikkTSpace splits along 0-2 too needs no tangent triangles
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                    "f 1/1 2/2 3/3 4/4\n")
    assert heightnorm.load_mesh(path).tangent_triangles is None
    with pytest.raises(ValueError, match="quads"):
        heightnorm.load_mesh(path, quads="beauty")


def test_obj_without_normals_gets_smooth_ones(tmp_path):
    path = tmp_path / "tent.obj"
    path.write_text("v -1 0 0\nv 0 0 1\nv 1 0 0\nv -1 1 0\nv 0 1 1\nv 1 1 0\n"
                    "f 1 2 5 4\nf 2 3 6 5\n")
    mesh = heightnorm.load_mesh(path)
    assert mesh.uvs is None
    ridge = np.all(mesh.positions == [0, 0, 1], axis=1)
    np.testing.assert_allclose(mesh.normals[ridge][0], [0, 0, 1], atol=1e-6)
    with pytest.raises(ValueError, match="no UVs"):
        mesh.corner_tangents()


def _trimesh_quad():
    v = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    f = np.array([[0, 1, 2], [0, 2, 3]])
    uv = np.array([[0, 0], [1, 0], [1, 1], [0, 1.0]])
    n = np.tile([0, 0.6, 0.8], (4, 1))
    return trimesh.Trimesh(v, f, vertex_normals=n, visual=trimesh.visual.TextureVisuals(uv=uv),
                           process=False)


@pytest.mark.parametrize("suffix", [".glb", ".gltf", ".ply"])
def test_trimesh_formats_keep_uvs_and_normals(tmp_path, suffix):
    path = tmp_path / f"quad{suffix}"
    _trimesh_quad().export(path)
    mesh = heightnorm.load_mesh(path)
    assert mesh.triangles.tolist() == [[0, 1, 2], [0, 2, 3]]
    np.testing.assert_allclose(mesh.uvs, [[0, 0], [1, 0], [1, 1], [0, 1]], atol=1e-6)  # v up
    np.testing.assert_allclose(mesh.normals, np.tile([0, 0.6, 0.8], (4, 1)), atol=1e-6)


def test_stl_has_no_uvs_and_welded_smooth_normals(tmp_path):
    path = tmp_path / "box.stl"
    trimesh.creation.box().export(path)
    mesh = heightnorm.load_mesh(path)
    assert mesh.uvs is None and mesh.triangle_count == 12
    corner = mesh.positions[0]
    np.testing.assert_allclose(np.abs(mesh.normals[0]), np.full(3, 3 ** -0.5), atol=1e-5)
    assert np.sign(mesh.normals[0]).tolist() == np.sign(corner).tolist()


def test_gltf_tangents_are_read(tmp_path):
    """A glTF TANGENT attribute is kept (trimesh drops it; it is read from the file)."""
    import json
    import struct
    path = tmp_path / "quad.glb"
    _trimesh_quad().export(path)
    data = path.read_bytes()
    jlen = struct.unpack_from("<I", data, 12)[0]
    doc = json.loads(data[20:20 + jlen])
    binary = bytearray(data[20 + jlen + 8:])
    tangents = np.tile(np.float32([0, 1, 0, -1]), (4, 1))
    doc["bufferViews"].append({"buffer": 0, "byteOffset": len(binary), "byteLength": 64})
    binary += tangents.tobytes()
    doc["buffers"][0]["byteLength"] = len(binary)
    doc["accessors"].append({"bufferView": len(doc["bufferViews"]) - 1, "componentType": 5126,
                             "count": 4, "type": "VEC4"})
    doc["meshes"][0]["primitives"][0]["attributes"]["TANGENT"] = len(doc["accessors"]) - 1
    text = json.dumps(doc).encode()
    text += b" " * (-len(text) % 4)
    out = (struct.pack("<4sII", b"glTF", 2, 12 + 8 + len(text) + 8 + len(binary))
           + struct.pack("<I4s", len(text), b"JSON") + text
           + struct.pack("<I4s", len(binary), b"BIN\0") + bytes(binary))
    path.write_bytes(out)
    mesh = heightnorm.load_mesh(path)
    np.testing.assert_array_equal(mesh.tangents, tangents)
    assert mesh.corner_tangents()[1, 2].tolist() == [0, 1, 0, -1]


def test_errors_name_the_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.obj"):
        heightnorm.load_mesh(tmp_path / "nope.obj")
    with pytest.raises(ValueError, match="unknown mesh format"):
        heightnorm.load_mesh(tmp_path / "x.fbx")
    bad = tmp_path / "bad.obj"
    bad.write_text("v 0 0 0\nf 1 2 3\n")
    with pytest.raises(ValueError, match="bad.obj.*missing vertex"):
        heightnorm.load_mesh(bad)
    empty = tmp_path / "empty.obj"
    empty.write_text("v 0 0 0\n")
    with pytest.raises(ValueError, match="no faces"):
        heightnorm.load_mesh(empty)


def test_from_arrays_validates():
    with pytest.raises(ValueError, match="index vertices"):
        TriangleMesh.from_arrays(np.zeros((3, 3)), [[0, 1, 3]])
    mesh = TriangleMesh.from_arrays(np.eye(3), [[0, 1, 2]])
    assert not mesh.positions.flags.writeable
    centre, radius = mesh.bounding_sphere
    assert radius > 0


def test_missing_trimesh_gives_an_install_hint(tmp_path, monkeypatch):
    import sys

    from heightnorm.mesh.loading import MissingDependencyError
    path = tmp_path / "quad.ply"
    _trimesh_quad().export(path)
    monkeypatch.setitem(sys.modules, "trimesh", None)  # import trimesh now fails
    with pytest.raises(MissingDependencyError, match=r'quad.ply.*pip install "heightnorm\[mesh\]"'):
        heightnorm.load_mesh(path)
    assert issubclass(MissingDependencyError, ImportError)
    assert issubclass(MissingDependencyError, heightnorm.HeightnormError)


def test_obj_fast_and_line_by_line_paths_agree(tmp_path):
    """Uniform faces are parsed in one numpy call; mixed sizes whose corner total matches
    (3 + 5 = 2 * 4 corners) must still go line by line."""
    base = "".join(f"v {i} {i * i % 7} {i % 3}\nvt {i / 10} {i / 20}\n" for i in range(1, 9))
    uniform = tmp_path / "u.obj"
    uniform.write_text(base + "f 1/1 2/2 3/3 4/4\nf 5/5 6/6 7/7 8/8\n")
    mixed = tmp_path / "m.obj"
    mixed.write_text(base + "f 1/1 2/2 3/3\nf 4/4 5/5 6/6 7/7 8/8\n")
    a, b = heightnorm.load_mesh(uniform), heightnorm.load_mesh(mixed)
    assert a.triangle_count == 4 and b.triangle_count == 4
    assert b.positions[b.triangles[0]].tolist() == [[1, 1, 1], [2, 4, 2], [3, 2, 0]]
    assert b.positions[b.triangles[1:]].reshape(-1, 3)[:, 0].tolist() == [4, 5, 6, 4, 6, 7,
                                                                          4, 7, 8]
    double = tmp_path / "d.obj"
    double.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//1\n")
    assert heightnorm.load_mesh(double).normals.tolist() == [[0, 0, 1]] * 3


OBJ_VARIANTS = {
    "plain": "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3\nf 1 3 4\n",
    "crlf, no final newline": "v 0 0 0\r\nv 1 0 0\r\nv 1 1 0\r\nf 1 2 3",
    "tabs and blank lines": "v\t0 0 0\n\nv 1\t0 0\nv 1 1 0\n\n\nf\t1 2\t3\n",
    "comments and groups": "# made by hand\nmtllib a.mtl\no thing\nv 0 0 0\nv 1 0 0\n"
                           "v 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\ng top\n"
                           "usemtl m\ns 1\nf 1/1 2/2 3/3\n# between\nf 1/1 3/3 4/4\n",
    "vertex colours, w, 3-number vt": "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 1 1 0 0 0 1\n"
                                      "vt 0 0 0\nvt 1 0 0\nvt 1 1 0\nf 1/1 2/2 3/3\n",
    "mixed triangles and quads": "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 2 0 0\n"
                                 "vn 0 0 1\nf 1//1 2//1 3//1 4//1\nf 2//1 5//1 3//1\n",
    "negative indices": "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvn 0 0 1\n"
                        "f -3/-3/-1 -2/-2/-1 -1/-1/-1\n",
    "interleaved keywords": "v 0 0 0\nvt 0 0\nv 1 0 0\nvt 1 0\nv 1 1 0\nvt 1 1\n"
                            "f 1/1 2/2 3/3\nv 0 1 0\nvt 0 1\nf 1/1 3/3 4/4\n",
    "comment after numbers": "v 0 0 0 # origin\nv 1 0 0\nv 1 1 0\nf 1 2 3 # one\n",
    "indented": "  v 0 0 0\n  v 1 0 0\n  v 1 1 0\n  f 1 2 3\n",
    "mixed corner forms": "v 0 0 0\nv 1 0 0\nv 1 1 0\nvt 0 0\nf 1/1 2 3\n",
    "scientific notation": "v 1e-3 -2.5E+2 .5\nv 1 0 0\nv 1 1 0\nf 1 2 3\n",
    "carriage returns only": "v 0 0 0\rv 1 0 0\rv 1 1 0\rf 1 2 3\r",
    "blank lines between faces": "v 0 0 0\r\nv 1 0 0\r\nv 1 1 0\r\nv 0 1 0\r\nv 2 0 0\r\n"
                                 "f 1 2 3\r\n\r\n\nf 1 3 4\n\n\n\nf 2 5 3 1\nf 1 2 3\n",
}


@pytest.mark.parametrize("name", sorted(OBJ_VARIANTS))
def test_obj_whole_buffer_reader_matches_the_line_reader(tmp_path, name):
    """The numpy whole-buffer OBJ reader either declines (None) or gives exactly what the
    line-by-line reader gives, on the forms OBJ files in the wild take."""
    from heightnorm.mesh import loading
    raw = OBJ_VARIANTS[name].encode()
    path = tmp_path / "m.obj"
    path.write_bytes(raw)
    careful = loading._obj_arrays_by_line(path, raw)
    fast = loading._obj_arrays_fast(raw)
    if fast is not None:
        for got, want in zip(fast[:3], careful[:3], strict=True):
            np.testing.assert_array_equal(got, want)
        np.testing.assert_array_equal(fast[3][0], careful[3][0])
        np.testing.assert_array_equal(fast[3][1], careful[3][1])
    mesh = heightnorm.load_mesh(path)
    assert mesh.triangle_count >= 1
    assert np.isfinite(mesh.positions).all()
    bom = tmp_path / "bom.obj"
    bom.write_bytes(b"\xef\xbb\xbf" + raw)
    np.testing.assert_array_equal(heightnorm.load_mesh(bom).positions, mesh.positions)


def test_obj_whole_buffer_reader_takes_the_common_forms():
    """The regular files (what exporters write) take the fast reader."""
    from heightnorm.mesh import loading
    for name in ("plain", "crlf, no final newline", "tabs and blank lines",
                 "comments and groups", "vertex colours, w, 3-number vt",
                 "mixed triangles and quads", "negative indices", "interleaved keywords",
                 "scientific notation", "blank lines between faces"):
        assert loading._obj_arrays_fast(OBJ_VARIANTS[name].encode()) is not None, name
