"""A glTF 2.0 binary (.glb) material sample: a textured quad with the maps of a set.

The file holds one mesh, a quad in the XY plane facing +Z (width:height the albedo's aspect,
height 1), with per-vertex normals (0, 0, 1), tangents (1, 0, 0, 1) and UVs (glTF's origin is
the image's top-left corner), and one PBR metallic-roughness material:

* ``baseColorTexture``: the albedo, sRGB (as glTF requires for base colour);
* ``normalTexture``: the normal map, linear data, OpenGL convention (+Y up, glTF's);
* ``occlusionTexture`` (optional): an ORM image, R = ambient occlusion, G = roughness 1,
  B = metallic 0, also the ``metallicRoughnessTexture`` (factors 1), as engines pack it.

Images are embedded as PNG in the binary chunk; the container is written with pygltflib.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = ["write_gltf"]


def _as_image(name: str, array, channels: tuple[int, ...]) -> np.ndarray:
    if not isinstance(array, np.ndarray):
        raise TypeError(f"{name} must be a numpy array, not {type(array).__name__}")
    if array.ndim == 2:
        array = array[:, :, None]
    if array.ndim != 3 or array.shape[2] not in channels or 0 in array.shape[:2]:
        raise ValueError(f"{name} must be an (H, W) or (H, W, C) image with C in {channels}, "
                         f"not shape {array.shape}")
    if array.dtype not in (np.uint8, np.uint16) and array.dtype.kind != "f":
        raise TypeError(f"{name} must be uint8, uint16 or float, not {array.dtype}")
    if array.dtype.kind == "f" and not np.isfinite(array).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return array


def _to_uint(array: np.ndarray, *, srgb_encode: bool = False) -> np.ndarray:
    """Integer images as they are; float [0, 1] to 8 bits (linear values sRGB-encoded first
    when ``srgb_encode``)."""
    if array.dtype.kind == "u":
        return array
    values = np.clip(array.astype(np.float64), 0.0, 1.0)
    if srgb_encode:
        values = np.where(values <= 0.0031308, 12.92 * values,
                          1.055 * values ** (1 / 2.4) - 0.055)
    return np.round(values * 255).astype(np.uint8)


def _png_bytes(array: np.ndarray, folder: str, name: str) -> bytes:
    from .images import write_image
    path = os.path.join(folder, name)
    write_image(path, array, png_compression=6)
    return Path(path).read_bytes()


def write_gltf(path, *, albedo, normal, occlusion=None, overwrite: bool = False) -> None:
    """Write a .glb with a quad and a PBR material made of the given maps.

    Parameters
    ----------
    path : str or os.PathLike
        Output ``.glb`` file, written atomically (temporary file, then rename).
    albedo : ndarray
        Base colour, (H, W) grey or (H, W, 3/4) RGB(A); uint8/uint16 are taken as sRGB-encoded
        (as image files are), float as linear [0, 1] (encoded to 8-bit sRGB).
    normal : ndarray
        Packed OpenGL normal map (H, W, 3), uint8/uint16, or float packed ``(n + 1) / 2``.
    occlusion : ndarray, optional
        Ambient occlusion (H, W), float [0, 1] or uint8/uint16; stored as the R channel of an
        ORM texture (G roughness 1, B metallic 0).
    overwrite : bool
        Replace an existing file; default False raises FileExistsError.

    Examples
    --------
    >>> import numpy as np, heightnorm, tempfile, os
    >>> out = os.path.join(tempfile.mkdtemp(), "sample.glb")
    >>> flat = np.zeros((4, 4, 3), np.uint8) + np.array([128, 128, 255], np.uint8)
    >>> heightnorm.write_gltf(out, albedo=np.full((4, 4, 3), 200, np.uint8), normal=flat)
    >>> open(out, "rb").read(4)
    b'glTF'
    """
    try:
        import pygltflib as g
    except ImportError:
        raise ImportError("write_gltf needs pygltflib: pip install pygltflib "
                          "(or heightnorm[gltf])") from None
    path = Path(path)
    if path.suffix.lower() != ".glb":
        raise ValueError(f"{path}: a glTF binary must end in .glb")
    if path.exists() and not overwrite:
        raise FileExistsError(f"{path}: already exists (use --overwrite to replace it)")
    albedo = _as_image("albedo", albedo, (1, 2, 3, 4))
    normal = _as_image("normal", normal, (3, 4))
    if albedo.shape[2] in (1, 2):  # grey (+ alpha) -> RGB(A)
        albedo = np.concatenate([albedo[..., :1]] * 3 + [albedo[..., 1:]], axis=2)
    albedo = _to_uint(albedo, srgb_encode=True)
    normal = _to_uint(normal[..., :3])
    orm = None
    if occlusion is not None:
        occlusion = _as_image("occlusion", occlusion, (1,))[..., 0]
        ao = _to_uint(occlusion)
        top = np.iinfo(ao.dtype).max
        orm = np.stack([ao, np.full_like(ao, top), np.zeros_like(ao)], axis=2)

    rows, cols = albedo.shape[:2]
    half_w, half_h = 0.5 * cols / rows, 0.5
    positions = np.array([[-half_w, -half_h, 0], [half_w, -half_h, 0], [half_w, half_h, 0],
                          [-half_w, half_h, 0]], np.float32)
    normals = np.tile(np.array([0, 0, 1], np.float32), (4, 1))
    tangents = np.tile(np.array([1, 0, 0, 1], np.float32), (4, 1))
    uvs = np.array([[0, 1], [1, 1], [1, 0], [0, 0]], np.float32)  # v = 0 at the image's top
    indices = np.array([0, 1, 2, 0, 2, 3], np.uint16)

    blob = bytearray()
    views = []

    def add_view(data: bytes, target=None) -> int:
        while len(blob) % 4:
            blob.append(0)
        views.append(g.BufferView(buffer=0, byteOffset=len(blob), byteLength=len(data),
                                  target=target))
        blob.extend(data)
        return len(views) - 1

    accessors = []

    def add_accessor(array: np.ndarray, kind: str, target, component, minmax=False) -> int:
        view = add_view(array.tobytes(), target)
        acc = g.Accessor(bufferView=view, componentType=component, count=len(array), type=kind)
        if minmax:
            acc.min = array.min(axis=0).tolist()
            acc.max = array.max(axis=0).tolist()
        accessors.append(acc)
        return len(accessors) - 1

    position = add_accessor(positions, g.VEC3, g.ARRAY_BUFFER, g.FLOAT, minmax=True)
    normal_acc = add_accessor(normals, g.VEC3, g.ARRAY_BUFFER, g.FLOAT)
    tangent_acc = add_accessor(tangents, g.VEC4, g.ARRAY_BUFFER, g.FLOAT)
    uv_acc = add_accessor(uvs, g.VEC2, g.ARRAY_BUFFER, g.FLOAT)
    index_acc = add_accessor(indices, g.SCALAR, g.ELEMENT_ARRAY_BUFFER, g.UNSIGNED_SHORT)

    images, textures = [], []
    with tempfile.TemporaryDirectory(prefix="heightnorm-gltf-") as folder:
        for name, array in (("albedo", albedo), ("normal", normal), ("orm", orm)):
            if array is None:
                continue
            view = add_view(_png_bytes(array, folder, f"{name}.png"))
            images.append(g.Image(bufferView=view, mimeType="image/png", name=name))
            textures.append(g.Texture(sampler=0, source=len(images) - 1, name=name))
    pbr = g.PbrMetallicRoughness(baseColorTexture=g.TextureInfo(index=0),
                                 metallicFactor=0.0 if orm is None else 1.0,
                                 roughnessFactor=1.0)
    material = g.Material(name="heightnorm", pbrMetallicRoughness=pbr,
                          normalTexture=g.NormalMaterialTexture(index=1, scale=1.0))
    if orm is not None:
        material.occlusionTexture = g.OcclusionTextureInfo(index=2, strength=1.0)
        pbr.metallicRoughnessTexture = g.TextureInfo(index=2)
    primitive = g.Primitive(attributes=g.Attributes(POSITION=position, NORMAL=normal_acc,
                                                    TANGENT=tangent_acc, TEXCOORD_0=uv_acc),
                            indices=index_acc, material=0)
    gltf = g.GLTF2(
        asset=g.Asset(version="2.0", generator="heightnorm"),
        scene=0, scenes=[g.Scene(nodes=[0])], nodes=[g.Node(mesh=0, name="heightnorm")],
        meshes=[g.Mesh(primitives=[primitive], name="quad")], materials=[material],
        textures=textures, images=images,
        samplers=[g.Sampler(magFilter=g.LINEAR, minFilter=g.LINEAR_MIPMAP_LINEAR,
                            wrapS=g.REPEAT, wrapT=g.REPEAT)],
        accessors=accessors, bufferViews=views, buffers=[g.Buffer(byteLength=len(blob))])
    gltf.set_binary_blob(bytes(blob))
    temporary = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        gltf.save_binary(str(temporary))
        if path.exists() and not overwrite:
            raise FileExistsError(f"{path}: already exists (use --overwrite to replace it)")
        os.replace(temporary, path)
    finally:
        if temporary.exists():
            temporary.unlink()
