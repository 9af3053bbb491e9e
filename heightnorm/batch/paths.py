"""Path policy of file conversion: output names, input expansion, and what may be written."""

from __future__ import annotations

import glob
import os
from pathlib import Path

from ..formats.images import image_extension_ok

__all__ = ["check_output_path", "default_output_path", "expand_inputs"]


def default_output_path(input_path, *, out_dir=None, suffix: str = "_normal",
                        extension: str = ".png") -> Path:
    """``<out_dir or input folder>/<input stem><suffix><extension>``.

    Examples
    --------
    >>> from heightnorm.batch.paths import default_output_path
    >>> str(default_output_path("tex/rock.jpg"))
    'tex/rock_normal.png'
    >>> str(default_output_path("tex/rock.jpg", out_dir="normals", extension=".exr"))
    'normals/rock_normal.exr'
    """
    input_path = Path(input_path)
    folder = Path(out_dir) if out_dir is not None else input_path.parent
    return folder / f"{input_path.stem}{suffix}{extension}"


def expand_inputs(items, *, suffix: str = "_normal") -> tuple[list[Path], list[str]]:
    """Expand files, folders (their image files) and glob patterns into a list of files.

    Files named explicitly are kept as given (even if missing, so that their error names them).
    From folders and globs, only image files are taken, and files whose stem already ends with
    ``suffix`` (earlier outputs) are left out.

    Returns
    -------
    (files, problems)
        The files in order without duplicates, and one message per item that matched nothing.

    Examples
    --------
    >>> from heightnorm.batch.paths import expand_inputs
    >>> expand_inputs(["no/such/*.png"])
    ([], ['no/such/*.png: no files match'])
    """
    files: list[Path] = []
    problems: list[str] = []
    seen: set[str] = set()

    def add(path: Path) -> None:
        key = os.path.abspath(path)
        if key not in seen:
            seen.add(key)
            files.append(path)

    def wanted(path: Path) -> bool:
        return path.is_file() and image_extension_ok(path) and not path.stem.endswith(suffix)

    for item in map(str, items):
        if os.path.isdir(item):
            found = sorted(p for p in Path(item).iterdir() if wanted(p))
            if not found:
                problems.append(f"{item}: folder has no image files")
            for p in found:
                add(p)
        elif glob.has_magic(item) and not os.path.exists(item):
            found = sorted(Path(p) for p in glob.glob(item) if wanted(Path(p)))
            if not found:
                problems.append(f"{item}: no files match")
            for p in found:
                add(p)
        else:
            add(Path(item))
    return files, problems


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_output_path(input_path, output_path, *, overwrite: bool) -> None:
    """Refuse an output that is the input, or that exists while ``overwrite`` is False."""
    input_path, output_path = Path(input_path), Path(output_path)
    if _same_file(input_path, output_path) or input_path.resolve() == output_path.resolve():
        raise ValueError(f"{output_path}: output is the input file; refusing to overwrite it")
    if output_path.is_dir():
        raise IsADirectoryError(f"{output_path}: output is a folder")
    if output_path.exists() and not overwrite:
        raise FileExistsError(f"{output_path}: already exists (use --overwrite to replace it)")
    if not output_path.parent.resolve().is_dir():
        raise FileNotFoundError(f"{output_path}: output folder {output_path.parent} does not exist")
