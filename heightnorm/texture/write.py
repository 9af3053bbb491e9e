"""Write normal maps (and roughness) as engine textures: DDS or KTX2, with full mip chains."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..formats.dds import dds_bytes
from ..formats.images import _move_into_place, _remove, _temporary_target
from ..formats.ktx2 import ktx2_bytes
from ..formats.texformats import TEXTURE_CONTAINERS, TEXTURE_FORMATS
from ..maps.pack import pack_normals
from ..validate import check_choice
from .bc import DEFAULT_BC_QUALITY, _encode, _enqueue_encode, _prepare, _source, _unit_scale
from .mips import (
    MIP_EDGES,
    MIP_FILTERS,
    _is_packed,
    box_chain_fits,
    box_chain_on_device,
    mips_below_packed,
    mips_of_unit,
    unit_normals_on_device,
)
from .roughness import ROUGHNESS_METHODS, roughness_mips

__all__ = ["NORMAL_TEXTURES", "ROUGHNESS_TEXTURES", "TEXTURE_EXTENSIONS", "texture_levels",
           "write_roughness_texture", "write_texture"]

#: Texture formats for normal maps: BC5 UNORM / SNORM (x, y; engines rebuild z), RG8 / RG16
#: (the same, uncompressed), RGBA8 (x, y, z, 255).
NORMAL_TEXTURES = ("bc5", "bc5s", "rg8", "rg16", "rgba8")
#: Texture formats for one-channel maps (roughness): BC4 UNORM, or R8 uncompressed.
ROUGHNESS_TEXTURES = ("bc4", "r8")
#: File extensions -> container.
TEXTURE_EXTENSIONS = TEXTURE_CONTAINERS


def _encode_level(level: np.ndarray, texture: str, quality: str, device) -> bytes:
    """One level's bytes: float unit normals (h, w, 3) or values (h, w) in [0, 1]. Normal
    levels come from :func:`texture_levels`, finite by construction (as_unit_normals checked
    its input, or it was packed)."""
    fmt = TEXTURE_FORMATS[texture]
    if texture in ("bc5", "bc5s"):
        array, scale, offset = _source(level, 2, "normals", fmt.signed, "unit",
                                       check_finite=False)
        return _encode(array, 2, fmt.signed, scale, offset, device, quality=quality)[0]
    if texture == "bc4":
        array, scale, offset = _source(level, 1, "values", False, "value")
        return _encode(array, 1, False, scale, offset, device, quality=quality)[0]
    if texture == "r8":
        return (np.clip(level, 0, 1) * 255 + 0.5).astype(np.uint8).tobytes()
    packed = pack_normals(level, bits=16 if texture == "rg16" else 8)
    if texture == "rgba8":
        alpha = np.full(packed.shape[:2] + (1,), 255, np.uint8)
        return np.ascontiguousarray(np.concatenate([packed, alpha], axis=2)).tobytes()
    return np.ascontiguousarray(packed[..., :2]).astype("<u2" if texture == "rg16"
                                                        else np.uint8).tobytes()


def _bc5_box_chain(top: np.ndarray, texture: str, quality: str, device) -> list[bytes]:
    """texture_levels of a BC5 box chain, every kernel enqueued before the first wait: the
    base level from a packed map's bytes (or from float unit normals), the levels below from
    the float levels of :func:`box_chain_on_device`, which stay on the device (at 512^2 the
    waits between ~20 launches cost as much as encoding; benchmarks/RESULTS.md, "Round 13")."""
    from ..cl.runtime import get_runtime
    rt = get_runtime(device)
    signed = TEXTURE_FORMATS[texture].signed
    array, scale, offset = _source(top, 2, "normals", signed, "unit", check_finite=False)
    array, scale, offset = _prepare(array, 2, signed, scale, offset)
    base_src = rt.input_buffer(array)
    encodes = [_enqueue_encode(rt, base_src, *array.shape, array.dtype, 2, signed, scale, offset,
                               quality)]
    # the chain reads the base level's buffer where that holds the map as it is
    levels, source = box_chain_on_device(top, rt, base_src if array is top else None)
    scale, offset = _unit_scale(signed)
    for level, buffer, event in levels:
        encodes.append(_enqueue_encode(rt, buffer, *level.shape, np.float32, 2, signed, scale,
                                       offset, quality, wait_for=[event]))
    result = []
    for out, dst, event in encodes:
        rt.read_into(out, dst, wait_for=[event])
        result.append(out.tobytes())
    del base_src, source
    return result


def texture_levels(normals, *, texture: str = "bc5", mipmaps: bool = True,
                   mip_filter: str = "box", edge: str = "wrap",
                   quality: str = DEFAULT_BC_QUALITY, device=None) -> list[bytes]:
    """The encoded levels of a normal map, base level first (see :func:`write_texture`)."""
    _check_level_options(texture, mipmaps, mip_filter, edge)
    bc5 = texture in ("bc5", "bc5s")
    if bc5 and _is_packed(normals) and mipmaps \
            and box_chain_fits(normals, filter=mip_filter, device=device):
        return _bc5_box_chain(normals, texture, quality, device)
    if bc5 and _is_packed(normals):
        # a packed map is compressed as it is (its x, y bytes, as every BC5 encoder takes
        # them); the levels below come from its unit normals, the first straight from it
        base = _encode_level(normals, texture, quality, device)
        below = mips_below_packed(normals, edge=edge, filter=mip_filter, device=device) \
            if mipmaps else []
        return [base] + [_encode_level(level, texture, quality, device) for level in below]
    return _levels_of_unit(unit_normals_on_device(normals, device), texture, mipmaps,
                           mip_filter, edge, quality, device)


def _check_level_options(texture: str, mipmaps, mip_filter: str, edge: str) -> None:
    check_choice("texture", texture, NORMAL_TEXTURES)
    if not isinstance(mipmaps, bool):
        raise TypeError(f"mipmaps must be True or False, not {mipmaps!r}")
    check_choice("mip_filter", mip_filter, MIP_FILTERS)
    check_choice("edge", edge, MIP_EDGES)


def _levels_of_unit(unit: np.ndarray, texture: str, mipmaps: bool, mip_filter: str, edge: str,
                    quality: str, device) -> list[bytes]:
    """texture_levels of float unit normals (as :func:`unit_normals_on_device` gives them)."""
    if texture in ("bc5", "bc5s") and mipmaps \
            and box_chain_fits(unit, filter=mip_filter, device=device):
        return _bc5_box_chain(unit, texture, quality, device)
    levels = mips_of_unit(unit, edge=edge, filter=mip_filter, device=device) if mipmaps \
        else [unit]
    return [_encode_level(level, texture, quality, device) for level in levels]


def _container(path: str, container: str | None) -> str:
    if container is not None:
        return check_choice("container", container, tuple(TEXTURE_EXTENSIONS.values()))
    ext = Path(path).suffix.lower()
    if ext not in TEXTURE_EXTENSIONS:
        raise ValueError(f"{path}: a texture is written as .dds or .ktx2, not "
                         f"{ext or 'a file without an extension'}")
    return TEXTURE_EXTENSIONS[ext]


def _write_file(path: str, levels: list[bytes], width: int, height: int, texture: str,
                container: str, legacy_dds: bool, zstd: bool, overwrite: bool) -> None:
    fmt = TEXTURE_FORMATS[texture]
    if container == "dds":
        if zstd:
            raise ValueError(f"{path}: zstd supercompression is a KTX2 feature, not DDS")
        data = dds_bytes(levels, width, height, fmt, legacy=legacy_dds)
    else:
        if legacy_dds:
            raise ValueError(f"{path}: legacy_dds applies to .dds files only")
        data = ktx2_bytes(levels, width, height, fmt,
                          supercompression="zstd" if zstd else None)
    tmp = _temporary_target(path, overwrite)
    try:
        with open(tmp, "wb") as f:
            f.write(data)
        _move_into_place(tmp, path, overwrite)
    except BaseException:
        _remove(tmp)
        raise


def write_texture(path, normals, *, texture: str = "bc5", mipmaps: bool = True,
                  mip_filter: str = "box", edge: str = "wrap", quality: str = DEFAULT_BC_QUALITY,
                  legacy_dds: bool = False, zstd: bool = False, container: str | None = None,
                  overwrite: bool = False, device=None) -> None:
    """Write a normal map as a GPU texture, DDS or KTX2 by the extension, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        Output ``.dds`` (DX10 header) or ``.ktx2`` file.
    normals : ndarray
        (H, W, 3) float unit normals (best: compressed without rounding to 8 bits), or a packed
        uint8 / uint16 (H, W, 2-4) map (two channels: z rebuilt).
    texture : {"bc5", "bc5s", "rg8", "rg16", "rgba8"}
        BC5 UNORM (default) or SNORM: x in red, y in green, 1 byte per texel; RG8 / RG16
        uncompressed x, y; RGBA8: x, y, z, 255.
    mipmaps : bool
        Write the full chain down to 1x1 (default), each level renormalised
        (:func:`heightnorm.normal_mips`); False: the base level only.
    mip_filter : {"box", "kaiser"}
        Filter of the mip chain.
    edge : {"wrap", "clamp"}
        Edge rule of the mip filter ("wrap" for tiling maps).
    quality : {"fast", "normal", "high"}
        BC5 encoder effort (see :func:`heightnorm.encode_bc5`).
    legacy_dds : bool
        DDS only: the old FourCC header (``ATI2``) instead of DX10.
    zstd : bool
        KTX2 only: Zstd supercompression of each level (needs ``zstandard``).
    container : {"dds", "ktx2"}, optional
        Override the extension's choice.
    overwrite : bool
        Replace an existing file.
    device : optional
        OpenCL device for the BC encoder.

    Examples
    --------
    >>> import numpy as np, heightnorm, tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "flat.dds")
    >>> heightnorm.write_texture(path, np.full((8, 8, 3), (128, 128, 255), np.uint8))
    >>> os.path.getsize(path)  # 148-byte header; levels 8x8 (4 blocks), 4x4, 2x2, 1x1
    260
    """
    path = os.fspath(path)
    kind = _container(path, container)
    check_choice("texture", texture, NORMAL_TEXTURES)
    height, width = normals.shape[:2] if isinstance(normals, np.ndarray) else (0, 0)
    levels = texture_levels(normals, texture=texture, mipmaps=mipmaps, mip_filter=mip_filter,
                            edge=edge, quality=quality, device=device)
    _write_file(path, levels, width, height, texture, kind, legacy_dds, zstd, overwrite)


def write_roughness_texture(path, normals, roughness, *, method: str = "vmf",
                            texture: str = "bc4", mipmaps: bool = True, mip_filter: str = "box",
                            edge: str = "wrap", quality: str = DEFAULT_BC_QUALITY,
                            legacy_dds: bool = False, zstd: bool = False,
                            container: str | None = None, overwrite: bool = False,
                            device=None) -> None:
    """Write the roughness of a normal map's mip chain (:func:`heightnorm.roughness_mips`) as
    a BC4 (default) or R8 texture, DDS or KTX2 by the extension. Level 0 is ``roughness``;
    smaller levels are widened by the normals' spread so distant bumps do not sparkle.

    Examples
    --------
    >>> import numpy as np, heightnorm, tempfile, os
    >>> path = os.path.join(tempfile.mkdtemp(), "rough.ktx2")
    >>> flat = np.zeros((4, 4, 3), np.float32); flat[..., 2] = 1
    >>> heightnorm.write_roughness_texture(path, flat, 0.5)
    >>> os.path.exists(path)
    True
    """
    path = os.fspath(path)
    kind = _container(path, container)
    check_choice("texture", texture, ROUGHNESS_TEXTURES)
    check_choice("method", method, ROUGHNESS_METHODS)
    levels = roughness_mips(normals, roughness, method=method, edge=edge, filter=mip_filter)
    if not mipmaps:
        levels = levels[:1]
    height, width = levels[0].shape
    data = [_encode_level(level, texture, quality, device) for level in levels]
    _write_file(path, data, width, height, texture, kind, legacy_dds, zstd, overwrite)


def roughness_output_path(output_path) -> Path:
    """Where ``--roughness`` goes by default: '<output stem>_roughness' beside the output.

    Examples
    --------
    >>> from heightnorm.texture.write import roughness_output_path
    >>> str(roughness_output_path("out/rock_n.dds"))
    'out/rock_n_roughness.dds'
    """
    output_path = Path(output_path)
    return output_path.with_name(f"{output_path.stem}_roughness{output_path.suffix}")


def _read_roughness(roughness, shape):
    """A number, or an image file's first channel in [0, 1] of the normal map's size."""
    if isinstance(roughness, (int, float)):
        return float(roughness)
    from ..formats.images import read_image
    image = read_image(roughness)
    values = image[..., 0].astype(np.float64)
    if image.dtype.kind == "u":
        values /= np.iinfo(image.dtype).max
    if values.shape != tuple(shape):
        raise ValueError(f"{roughness}: roughness image is {values.shape[1]}x{values.shape[0]}, "
                         f"the normal map {shape[1]}x{shape[0]}")
    return np.clip(values, 0.0, 1.0)


def write_texture_set(output_path, normals, *, overwrite: bool = False, device=None,
                      texture: str = "bc5", mipmaps: bool = True, mip_filter: str = "box",
                      mip_edge: str | None = None, edge: str = "wrap",
                      quality: str = DEFAULT_BC_QUALITY, legacy_dds: bool = False,
                      zstd: bool = False, roughness=None, roughness_method: str = "vmf",
                      roughness_out=None) -> list[Path]:
    """The CLI's texture writer: the normal texture and, with ``roughness``, its roughness
    texture (BC4). Every output is checked before anything is written. Returns the paths."""
    output_path = Path(output_path)
    mip_edge = mip_edge or ("wrap" if edge == "wrap" else "clamp")
    targets = [output_path]
    if roughness is not None:
        targets.append(Path(roughness_out) if roughness_out else
                       roughness_output_path(output_path))
        if targets[1].resolve() == output_path.resolve():
            raise ValueError(f"{targets[1]}: --roughness-out is the normal texture")
    containers = []
    for target in targets:
        containers.append(_container(str(target), None))
        if target.exists() and not overwrite:
            raise FileExistsError(f"{target}: already exists (use --overwrite to replace it)")
    kind = containers[0]
    _check_level_options(texture, mipmaps, mip_filter, mip_edge)
    # normalised once: the normal texture's levels and the roughness both start from it
    unit = unit_normals_on_device(normals, device)
    base_roughness = _read_roughness(roughness, unit.shape[:2]) if roughness is not None \
        else None
    levels = _levels_of_unit(unit, texture, mipmaps, mip_filter, mip_edge, quality, device)
    _write_file(str(output_path), levels, unit.shape[1], unit.shape[0], texture, kind,
                legacy_dds, zstd, overwrite)
    if roughness is not None:
        write_roughness_texture(targets[1], unit, base_roughness, method=roughness_method,
                                mipmaps=mipmaps, mip_filter=mip_filter, edge=mip_edge,
                                quality=quality, legacy_dds=legacy_dds, zstd=zstd,
                                overwrite=overwrite, device=device)
    return targets


def convert_file_to_texture(input_path, output_path, job, *, overwrite: bool = False,
                            **texture) -> str:
    """``convert_file`` for .dds / .ktx2 outputs: the whole image's float normals, then
    :func:`write_texture_set` (used by :func:`heightnorm.batch.files.convert_file`)."""
    from dataclasses import replace

    from ..formats.images import read_image
    name = os.fspath(input_path)
    float_job = replace(job, settings=job.settings.replace(bits=32, alpha="none"))
    packed = float_job.convert(read_image(input_path), name)
    normals = packed[..., :3] * np.float32(2.0) - np.float32(1.0)
    write_texture_set(output_path, normals, overwrite=overwrite, device=job.device,
                      edge=job.settings.normals.edge, **texture)
    return "whole"
