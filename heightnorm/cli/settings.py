"""Recorded settings for ``heightnorm normal``, and ``--like OLD_OUTPUT`` to reuse them.

:func:`heightnorm.batch.files.convert_file` records the settings that decide a normal map's
pixels (never paths, devices, job counts or times) in the file's metadata; :func:`apply_like`
copies the settings recorded in an older output into the parsed arguments, except those given
explicitly on the command line.
"""

from __future__ import annotations

import argparse

from ..formats.metadata import read_settings
from ..settings import MapSettings

__all__ = ["NORMAL_SETTINGS", "add_like_argument", "apply_like"]

#: argparse destinations of ``heightnorm normal`` that are recorded (and restored by --like):
#: the fields of the settings object, which is what heightnorm.batch.files.convert_file records.
NORMAL_SETTINGS = tuple(MapSettings().options())
_TUPLES = ("detail",)
_SENTINEL = object()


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
