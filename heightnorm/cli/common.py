"""What every subcommand shares: parent parsers for the common options, and the one-line error.

A subcommand lives in its own module ``heightnorm/cli/<name>.py`` with two functions,
``add_parser(subparsers)`` (it calls ``subparsers.add_parser(name, parents=[...], ...)``) and
``run(args) -> int`` (the exit code), and is listed in :data:`heightnorm.cli.COMMANDS`.
User errors are raised as ``ValueError``, ``OSError`` or :class:`heightnorm.HeightnormError`
with a message naming the file or argument; :func:`heightnorm.cli.main` prints them as one line.
"""

from __future__ import annotations

import argparse
import sys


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


def quiet_parent() -> argparse.ArgumentParser:
    """``-q/--quiet``."""
    p = argparse.ArgumentParser(add_help=False)
    p.add_argument("-q", "--quiet", action="store_true",
                   help="print nothing but errors (no paths, progress bar or summary)")
    return p
