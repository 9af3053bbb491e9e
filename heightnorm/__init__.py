"""heightnorm: height maps and images to tangent-space normal maps, with OpenCL kernels.

Importing the package does no OpenCL work; the device is chosen and programs are built on first use.

Examples
--------
>>> import numpy as np, heightnorm
>>> height = np.random.default_rng(0).random((64, 64), dtype=np.float32)
>>> heightnorm.normal_map(height).shape
(64, 64, 3)
"""

from .bake import BAKE_MAPS, BakeResult, bake
from .cl.runtime import list_devices
from .errors import HeightnormError, KernelBuildError, OpenCLUnavailableError
from .formats.gltf import write_gltf
from .formats.images import read_image, write_image
from .maps.ao import ambient_occlusion, cavity
from .maps.blend import BLEND_METHODS, blend_normals
from .maps.convention import ConventionGuess, detect_convention
from .maps.convert import change_bits, flip_green, rebuild_z, renormalize
from .maps.curvature import concavity, convexity, curvature
from .maps.detail import DETAIL_SIGMAS, DetailSettings, blur_height, filter_height
from .maps.height import SOURCES, height_from_image
from .maps.integrate import normal_to_height
from .maps.normals import (
    CONVENTIONS,
    DEFAULT_STRENGTH,
    EDGES,
    FILTERS,
    height_to_normal,
    normal_map,
)
from .maps.pack import pack_normals, unpack_normals
from .mesh.loading import TriangleMesh, load_mesh
from .mesh.mikktspace import mikktspace_tangents
from .mesh.tangents import compute_tangents
from .preview.render import SHAPES, normal_map_with_preview, render_preview, render_preview_frames
from .texture.bc import decode_bc4, decode_bc5, encode_bc4, encode_bc5
from .texture.mips import normal_mips
from .texture.roughness import roughness_mips
from .texture.write import write_roughness_texture, write_texture

__version__ = "0.1.0"

__all__ = [
    "CONVENTIONS", "DEFAULT_STRENGTH", "DETAIL_SIGMAS", "EDGES", "FILTERS", "SHAPES", "SOURCES",
    "DetailSettings", "HeightnormError", "KernelBuildError", "OpenCLUnavailableError",
    "__version__", "blur_height", "compute_tangents", "filter_height", "height_from_image",
    "height_to_normal", "list_devices", "normal_map", "normal_map_with_preview", "pack_normals",
    "read_image", "render_preview", "render_preview_frames", "unpack_normals", "write_image",
    "BLEND_METHODS", "ConventionGuess", "blend_normals", "change_bits", "detect_convention",
    "flip_green", "normal_to_height", "rebuild_z", "renormalize",
    "ambient_occlusion", "cavity", "concavity", "convexity", "curvature",
    "write_gltf",
    "decode_bc4", "decode_bc5", "encode_bc4", "encode_bc5", "normal_mips", "roughness_mips",
    "write_roughness_texture", "write_texture",
    # meshes and baking
    "BAKE_MAPS", "BakeResult", "TriangleMesh", "bake", "load_mesh", "mikktspace_tangents",
]
