"""What every subcommand shares: parent parsers for the common options, and the one-line error.

A subcommand lives in its own module ``heightnorm/cli/<name>.py`` with two functions,
``add_parser(subparsers)`` (it calls ``subparsers.add_parser(name, parents=[...], ...)``) and
``run(args) -> int`` (the exit code), and is listed in :data:`heightnorm.cli.COMMANDS`.
User errors are raised as ``ValueError``, ``OSError`` or :class:`heightnorm.HeightnormError`
with a message naming the file or argument; :func:`heightnorm.cli.main` prints them as one line.
"""

from __future__ import annotations

import argparse
import os
import sys

from ..errors import HeightnormError
from ..preview.settings import MAX_FRAMES, MAX_SIZE
from ..settings import MAX_SIGMA, MapSettings
from ..validate import (
    arg_type,
    check_int,
    check_sigma,
    check_vector3,
    check_weights,
    parse_byte_size,
    parse_colour,
    parse_int,
    parse_real,
    parse_reals,
    parse_size,
)

EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_SIGINT = 130
EXIT_SIGTERM = 143

#: The user's errors: printed as one line ``heightnorm: error: ...`` with exit code 1.
USER_ERRORS = (ValueError, TypeError, OSError, HeightnormError)


def error(message: str) -> None:
    """Print ``heightnorm: error: MESSAGE`` on stderr."""
    print(f"heightnorm: error: {message}", file=sys.stderr)


def device_parent() -> argparse.ArgumentParser:
    """``--device SPEC``."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--device", metavar="SPEC",
                   help="OpenCL device: gpu, cpu, P:D indices or part of a name from "
                        "'heightnorm devices' (default: $HEIGHTNORM_DEVICE, $PYOPENCL_CTX, the "
                        "first GPU, else the PoCL CPU device)")
    return p


def overwrite_parent() -> argparse.ArgumentParser:
    """``--overwrite``."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--overwrite", action="store_true",
                   help="replace existing output files (never an input)")
    return p


def directx_parent() -> argparse.ArgumentParser:
    """``--directx``: the normal-map convention, stored in ``args.convention``."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("--directx", dest="convention", action="store_const", const="directx",
                   default="opengl",
                   help="DirectX convention (Y-, green down: Unreal, 3ds Max, Substance); the "
                        "default is OpenGL (Y+, green up: Blender, Unity, glTF, Maya)")
    return p


def quiet_parent() -> argparse.ArgumentParser:
    """``-q/--quiet``."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("-q", "--quiet", action="store_true",
                   help="print nothing but errors (no paths, progress bar or summary)")
    return p


# -- argument types: parse the text, then the library's own checks (heightnorm.validate) ------

finite_float = arg_type(parse_real)


def integer_in(low: int, high: int | None = None):
    """An argparse type: an integer from ``low`` to ``high`` (no upper bound if None)."""
    def integer(text: str) -> int:
        return check_int(None, parse_int(text), low=low, high=high)
    return arg_type(integer)


positive_int = integer_in(1)
zlib_level = integer_in(0, 9)
frame_count = integer_in(1, MAX_FRAMES)
byte_size = arg_type(parse_byte_size)


@arg_type
def sigma_pixels(text: str) -> float:
    """A Gaussian sigma in pixels: a finite number 0..MAX_SIGMA (0 is off)."""
    return check_sigma(None, parse_real(text), maximum=MAX_SIGMA)


@arg_type
def band_weights(text: str) -> tuple[float, float, float, float]:
    """Four comma-separated finite weights, fine to large: 'W0,W1,W2,W3'."""
    return check_weights(None, parse_reals(text, 4, "W0,W1,W2,W3 (fine to large)"), count=4)


def map_settings(args) -> MapSettings:
    """The :class:`MapSettings` of parsed ``args`` (each option's ``dest`` is its field name)."""
    return MapSettings.from_options(**{name: getattr(args, name)
                                       for name in MapSettings.option_names()})


@arg_type
def light_direction(text: str) -> tuple[float, float, float]:
    """X,Y,Z toward the light (+x right, +y up, +z toward the viewer), not zero."""
    xyz = parse_reals(text, 3, "X,Y,Z (toward the light; +x right, +y up, +z toward the viewer)")
    return check_vector3(None, xyz, unit=False)


background_colour = arg_type(parse_colour)


@arg_type
def image_size(text: str) -> tuple[int, int]:
    """WIDTHxHEIGHT, or one number for a square."""
    return parse_size(text, maximum=MAX_SIZE)



def progress(total: int, quiet: bool):
    """A tqdm bar on stderr when it is a terminal and there is more than one item."""
    if quiet or total < 2 or not sys.stderr.isatty():
        return None
    from tqdm import tqdm
    return tqdm(total=total, unit="file", file=sys.stderr, dynamic_ncols=True)


def note(message: str, bar=None) -> None:
    """``heightnorm: MESSAGE`` on stderr, above the progress bar if there is one."""
    if bar is not None:
        bar.write(f"heightnorm: {message}", file=sys.stderr)
    else:
        print(f"heightnorm: {message}", file=sys.stderr)


def make_out_dir(path) -> None:
    """Create the ``--out-dir`` folder (and its parents) if missing; OSError naming it if not."""
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as exc:
        raise OSError(f"{path}: cannot create the output folder ({exc.strerror})") from None
