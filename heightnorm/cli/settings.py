"""Recorded settings for ``heightnorm normal``, and ``--like OLD_OUTPUT`` to reuse them.

:func:`normal_settings` lists the options that decide a normal map's pixels (never paths,
devices, job counts or times); :func:`heightnorm.formats.metadata.settings_metadata` turns them
into the file's metadata. :func:`apply_like` copies the settings recorded in an older output
into the parsed arguments, except those given explicitly on the command line.
"""

from __future__ import annotations

import argparse

from ..formats.metadata import read_settings, settings_metadata

__all__ = ["NORMAL_SETTINGS", "add_like_argument", "apply_like", "normal_metadata",
           "normal_settings"]

#: argparse destinations of ``heightnorm normal`` that are recorded (and restored by --like).
NORMAL_SETTINGS = ("bits", "alpha", "source", "srgb", "invert", "strength", "filter",
                   "edge", "convention", "invert_x", "invert_y", "blur", "detail", "flatten",
                   "dequantize")
_TUPLES = ("detail",)
_SENTINEL = object()


def normal_settings(args) -> dict:
    """The recorded settings of a parsed ``heightnorm normal`` command line."""
    return {name: getattr(args, name) for name in NORMAL_SETTINGS}


def normal_metadata(args) -> dict[str, str]:
    """The metadata attributes for an output of ``heightnorm normal``."""
    return settings_metadata("normal", normal_settings(args))


def add_like_argument(parser: argparse.ArgumentParser) -> None:
    """``--like OLD_OUTPUT``."""
    parser.add_argument("--like", metavar="OLD_OUTPUT",
                        help="reuse the settings recorded in a normal map heightnorm wrote "
                             "(see 'heightnorm check'); options given here take precedence")


def _subparser(parser: argparse.ArgumentParser, command: str) -> argparse.ArgumentParser:
    for action in parser._actions:  # argparse keeps subparsers here
        if isinstance(action, argparse._SubParsersAction) and command in action.choices:
            return action.choices[command]
    return parser


def _explicit(argv: list[str]) -> set[str]:
    """Destinations given on the command line ``argv`` (parsed again with sentinel defaults)."""
    from . import build_parser
    parser = build_parser()  # a fresh one: its defaults are changed below
    sub = _subparser(parser, "normal")
    saved = [(a, a.default) for a in sub._actions]
    try:
        for action, _ in saved:
            if action.dest not in ("help", "inputs"):
                action.default = _SENTINEL
        again = parser.parse_args(argv)
    finally:
        for action, default in saved:
            action.default = default
    return {name for name, value in vars(again).items() if value is not _SENTINEL}


def apply_like(args, argv: list[str] | None = None):
    """Fill ``args`` from the settings recorded in ``args.like`` where not given explicitly.

    Raises ValueError naming the file when it records no heightnorm ``normal`` settings.
    """
    path = getattr(args, "like", None)
    if not path:
        return args
    settings = read_settings(path)
    if not settings or settings.get("command") != "normal":
        raise ValueError(f"{path}: records no 'heightnorm normal' settings (--like needs a "
                         f"normal map heightnorm wrote as PNG, TIFF or EXR)")
    explicit = _explicit(argv) if argv is not None else set()
    for name in NORMAL_SETTINGS:
        if name in settings and name not in explicit:
            value = settings[name]
            if name in _TUPLES and value is not None:
                value = tuple(value)
            setattr(args, name, value)
    return args
