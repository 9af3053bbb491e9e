"""Numbers the host and the kernels must agree on, owned here and passed as ``-D`` defines.

:meth:`heightnorm.cl.runtime.Runtime.program` builds every program with
:func:`program_defines` of its name, so a kernel never writes one of these numbers itself: it
only guards it with ``#ifndef NAME`` / ``#error``, and where its code is written for one value
(a ``float8`` holds eight lanes) it says so with ``#if NAME != value`` / ``#error``. The test
``tests/test_kernel_constants.py`` fails when a kernel defines one of these names itself, or
cannot be built with them.
"""

from __future__ import annotations

__all__ = ["BVH_BIN_CLASSES", "BVH_LEAF_ALWAYS", "BVH_MAX_LEAF", "BVH_NODE_ROWS",
           "BVH_SAH_BINS",
           "BVH_TRAVERSAL_COST", "COLOUR_GROUP", "EDGES", "FILTERS", "FILTER_LANES",
           "FOLDED_NORMS", "ITEM_ROWS", "MIP_LANES",
           "PREVIEW_LANES", "PROGRAM_CONSTANTS", "SCENE_LAYOUT", "VECTOR_GROUP",
           "program_constants", "program_defines", "scene_offsets"]

#: Edge name -> the kernels' EDGE_* value (kernels/common.h), for the normals and the blurs.
EDGES = {"wrap": 0, "clamp": 1, "mirror": 2}
#: Derivative filter name -> its radius in pixels (RADIUS_<filter> in the vector kernels).
FILTERS = {"central": 1, "sobel3": 1, "scharr3": 1, "prewitt3": 1, "sobel5": 2, "prewitt5": 2}

# -- kernels/maps/normals_vec.cl -----------------------------------------------------------------

#: Output rows per work-item of the 16-pixel kernels (their tap rows are shared down the rows).
ITEM_ROWS = 8
#: Work-group size (chunks of 16 columns, blocks of ITEM_ROWS rows) of the fused colour kernels,
#: which convert a tile of heights into local memory first (TILE_CHUNKS, TILE_BLOCKS).
COLOUR_GROUP = (16, 2)
#: Work-items per work-group along x for the 16-pixel kernels: fixed, so that PoCL compiles one
#: work-group function for every image size (host only: the kernels work with any size).
VECTOR_GROUP = 64
#: Filters whose normaliser is a power of two, which the vector kernels fold into kx, ky for
#: packed outputs (FOLD_<filter> = 1); the others are applied in the kernel.
FOLDED_NORMS = {"central": 0.5, "sobel3": 1 / 8, "scharr3": 1 / 32, "sobel5": 1 / 128}

# -- kernels/maps/filters.cl ---------------------------------------------------------------------

#: Pixels per work-item of the ``*_interior`` blur and dequantize kernels (one float8).
FILTER_LANES = 8

# -- kernels/texture/mips.cl --------------------------------------------------------------------

#: Output texels per work-item of ``mip_box_packed`` (one float8).
MIP_LANES = 8

# -- kernels/mesh/bvh_build.cl -------------------------------------------------------------------

#: Centroid bins per node in the hierarchy's SAH build (along the longest centroid axis).
BVH_SAH_BINS = 16
#: Smaller nodes get fewer bins: (at most this many triangles, bins).
BVH_BIN_CLASSES = ((32, 4), (256, 8))
#: Nodes of at most this many triangles become leaves when the SAH says so; at most
#: ``BVH_LEAF_ALWAYS`` triangles always do.
BVH_MAX_LEAF = 8
BVH_LEAF_ALWAYS = 4
#: Cost of visiting a node relative to one triangle test, in the SAH.
BVH_TRAVERSAL_COST = 1

# -- kernels/bvh.h (the traversal; mesh/bvh, bake/bake and preview/mesh include it) ---------------

#: float4 rows of a 4-wide node: minima x, y, z and maxima x, y, z of the four children's
#: boxes (one child per lane), then the children and their triangle counts (int bits).
BVH_NODE_ROWS = 8

# -- kernels/preview/preview.cl ------------------------------------------------------------------

#: Horizontally adjacent pixels per work-item of the preview kernels (one float8).
PREVIEW_LANES = 8
#: Layout of the preview's ``scene`` float array: name -> (offset, length).
SCENE_LAYOUT = {
    "SC_OBJECT": 9,      # 3x3 row-major: world direction -> object direction (inverse world)
    "SC_WORLD": 9,       # 3x3: object tangent -> world (the world matrix)
    "SC_NORMAL": 9,      # 3x3: object normal -> world (inverse-transpose of the world matrix)
    "SC_EYE_OBJ": 3,     # eye position in object space
    "SC_EYE_Z": 1,       # eye position in world space is (0, 0, eye_z)
    "SC_PIXEL": 1,       # tan(half field of view) / min(width, height)
    "SC_LIGHT": 3,       # unit direction toward the light, world = camera space
    "SC_AMBIENT": 1,
    "SC_SPECULAR": 1,
    "SC_SHININESS": 1,
    "SC_BACKGROUND": 3,  # sRGB 8-bit background colour (integral values)
}


def scene_offsets() -> dict[str, int]:
    """``SCENE_LAYOUT``'s offsets, and ``SC_COUNT`` (the array's length).

    Examples
    --------
    >>> offsets = scene_offsets()
    >>> offsets["SC_WORLD"], offsets["SC_COUNT"]
    (9, 41)
    """
    offsets, at = {}, 0
    for name, length in SCENE_LAYOUT.items():
        offsets[name] = at
        at += length
    offsets["SC_COUNT"] = at
    return offsets


def _common() -> dict[str, int]:
    return {f"EDGE_{name.upper()}": code for name, code in EDGES.items()}


#: Program (path under kernels/ without .cl) -> its constants, besides common.h's edge codes.
PROGRAM_CONSTANTS: dict[str, dict[str, int]] = {
    "maps/normals_vec": {
        "ITEM_ROWS": ITEM_ROWS, "TILE_CHUNKS": COLOUR_GROUP[0], "TILE_BLOCKS": COLOUR_GROUP[1],
        **{f"RADIUS_{name}": radius for name, radius in FILTERS.items()},
        **{f"FOLD_{name}": int(name in FOLDED_NORMS) for name in FILTERS},
    },
    "maps/filters": {"LANES": FILTER_LANES},
    "texture/mips": {"MIP_LANES": MIP_LANES},
    "preview/preview": {"PV_LANES": PREVIEW_LANES, **scene_offsets()},
    "preview/mesh": {**scene_offsets(), "BVH_NODE_ROWS": BVH_NODE_ROWS},
    "mesh/bvh": {"BVH_NODE_ROWS": BVH_NODE_ROWS},
    "bake/bake": {"BVH_NODE_ROWS": BVH_NODE_ROWS},
    "mesh/bvh_build": {
        "BVH_BINS": BVH_SAH_BINS, "BVH_SMALL": BVH_BIN_CLASSES[0][0],
        "BVH_SMALL_BINS": BVH_BIN_CLASSES[0][1], "BVH_MEDIUM": BVH_BIN_CLASSES[1][0],
        "BVH_MEDIUM_BINS": BVH_BIN_CLASSES[1][1], "BVH_MAX_LEAF": BVH_MAX_LEAF,
        "BVH_LEAF_ALWAYS": BVH_LEAF_ALWAYS, "BVH_TRAVERSAL_COST": BVH_TRAVERSAL_COST,
    },
}


def program_constants(program: str) -> dict[str, int]:
    """Every constant ``kernels/<program>.cl`` is built with (common.h's included).

    Examples
    --------
    >>> program_constants("maps/filters")["LANES"]
    8
    """
    return {**_common(), **PROGRAM_CONSTANTS.get(program, {})}


def program_defines(program: str) -> tuple[str, ...]:
    """The ``NAME=VALUE`` defines of :func:`program_constants`, for the build options.

    Examples
    --------
    >>> program_defines("maps/height")
    ('EDGE_WRAP=0', 'EDGE_CLAMP=1', 'EDGE_MIRROR=2')
    """
    return tuple(f"{name}={value}" for name, value in program_constants(program).items())
