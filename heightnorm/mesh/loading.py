"""Loading the user's triangle meshes (OBJ, PLY, glTF/GLB, STL) for the baker and the preview.

OBJ files are read here (so that quads are split the way MikkTSpace splits them, along the
shorter UV diagonal, and each ``v/vt/vn`` corner keeps its own UV and normal); PLY, glTF/GLB and
STL go through trimesh (the optional ``mesh`` extra: ``pip install "heightnorm[mesh]"``).

Conventions are those of :mod:`heightnorm.mesh.primitives`: UV ``v`` runs *up* the image
(OBJ's and Blender's convention; trimesh converts glTF's top-left origin to it).
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import struct
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import HeightnormError
from ..validate import check_choice

__all__ = ["MESH_FORMATS", "MissingDependencyError", "TriangleMesh", "load_mesh", "split_quads",
           "vertex_normals"]

#: File suffixes :func:`load_mesh` reads.
MESH_FORMATS = (".obj", ".ply", ".gltf", ".glb", ".stl")

_TRIMESH_HINT = ("reading {suffix} files needs trimesh: pip install \"heightnorm[mesh]\" "
                 "(or pip install trimesh)")


class MissingDependencyError(HeightnormError, ImportError):
    """An optional package a format needs is not installed (the message says how to)."""


@dataclass(frozen=True, eq=False)
class TriangleMesh:
    """An indexed triangle mesh: what :func:`load_mesh` returns and the baker and preview take.

    Vertices are unique (position, normal, UV) combinations; triangles are counter-clockwise
    seen from the front. Arrays are read-only.
    """

    positions: np.ndarray  #: float32 (N, 3)
    normals: np.ndarray  #: float32 (N, 3), unit (computed, smooth, when the file has none)
    uvs: np.ndarray | None  #: float32 (N, 2), v up the image; None when the file has none
    triangles: np.ndarray  #: int32 (M, 3)
    tangents: np.ndarray | None = None  #: float32 (N, 4) from the file (glTF TANGENT), or None
    name: str = ""
    #: For quads split along 0-2 that MikkTSpace splits along 1-3: (the triangles MikkTSpace
    #: sees (M, 3), and per corner of ``triangles`` the corner of those whose tangent it takes
    #: (M, 3), flat indices), so that the tangents are those of MikkTSpace on the quads.
    tangent_triangles: tuple[np.ndarray, np.ndarray] | None = field(default=None, repr=False)
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        n = self.positions.shape[0]
        for name, cols in (("positions", 3), ("normals", 3), ("uvs", 2), ("tangents", 4)):
            value = getattr(self, name)
            if value is None:
                continue
            if value.ndim != 2 or value.shape != (n, cols):
                raise ValueError(f"{name} must have shape ({n}, {cols}), not {value.shape}")
            if not np.isfinite(value).all():
                raise ValueError(f"{self.name or 'mesh'}: {name} contains NaN or infinite values")
        tri = self.triangles
        if tri.ndim != 2 or tri.shape[1] != 3:
            raise ValueError(f"triangles must have shape (M, 3), not {tri.shape}")
        if tri.size and (tri.min() < 0 or tri.max() >= n):
            raise ValueError(f"{self.name or 'mesh'}: triangles must index vertices 0..{n - 1}")
        for name in ("positions", "normals", "uvs", "tangents", "triangles"):
            value = getattr(self, name)
            if value is not None:
                value.flags.writeable = False

    @classmethod
    def from_arrays(cls, positions, triangles, *, normals=None, uvs=None, tangents=None,
                    name: str = "") -> TriangleMesh:
        """A mesh from arrays (copied as float32/int32; smooth normals computed if None).

        Examples
        --------
        >>> import numpy as np
        >>> from heightnorm.mesh.loading import TriangleMesh
        >>> m = TriangleMesh.from_arrays([[0, 0, 0], [1, 0, 0], [0, 1, 0]], [[0, 1, 2]])
        >>> m.normals[0].tolist(), m.triangle_count
        ([0.0, 0.0, 1.0], 1)
        """
        positions = np.array(positions, dtype=np.float32).reshape(-1, 3)
        triangles = np.array(triangles, dtype=np.int64).reshape(-1, 3)
        if triangles.size and (triangles.min() < 0 or triangles.max() >= len(positions)):
            raise ValueError(f"triangles must index vertices 0..{len(positions) - 1}")
        if normals is None:
            normals = vertex_normals(positions, triangles)
        normals = np.array(normals, dtype=np.float32).reshape(-1, 3)
        uvs = None if uvs is None else np.array(uvs, dtype=np.float32).reshape(-1, 2)
        tangents = None if tangents is None else np.array(tangents, np.float32).reshape(-1, 4)
        return cls(positions, normals, uvs, triangles.astype(np.int32), tangents, name)

    @property
    def triangle_count(self) -> int:
        return int(self.triangles.shape[0])

    @property
    def bounds(self) -> np.ndarray:
        """float64 (2, 3): the minimum and maximum corner of the bounding box."""
        if not len(self.positions):
            return np.zeros((2, 3))
        return np.stack([self.positions.min(0), self.positions.max(0)]).astype(np.float64)

    @property
    def bounding_sphere(self) -> tuple[np.ndarray, float]:
        """(centre, radius): the box's centre and the largest distance of a vertex from it."""
        lo, hi = self.bounds
        centre = (lo + hi) / 2
        if not len(self.positions):
            return centre, 0.0
        radius = float(np.sqrt(((self.positions - centre) ** 2).sum(1).max()))
        return centre, radius

    def corner_tangents(self) -> np.ndarray:
        """float32 (M, 3, 4) per-corner tangents: the file's, else MikkTSpace's (cached)."""
        cached = self._cache.get("tangents")
        if cached is None:
            if self.tangents is not None:
                cached = self.tangents[self.triangles]
            else:
                if self.uvs is None:
                    raise ValueError(f"{self.name or 'mesh'}: has no UVs, so no tangents")
                from .mikktspace import mikktspace_tangents
                if self.tangent_triangles is None:
                    cached = mikktspace_tangents(self.positions, self.normals, self.uvs,
                                                 self.triangles)
                else:
                    quad_split, corner = self.tangent_triangles
                    cached = mikktspace_tangents(self.positions, self.normals, self.uvs,
                                                 quad_split).reshape(-1, 4)[corner]
            cached.flags.writeable = False
            self._cache["tangents"] = cached
        return cached


def vertex_normals(positions, triangles, *, weld: bool = True) -> np.ndarray:
    """Smooth float32 (N, 3) vertex normals: unit face normals weighted by the corner angle.

    Angle weights (as Blender's) make the result independent of how a flat polygon was cut
    into triangles. With ``weld`` the sums are shared by vertices at the same position (so UV
    seams and unindexed STL triangles shade smoothly). Vertices no triangle touches get
    (0, 0, 1).
    """
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    tri = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    corners = p[tri]  # (M, 3, 3)
    face = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    length = np.linalg.norm(face, axis=1, keepdims=True)
    face = np.where(length > 0, face / np.where(length > 0, length, 1.0), 0.0)
    e_next = corners[:, [1, 2, 0]] - corners
    e_prev = corners[:, [2, 0, 1]] - corners
    dot = (e_next * e_prev).sum(-1)
    cross = np.linalg.norm(np.cross(e_next, e_prev), axis=-1)
    angle = np.arctan2(cross, dot)  # (M, 3)
    if weld and len(p):
        _, key = np.unique(p, axis=0, return_inverse=True)
        key = key.reshape(-1)
    else:
        key = np.arange(len(p))
    sums = np.zeros((int(key.max()) + 1 if len(p) else 0, 3))
    for k in range(3):
        np.add.at(sums, key[tri[:, k]], face * angle[:, k:k + 1])
    n = sums[key]
    length = np.linalg.norm(n, axis=1, keepdims=True)
    n = np.where(length > 0, n / np.where(length > 0, length, 1.0), [0.0, 0.0, 1.0])
    return n.astype(np.float32)


def split_quads(quads, uvs=None, positions=None) -> np.ndarray:
    """Triangles (2Q, 3) from quads (Q, 4), split as MikkTSpace splits them.

    The diagonal 0-2 is used when its UV length is shorter than 1-3's, 1-3 when longer, and on a
    tie (or without UVs) the shorter position diagonal decides, 0-2 on a tie again
    (``mikktspace.c``, ``GenerateInitialVerticesIndexList``). Triangles of quad q are rows
    2q and 2q + 1.

    Examples
    --------
    >>> import numpy as np
    >>> from heightnorm.mesh.loading import split_quads
    >>> uv = np.array([[0, 0], [1, 0], [1.2, 1], [0, 1]], np.float32)  # 1-3 is shorter
    >>> split_quads([[0, 1, 2, 3]], uv).tolist()
    [[0, 1, 3], [1, 2, 3]]
    """
    q = np.asarray(quads, dtype=np.int64).reshape(-1, 4)
    diag02 = np.ones(len(q), dtype=bool)
    undecided = np.ones(len(q), dtype=bool)
    for coords in (uvs, positions):
        if coords is None:
            continue
        c = np.asarray(coords, dtype=np.float32)
        d02 = ((c[q[:, 2]] - c[q[:, 0]]) ** 2).sum(1, dtype=np.float32)
        d13 = ((c[q[:, 3]] - c[q[:, 1]]) ** 2).sum(1, dtype=np.float32)
        decide = undecided & (d02 != d13)
        diag02[decide] = (d02 < d13)[decide]
        undecided &= ~decide
    out = np.empty((len(q), 2, 3), dtype=np.int64)
    out[diag02, 0] = q[diag02][:, [0, 1, 2]]
    out[diag02, 1] = q[diag02][:, [0, 2, 3]]
    out[~diag02, 0] = q[~diag02][:, [0, 1, 3]]
    out[~diag02, 1] = q[~diag02][:, [1, 2, 3]]
    return out.reshape(-1, 3)


# -- OBJ ------------------------------------------------------------------------------------


def _obj_index(values: np.ndarray, count: int, what: str, path) -> np.ndarray:
    """1-based (negative: relative) OBJ indices to 0-based; 0 stays -1 (absent)."""
    out = np.where(values < 0, values + count, values - 1)
    absent = values == 0
    out[absent] = -1
    if np.any((out < 0) & ~absent) or np.any(out >= count):
        raise ValueError(f"{path}: a face refers to a missing {what} (only {count} given)")
    return out


def _uniform_faces(faces: list[str]):
    """(corners (F * k, 3) int64, sizes) when every face has the first face's k corners and
    corner format (v, v/vt, v//vn or v/vt/vn), parsed in one numpy call; else None."""
    first = faces[0].split()
    if not first:
        return None
    corner = first[0]
    slashes = corner.count("/")
    double = "//" in corner
    if slashes > 2 or (double and slashes != 2):
        return None
    sizes = np.fromiter((len(f.split()) for f in faces), np.int64, len(faces))
    if np.any(sizes != len(first)):
        return None
    text = " ".join(faces)
    if text.count("/") != slashes * len(first) * len(faces):
        return None
    if double:
        if text.count("//") != len(first) * len(faces):
            return None
        text = text.replace("//", " 0 ")
    text = text.replace("/", " ")
    try:
        values = np.array(text.split(), dtype=np.int64)
    except ValueError:
        return None
    fields = slashes + 1
    if values.size != len(faces) * len(first) * fields:
        return None
    raw = np.zeros((values.size // fields, 3), np.int64)
    raw[:, :fields] = values.reshape(-1, fields)
    return raw, sizes


def _faces_by_line(faces: list[str], path):
    corner_rows, sizes = [], []
    for face in faces:
        corners = face.split()
        sizes.append(len(corners))
        for c in corners:
            parts = c.split("/")
            try:
                corner_rows.append((int(parts[0]),
                                    int(parts[1]) if len(parts) > 1 and parts[1] else 0,
                                    int(parts[2]) if len(parts) > 2 and parts[2] else 0))
            except ValueError:
                raise ValueError(f"{path}: unreadable face corner {c!r}") from None
    return np.array(corner_rows, dtype=np.int64).reshape(-1, 3), np.array(sizes)


#: More runs of lines of one kind than this (interleaved v / f lines): the line-by-line reader.
_MAX_RUNS = 4096
#: OBJ keyword -> columns kept.
_OBJ_COLUMNS = {"v": 3, "vt": 2, "vn": 3}


def _table(text: bytes, cols: int) -> np.ndarray | None:
    """Rows of numbers (the same count on every row, '#' comments allowed) as float64
    (rows, cols), padded with zeros or cut; None if unreadable."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "empty input file"
            table = np.loadtxt(io.BytesIO(text), dtype=np.float64, ndmin=2)
    except ValueError:
        return None
    if table.shape[1] < min(cols, 2):
        return None
    if table.shape[1] < cols:
        table = np.pad(table, ((0, 0), (0, cols - table.shape[1])))
    return table[:, :cols]


def _integers(text: bytes) -> np.ndarray | None:
    """Every whitespace-separated integer of ``text``; None if any is not one."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            return np.fromstring(text, dtype=np.int64, sep=" ")
        except (ValueError, DeprecationWarning):
            return None


def _obj_arrays_fast(raw: bytes):
    """The v, vt, vn arrays and the face corners ((corners, 3), sizes) of an OBJ file, parsed
    by numpy over whole runs of lines (a 1M-triangle file in about a second). None where the
    file is not the regular kind this handles, which the line-by-line reader then reads:
    lines start with their keyword, each keyword's lines come in few runs, v / vt / vn lines
    have the same count of numbers each, every face corner has the same form (v, v/vt, v//vn
    or v/vt/vn) and face lines carry no comments."""
    data = np.frombuffer(raw, np.uint8)
    if data.size < 2:
        return None
    newline = np.flatnonzero(data == 10)
    starts = np.concatenate([[0], newline + 1])
    ends = np.concatenate([newline, [data.size]])
    keep = starts < ends
    starts, ends = starts[keep], ends[keep]
    padded = np.concatenate([data, np.zeros(3, np.uint8)])
    c0, c1 = padded[starts], padded[starts + 1]
    blank1, blank2 = padded[starts + 1] <= 32, padded[starts + 2] <= 32
    if np.any((c0 == 32) | (c0 == 9)):
        return None  # indented lines
    kinds = {  # keyword -> (its lines, keyword bytes)
        "v": ((c0 == ord("v")) & blank1, 1),
        "vt": ((c0 == ord("v")) & (c1 == ord("t")) & blank2, 2),
        "vn": ((c0 == ord("v")) & (c1 == ord("n")) & blank2, 2),
        "f": ((c0 == ord("f")) & blank1, 1),
    }
    line_kind = np.zeros(starts.size, np.int8)
    for code, (lines, _) in enumerate(kinds.values(), start=1):
        line_kind[lines] = code
    run_first = np.concatenate([[0], np.flatnonzero(np.diff(line_kind)) + 1])
    if run_first.size > _MAX_RUNS:
        return None
    run_last = np.concatenate([run_first[1:], [starts.size]]) - 1
    text = data.copy()
    for lines, width in kinds.values():
        for k in range(width):
            text[starts[lines] + k] = 32
    chunks, run_of = {}, {}
    for code, name in enumerate(kinds, start=1):
        runs = np.flatnonzero(line_kind[run_first] == code)
        run_of[name] = runs
        chunks[name] = b"\n".join(text[starts[run_first[r]]:ends[run_last[r]]].tobytes()
                                   for r in runs)
    arrays = {}
    for name, cols in _OBJ_COLUMNS.items():
        n_lines = int(kinds[name][0].sum())
        table = _table(chunks[name], cols) if n_lines else np.zeros((0, cols))
        if table is None or len(table) != n_lines:
            return None
        arrays[name] = table
    v, vt, vn = arrays["v"], arrays["vt"], arrays["vn"]
    faces = np.frombuffer(chunks["f"], np.uint8)
    n_faces = int(kinds["f"][0].sum())
    if n_faces == 0:
        return v, vt, vn, None
    if np.any(faces == ord("#")):
        return None
    # each face line's offset in the chunk: its run's offset there (runs joined by one byte)
    # plus its distance from the run's first line (blank lines between may lie in a run)
    runs = run_of["f"]
    run_start = starts[run_first[runs]]
    run_offset = np.concatenate([[0], np.cumsum(ends[run_last[runs]] - run_start + 1)[:-1]])
    face_line = np.flatnonzero(kinds["f"][0])
    run = np.searchsorted(run_first[runs], face_line, side="right") - 1
    line_at = run_offset[run] + starts[face_line] - run_start[run]
    blank = faces <= 32
    token = np.empty(faces.size, bool)
    token[0] = not blank[0]
    np.greater(blank[:-1], blank[1:], out=token[1:])
    bounds = np.concatenate([line_at, [faces.size]])
    sizes = np.diff(np.searchsorted(np.flatnonzero(token), bounds))
    first = int(np.argmax(token))
    rest = blank[first:]
    corner = chunks["f"][first:first + (int(np.argmax(rest)) if rest.any() else rest.size)]
    slashes = corner.count(b"/")
    double = b"//" in corner
    if slashes > 2 or (double and slashes != 2):
        return None
    slash_counts = np.diff(np.searchsorted(np.flatnonzero(faces == ord("/")), bounds))
    if np.any(slash_counts != slashes * sizes):
        return None
    face_text = chunks["f"]
    if double:
        if face_text.count(b"//") != int(sizes.sum()):
            return None
        face_text = face_text.replace(b"//", b" 0 ")
    values = _integers(face_text.replace(b"/", b" "))
    fields = slashes + 1
    if values is None or values.size != int(sizes.sum()) * fields:
        return None
    corners = np.zeros((values.size // fields, 3), np.int64)
    corners[:, :fields] = values.reshape(-1, fields)
    return v, vt, vn, (corners, sizes)


def _obj_arrays_by_line(path: Path, raw: bytes):
    text = raw.decode("utf-8", errors="replace")
    v_lines, vt_lines, vn_lines, faces = [], [], [], []
    for line in text.splitlines():
        line = line.lstrip()
        head = line[:3]
        if head == "v  " or head[:2] in ("v ", "v\t"):
            v_lines.append(line[2:])
        elif head in ("vt ", "vt\t"):
            vt_lines.append(line[3:])
        elif head in ("vn ", "vn\t"):
            vn_lines.append(line[3:])
        elif head[:2] in ("f ", "f\t"):
            faces.append(line[2:].split("#", 1)[0])

    def floats(lines, cols, what):
        if not lines:
            return np.zeros((0, cols), np.float64)
        rows = [row.split("#", 1)[0].split()[:cols] for row in lines]
        try:
            arr = np.array(rows, dtype=np.float64)
        except ValueError:
            raise ValueError(f"{path}: unreadable '{what}' line") from None
        if arr.ndim != 2 or arr.shape[1] < min(cols, 2):
            raise ValueError(f"{path}: '{what}' lines need {cols} numbers")
        if arr.shape[1] < cols:
            arr = np.pad(arr, ((0, 0), (0, cols - arr.shape[1])))
        return arr

    v = floats(v_lines, 3, "v")
    vt = floats(vt_lines, 2, "vt")
    vn = floats(vn_lines, 3, "vn")
    if not faces:
        return v, vt, vn, None
    # corners as (v, vt, vn) triples, 0 where absent
    fast = _uniform_faces(faces)
    return v, vt, vn, fast if fast is not None else _faces_by_line(faces, path)


#: A quad's triangles along its 0-2 diagonal (columns of the quad's corners).
_FIXED_QUAD = np.array([[0, 1, 2], [0, 2, 3]])
#: The corners (0-5: the two triangles' corners, row by row) of a quad's MikkTSpace triangles
#: that the corners of _FIXED_QUAD's triangles take their tangents from, when MikkTSpace splits
#: along 0-2 too, and when it splits along 1-3 (triangles 0 1 3 and 1 2 3).
_QUAD_02_CORNERS = np.array([[0, 1, 2], [3, 4, 5]])
_QUAD_13_CORNERS = np.array([[0, 1, 4], [0, 4, 2]])
#: How :func:`load_mesh` triangulates OBJ quads.
QUAD_SPLITS = ("fixed", "mikktspace")


def _read_obj(path: Path, quads: str = "fixed") -> TriangleMesh:
    data = path.read_bytes()
    if data.startswith(b"\xef\xbb\xbf"):  # a UTF-8 byte-order mark some editors write
        data = data[3:]
    parsed = _obj_arrays_fast(data)
    if parsed is None:
        parsed = _obj_arrays_by_line(path, data)
    v, vt, vn, corners = parsed
    if corners is None:
        raise ValueError(f"{path}: no faces")
    raw, sizes = corners
    if np.any(sizes < 3):
        raise ValueError(f"{path}: a face has fewer than 3 corners")
    iv = _obj_index(raw[:, 0], len(v), "vertex", path)
    ivt = _obj_index(raw[:, 1], len(vt), "texture coordinate", path)
    ivn = _obj_index(raw[:, 2], len(vn), "normal", path)
    has_uv = len(vt) > 0 and bool(np.all(ivt >= 0))
    has_n = len(vn) > 0 and bool(np.all(ivn >= 0))
    key = np.stack([iv, ivt if has_uv else np.zeros_like(iv), ivn if has_n else
                    np.zeros_like(iv)], axis=1)
    # one int64 per (v, vt, vn) triple (sorting rows of three is ~10x slower)
    span = np.array([max(len(v), 1), max(len(vt), 1), max(len(vn), 1)], dtype=object)
    if span[0] * span[1] * span[2] < 2**62:
        packed = (key[:, 0] * int(span[1]) + key[:, 1]) * int(span[2]) + key[:, 2]
        first_of, corner_vertex = np.unique(packed, return_index=True, return_inverse=True)[1:]
        unique = key[first_of]
    else:
        unique, corner_vertex = np.unique(key, axis=0, return_inverse=True)
    corner_vertex = corner_vertex.reshape(-1)
    positions = v[unique[:, 0]]
    uvs = vt[unique[:, 1]] if has_uv else None
    # faces -> triangles: quads along 0-2 (as Blender and most engines render and bake them;
    # quads="mikktspace": along MikkTSpace's diagonal), larger polygons as fans
    starts = np.concatenate([[0], np.cumsum(sizes)[:-1]])
    tris, tangent_tris, corner_map = [], [], []
    tri_sizes = sizes == 3
    if tri_sizes.any():
        s = starts[tri_sizes]
        tris.append(corner_vertex[s[:, None] + np.arange(3)])
        tangent_tris.append(tris[-1])
        corner_map.append(np.tile(np.arange(3), (len(s), 1)))
    quad = sizes == 4
    if quad.any():
        s = starts[quad]
        q = corner_vertex[s[:, None] + np.arange(4)]
        mikk = split_quads(q, uvs, positions)
        tangent_tris.append(mikk)
        if quads == "mikktspace":
            tris.append(mikk)
            corner_map.append(np.tile(np.arange(3), (len(mikk), 1)))
        else:
            tris.append(q[:, _FIXED_QUAD].reshape(-1, 3))
            along13 = ~np.all(mikk[0::2] == q[:, [0, 1, 2]], axis=1)
            corner_map.append(np.where(along13[:, None, None], _QUAD_13_CORNERS,
                                       _QUAD_02_CORNERS).reshape(-1, 3))
    big = np.nonzero(sizes > 4)[0]
    if len(big):
        fan = [(corner_vertex[starts[f]], corner_vertex[starts[f] + k],
                corner_vertex[starts[f] + k + 1]) for f in big for k in range(1, sizes[f] - 1)]
        tris.append(np.array(fan, dtype=np.int64))
        tangent_tris.append(tris[-1])
        corner_map.append(np.tile(np.arange(3), (len(fan), 1)))
    # keep the file's face order: stable sort by the face each triangle came from
    face_of = []
    if tri_sizes.any():
        face_of.append(np.nonzero(tri_sizes)[0])
    if quad.any():
        face_of.append(np.repeat(np.nonzero(quad)[0], 2))
    if len(big):
        face_of.append(np.repeat(big, sizes[big] - 2))
    order = np.argsort(np.concatenate(face_of), kind="stable")
    triangles = np.concatenate(tris)[order]
    tangent_triangles = None
    if quad.any() and quads != "mikktspace":
        # per triangle corner (before the sort): the corner of the tangent triangles whose
        # tangent it takes, as a flat index; quads' corner_map counts from their first row
        base = np.arange(len(triangles))
        first_quad_row = int(tri_sizes.sum())
        rows = np.arange(first_quad_row, first_quad_row + 2 * int(quad.sum()))
        base[rows] -= (rows - first_quad_row) % 2
        flat = 3 * base[:, None] + np.concatenate(corner_map)
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        flat = (3 * rank[flat // 3] + flat % 3)[order]  # into the sorted tangent triangles
        if not np.array_equal(flat, np.arange(flat.size).reshape(-1, 3)):
            tangent_triangles = (np.concatenate(tangent_tris)[order].astype(np.int32), flat)
    if has_n:
        normals = vn[unique[:, 2]]
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = np.where(length > 0, normals / np.where(length > 0, length, 1), [0, 0, 1.0])
    else:
        normals = None
    mesh = TriangleMesh.from_arrays(positions, triangles, normals=normals, uvs=uvs,
                                    name=str(path))
    if tangent_triangles is not None:
        mesh = dataclasses.replace(mesh, tangent_triangles=tangent_triangles)
    return mesh


# -- glTF tangents (trimesh reads the rest) -----------------------------------------------


_GLTF_COMPONENTS = {5126: np.float32, 5123: np.uint16, 5125: np.uint32, 5121: np.uint8}


def _gltf_tangents(path: Path, vertex_count: int) -> np.ndarray | None:
    """The TANGENT attribute of a glTF/GLB file holding one mesh primitive, else None."""
    try:
        data = path.read_bytes()
        if data[:4] == b"glTF":
            json_len = struct.unpack_from("<I", data, 12)[0]
            doc = json.loads(data[20:20 + json_len])
            rest = 20 + json_len
            binary = data[rest + 8:rest + 8 + struct.unpack_from("<I", data, rest)[0]]
            buffers = [binary]
        else:
            doc = json.loads(data)
            buffers = []
            for b in doc.get("buffers", []):
                uri = b.get("uri", "")
                if uri.startswith("data:"):
                    import base64
                    buffers.append(base64.b64decode(uri.split(",", 1)[1]))
                else:
                    buffers.append((path.parent / uri).read_bytes())
        prims = [p for m in doc.get("meshes", []) for p in m.get("primitives", [])]
        if len(prims) != 1 or "TANGENT" not in prims[0].get("attributes", {}):
            return None
        acc = doc["accessors"][prims[0]["attributes"]["TANGENT"]]
        view = doc["bufferViews"][acc["bufferView"]]
        if acc.get("componentType") != 5126 or acc.get("type") != "VEC4":
            return None
        start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
        stride = view.get("byteStride", 16)
        raw = np.frombuffer(buffers[view.get("buffer", 0)], np.uint8,
                            count=stride * (acc["count"] - 1) + 16, offset=start)
        rows = np.lib.stride_tricks.as_strided(raw, (acc["count"], 16), (stride, 1))
        tangents = rows.copy().view(np.float32).reshape(-1, 4)
        if len(tangents) != vertex_count:
            return None
        return tangents
    except (OSError, ValueError, KeyError, IndexError, struct.error):
        return None


def _read_trimesh(path: Path) -> TriangleMesh:
    suffix = path.suffix.lower()
    try:
        import trimesh
    except ImportError:
        raise MissingDependencyError(f"{path}: " + _TRIMESH_HINT.format(suffix=suffix)) from None
    try:
        loaded = trimesh.load(str(path), process=False, force=None)
    except Exception as exc:  # trimesh raises many kinds for a damaged file
        raise ValueError(f"{path}: cannot read the mesh ({type(exc).__name__}: {exc})") from None
    parts = []  # (trimesh.Trimesh, 4x4 transform)
    if isinstance(loaded, trimesh.Scene):
        for node in loaded.graph.nodes_geometry:
            transform, geometry_name = loaded.graph[node]
            geometry = loaded.geometry.get(geometry_name)
            if isinstance(geometry, trimesh.Trimesh) and len(geometry.faces):
                parts.append((geometry, np.asarray(transform, np.float64)))
    elif isinstance(loaded, trimesh.Trimesh) and len(loaded.faces):
        parts.append((loaded, np.eye(4)))
    if not parts:
        raise ValueError(f"{path}: no triangles in the file")
    single = len(parts) == 1
    chunks = {"positions": [], "normals": [], "uvs": [], "triangles": []}
    offset = 0
    for geometry, transform in parts:
        p = np.asarray(geometry.vertices, dtype=np.float64)
        chunks["positions"].append(p @ transform[:3, :3].T + transform[:3, 3])
        chunks["triangles"].append(np.asarray(geometry.faces, dtype=np.int64) + offset)
        offset += len(p)
        uv = getattr(geometry.visual, "uv", None) if geometry.visual is not None else None
        chunks["uvs"].append(None if uv is None or len(uv) != len(p) else
                             np.asarray(uv, np.float64))
        n = geometry._cache.cache.get("vertex_normals") if suffix != ".stl" else None
        if n is not None and len(n) == len(p):
            n = np.asarray(n, np.float64) @ np.linalg.inv(transform[:3, :3])  # inverse-transpose
        else:
            n = None
        chunks["normals"].append(n)
    positions = np.concatenate(chunks["positions"])
    triangles = np.concatenate(chunks["triangles"])
    uvs = (np.concatenate(chunks["uvs"]) if all(u is not None for u in chunks["uvs"])
           else None)
    normals = None
    if all(n is not None for n in chunks["normals"]):
        normals = np.concatenate(chunks["normals"])
        length = np.linalg.norm(normals, axis=1, keepdims=True)
        normals = np.where(length > 0, normals / np.where(length > 0, length, 1), [0, 0, 1.0])
    tangents = (_gltf_tangents(path, len(positions))
                if suffix in (".gltf", ".glb") and single else None)
    return TriangleMesh.from_arrays(positions, triangles, normals=normals, uvs=uvs,
                                    tangents=tangents, name=str(path))


def load_mesh(path, *, quads: str = "fixed") -> TriangleMesh:
    """Read a triangle mesh from an OBJ, PLY, glTF/GLB or STL file.

    Parameters
    ----------
    path : str or os.PathLike
        The file. OBJ is parsed here (faces of any size, n-gons as fans); the others need
        trimesh (``pip install "heightnorm[mesh]"``). A glTF scene's meshes are merged with
        their node transforms.
    quads : {"fixed", "mikktspace"}
        How OBJ quads become triangles. "fixed" (default): along the 0-2 diagonal, as Blender
        renders and bakes them (and its glTF export writes them), with the tangents MikkTSpace
        gives the quads (it splits them along the shorter UV diagonal for that), as Blender's;
        a map baked here then matches Blender's bake of the same OBJ. "mikktspace": the
        triangles MikkTSpace's split makes, for renderers that triangulate that way.

    Returns
    -------
    TriangleMesh
        Positions, unit normals (smooth ones computed when the file has none, as for STL),
        UVs or None, triangles, and the file's tangents (glTF ``TANGENT``) or None.

    Raises
    ------
    FileNotFoundError, ValueError, MissingDependencyError
        A missing file, an unknown suffix or unreadable contents (the message names the file),
        or trimesh missing for a format that needs it (an ImportError and a HeightnormError,
        so the command line reports it in one line).

    Examples
    --------
    >>> import tempfile, os, heightnorm
    >>> path = os.path.join(tempfile.mkdtemp(), "tri.obj")
    >>> _ = open(path, "w").write("v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nvt 0 0\\nvt 1 0\\nvt 0 1\\n"
    ...                           "f 1/1 2/2 3/3\\n")
    >>> mesh = heightnorm.load_mesh(path)
    >>> mesh.triangles.tolist(), mesh.uvs.shape
    ([[0, 1, 2]], (3, 2))
    """
    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a str or os.PathLike, not {type(path).__name__}")
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in MESH_FORMATS:
        raise ValueError(f"{path}: unknown mesh format {suffix!r}; accepted: "
                         f"{', '.join(MESH_FORMATS)}")
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such file")
    check_choice("quads", quads, QUAD_SPLITS)
    if suffix == ".obj":
        return _read_obj(path, quads)
    return _read_trimesh(path)
