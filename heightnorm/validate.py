"""The one validation layer: every option check of the library and the CLI's argument types.

Each ``check_*`` function returns the value in its canonical type or raises ``TypeError`` (wrong
kind of value) or ``ValueError`` (right kind, outside the accepted values), with a message that
names the argument and says what it accepts. Called with ``name=None`` the message starts at
"must be ..." instead, which is what argparse wants after its own ``argument --x:`` prefix: the
CLI's ``type=`` functions (``parse_*`` below, wrapped by :func:`arg_type`) parse the text and then
call the same checks as the library, so both say the same thing about the same value.
"""

from __future__ import annotations

import argparse
import math
import numbers
from collections.abc import Callable, Sequence

import numpy as np

__all__ = ["arg_type", "check_bool", "check_choice", "check_finite", "check_int",
           "check_real", "check_rgb8", "check_sigma", "check_size", "check_vector3",
           "check_weights", "parse_byte_size", "parse_colour", "parse_int", "parse_real",
           "parse_reals", "parse_size"]


def _subject(name: str | None, text: str) -> str:
    return f"{name} {text}" if name else text


def _is_real(value) -> bool:
    return not isinstance(value, (bool, np.bool_)) and isinstance(value, (numbers.Real, np.number))


def _is_int(value) -> bool:
    return not isinstance(value, (bool, np.bool_)) and isinstance(value, (int, np.integer))


def check_choice(name: str | None, value, choices: Sequence[str]) -> str:
    """Return ``value`` if it is one of ``choices``, else raise a ValueError naming ``name``.

    Examples
    --------
    >>> check_choice("edge", "wrap", ("wrap", "clamp", "mirror"))
    'wrap'
    """
    choices = tuple(choices)
    if not isinstance(value, str) or value not in choices:
        raise ValueError(_subject(name, f"must be one of {', '.join(map(repr, choices))}, "
                                        f"not {value!r}"))
    return value


def check_bool(name: str | None, value) -> bool:
    """``value`` as a bool; only True, False (and numpy's bools) are accepted.

    Examples
    --------
    >>> check_bool("invert", False)
    False
    """
    if not isinstance(value, (bool, np.bool_)):
        raise TypeError(_subject(name, f"must be True or False, not {value!r}"))
    return bool(value)


def _interval(low: float, high: float, low_open: bool) -> str:
    return f"{'(' if low_open else '['}{low:g}, {high:g}]"


def check_real(name: str | None, value, *, low: float = -math.inf, high: float = math.inf,
               low_open: bool = False, what: str | None = None) -> float:
    """``value`` as a finite float in ``[low, high]`` (``(low, high]`` with ``low_open``).

    ``what`` replaces "a finite number in [low, high]" in the message.

    Examples
    --------
    >>> check_real("ambient", 0.5, low=0, high=1)
    0.5
    >>> check_real("ambient", 2, low=0, high=1)
    Traceback (most recent call last):
    ...
    ValueError: ambient must be a finite number in [0, 1], not 2.0
    """
    if not _is_real(value):
        raise TypeError(_subject(name, f"must be a real number, not {type(value).__name__}"))
    number = float(value)
    if not math.isfinite(number) or not low <= number <= high or (low_open and number == low):
        if what is None:
            what = ("a finite number" if (low, high) == (-math.inf, math.inf)
                    else f"a finite number in {_interval(low, high, low_open)}")
        raise ValueError(_subject(name, f"must be {what}, not {number!r}"))
    return number


def check_sigma(name: str | None, value, *, maximum: float, allow_none: bool = False):
    """A Gaussian sigma in pixels, ``0 <= sigma <= maximum`` (None too with ``allow_none``).

    Examples
    --------
    >>> check_sigma("blur", 2, maximum=1000)
    2.0
    """
    if value is None and allow_none:
        return None
    off = " (or None for off)" if allow_none and name else ""
    return check_real(name, value, low=0.0, high=maximum,
                      what=f"a sigma in pixels from 0 to {maximum:g}{off}")


def check_int(name: str | None, value, *, low: int | None = None,
              high: int | None = None) -> int:
    """``value`` as an int in ``[low, high]`` (either bound may be None: unbounded).

    Examples
    --------
    >>> check_int("jobs", 4, low=1)
    4
    """
    ok = _is_int(value)
    number = int(value) if ok else None
    if not ok or (low is not None and number < low) or (high is not None and number > high):
        if (low, high) == (1, None):
            wanted = "a positive integer"
        elif low is not None and high is not None:
            wanted = f"an integer in [{low}, {high}]"
        elif low is not None:
            wanted = f"an integer >= {low}"
        else:
            wanted = "an integer"
        raise ValueError(_subject(name, f"must be {wanted}, not {value!r}"))
    return number


def _short(x: float) -> str:
    """1e6 rather than 1e+06."""
    return f"{x:g}".replace("e+0", "e").replace("e+", "e")


def check_weights(name: str | None, value, *, count: int, bound: float = 1e6,
                  what: str = "weights") -> tuple[float, ...]:
    """A sequence of ``count`` finite reals with ``|w| <= bound``, as a tuple of floats.

    Examples
    --------
    >>> check_weights("detail", [1, 2, 3, 4], count=4)
    (1.0, 2.0, 3.0, 4.0)
    """
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__"):
        raise TypeError(_subject(name, f"must be a sequence of {count} {what} or None, "
                                       f"not {type(value).__name__}"))
    if len(value) != count:
        raise ValueError(_subject(name, f"must have {count} {what}, not {len(value)}: "
                                        f"{tuple(value)!r}"))
    label = f"{name} {what}" if name else what
    items = []
    for item in value:
        if not _is_real(item):
            raise TypeError(f"{label} must be real numbers, not {type(item).__name__}")
        items.append(float(item))
    if not all(math.isfinite(w) and abs(w) <= bound for w in items):
        raise ValueError(f"{label} must be finite numbers with |w| <= {_short(bound)}, "
                         f"not {tuple(items)!r}")
    return tuple(items)


def check_vector3(name: str | None, value, *, unit: bool = True) -> tuple[float, float, float]:
    """A non-zero finite 3-vector (x, y, z), normalised unless ``unit`` is False.

    Examples
    --------
    >>> check_vector3("light", (0, 0, 2))
    (0.0, 0.0, 1.0)
    """
    try:
        items = tuple(value)
    except TypeError:
        raise TypeError(_subject(name, f"must be a sequence of 3 numbers, not "
                                       f"{type(value).__name__}")) from None
    if len(items) != 3:
        raise ValueError(_subject(name, f"must have 3 components (x, y, z), not {len(items)}"))
    xyz = tuple(check_real(f"{name}[{i}]" if name else f"component {i}", c)
                for i, c in enumerate(items))
    length = math.sqrt(sum(c * c for c in xyz))
    if length == 0 or not math.isfinite(length):
        raise ValueError(_subject(name, f"must be a non-zero direction, not {value!r}"))
    return tuple(c / length for c in xyz) if unit else xyz


def check_size(name: str | None, value, *, maximum: int) -> tuple[int, int]:
    """A (width, height) pair of integers, each from 1 to ``maximum``.

    Examples
    --------
    >>> check_size("size", (640, 480), maximum=16384)
    (640, 480)
    """
    try:
        items = tuple(value)
    except TypeError:
        raise TypeError(_subject(name, f"must be a (width, height) pair, not "
                                       f"{type(value).__name__}")) from None
    if len(items) != 2 or not all(_is_int(v) for v in items):
        raise ValueError(_subject(name, f"must be a (width, height) pair of integers, "
                                        f"not {value!r}"))
    width, height = (int(v) for v in items)
    if not (1 <= width <= maximum and 1 <= height <= maximum):
        raise ValueError(_subject(name, f"must be (width, height) with each in "
                                        f"[1, {maximum}], not {value!r}"))
    return width, height


def check_rgb8(name: str | None, value) -> tuple[int, int, int]:
    """Three integers 0-255 (an sRGB 8-bit colour).

    Examples
    --------
    >>> check_rgb8("background", [38, 40, 44])
    (38, 40, 44)
    """
    try:
        items = tuple(value)
    except TypeError:
        items = ()
    if len(items) != 3 or not all(_is_int(v) and 0 <= v <= 255 for v in items):
        raise ValueError(_subject(name, f"must be 3 integers in [0, 255] (sRGB), not {value!r}"))
    return tuple(int(v) for v in items)


def check_finite(name: str, array: np.ndarray) -> np.ndarray:
    """Raise ``ValueError("NAME contains NaN or infinite values")`` for a float array that does.

    Examples
    --------
    >>> check_finite("height", np.zeros(3)).shape
    (3,)
    """
    if array.dtype.kind in "fc" and not np.isfinite(array).all():
        raise ValueError(f"{name} contains NaN or infinite values")
    return array


# -- command-line text ------------------------------------------------------------------------

def arg_type(parse: Callable[[str], object]) -> Callable[[str], object]:
    """An argparse ``type=`` from ``parse``: its ValueError/TypeError become argparse's error.

    Examples
    --------
    >>> arg_type(parse_real)("2.5")
    2.5
    """
    def convert(text: str):
        try:
            return parse(text)
        except (ValueError, TypeError) as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None
    convert.__name__ = getattr(parse, "__name__", "value")  # argparse names it in messages
    return convert


def parse_real(text: str) -> float:
    """A finite number from ``text``.

    Examples
    --------
    >>> parse_real(" -1.5 ")
    -1.5
    """
    try:
        value = float(text)
    except ValueError:
        raise ValueError(f"not a number: {text!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"must be a finite number, not {text!r}")
    return value


def parse_reals(text: str, count: int, form: str) -> tuple[float, ...]:
    """``count`` comma-separated numbers (``form`` such as "X,Y,Z" names them in messages).

    Examples
    --------
    >>> parse_reals("1,2,3", 3, "X,Y,Z")
    (1.0, 2.0, 3.0)
    """
    parts = [p.strip() for p in text.split(",")]
    if len(parts) != count:
        raise ValueError(f"must be {count} comma-separated numbers {form}, not {text!r}")
    values = []
    for part in parts:
        try:
            values.append(float(part))
        except ValueError:
            raise ValueError(f"not a number: {part!r} in {text!r}") from None
    return tuple(values)


def parse_int(text: str) -> int:
    """An integer from ``text``.

    Examples
    --------
    >>> parse_int("12")
    12
    """
    try:
        return int(text)
    except ValueError:
        raise ValueError(f"must be an integer, not {text!r}") from None


def parse_size(text: str, *, maximum: int) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` or one number for a square, each 1 to ``maximum``.

    Examples
    --------
    >>> parse_size("640x480", maximum=16384), parse_size("64", maximum=16384)
    ((640, 480), (64, 64))
    """
    try:
        values = tuple(int(part) for part in text.lower().split("x"))
    except ValueError:
        values = ()
    if len(values) == 1:
        values = values * 2
    if len(values) != 2 or not all(1 <= v <= maximum for v in values):
        raise ValueError(f"expected WIDTHxHEIGHT (or one number for a square), each 1 to "
                         f"{maximum}, not {text!r}")
    return check_size(None, values, maximum=maximum)


def parse_colour(text: str) -> tuple[int, int, int]:
    """``R,G,B`` (0-255 each) or ``#rrggbb``.

    Examples
    --------
    >>> parse_colour("#ff8000"), parse_colour("1,2,3")
    ((255, 128, 0), (1, 2, 3))
    """
    value = text.strip()
    try:
        if value.startswith("#") and len(value) == 7:
            rgb = tuple(int(value[i:i + 2], 16) for i in (1, 3, 5))
        else:
            rgb = tuple(int(part) for part in value.split(","))
    except ValueError:
        rgb = ()
    try:
        return check_rgb8(None, rgb)
    except ValueError:
        raise ValueError(f"expected a colour R,G,B of integers 0-255 (sRGB) or #rrggbb, "
                         f"not {text!r}") from None


_BYTE_UNITS = {"": 1, "B": 1, "K": 1 << 10, "M": 1 << 20, "G": 1 << 30, "T": 1 << 40}


def parse_byte_size(text: str) -> int:
    """'2G', '512M', '64k' or a plain number of bytes (binary units).

    Examples
    --------
    >>> parse_byte_size("512M"), parse_byte_size("4096")
    (536870912, 4096)
    """
    body = text.strip().upper().removesuffix("IB").removesuffix("B")
    unit = body[-1:] if body[-1:] in _BYTE_UNITS else ""
    try:
        value = float(body[:-1] if unit else body) * _BYTE_UNITS[unit]
    except ValueError:
        value = 0
    if not math.isfinite(value) or value < 1:
        raise ValueError(f"must be a size such as 512M or 2G, not {text!r}")
    return int(value)
