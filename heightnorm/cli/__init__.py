"""The ``heightnorm`` command line: a thin layer over the library.

Each subcommand is a module ``heightnorm/cli/<command>.py`` with ``add_parser(subparsers)`` and
``run(args) -> int``, listed in :data:`COMMANDS`; the options they share come from the parent
parsers and argument types in :mod:`heightnorm.cli.common`. User errors print one line
``heightnorm: error: ...`` naming the file or argument, with a non-zero exit code and no
traceback (``--debug`` shows it).
"""

from __future__ import annotations

import argparse
import importlib
import os
import signal
import sys
from typing import NoReturn

from .. import __version__
from .common import EXIT_FAILED, EXIT_SIGINT, EXIT_SIGTERM, EXIT_USAGE, USER_ERRORS, error

__all__ = ["COMMANDS", "build_parser", "entry_point", "main"]

#: Subcommands: command name -> module name under ``heightnorm.cli``, in the order ``--help``
#: lists them (see :mod:`heightnorm.cli.common` for the protocol).
COMMANDS: dict[str, str] = {
    "normal": "normal",
    "preview": "preview",
    "maps": "maps",
    "height": "height",
    "blend": "blend",
    "convert": "convert",
    "check": "check",
    "texture": "texture",
    "bake": "bake",
    "studio": "studio",
    "devices": "devices",
}


def _command_module(name: str):
    return importlib.import_module(f"{__name__}.{COMMANDS[name]}")


class Terminated(Exception):
    """Raised in the main thread on SIGTERM, so cleanup (temporary files) runs as on Ctrl-C."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="heightnorm",
        description="Turn height maps and images into tangent-space normal maps (OpenCL).",
        epilog="Run 'heightnorm COMMAND --help' for a command's options.")
    parser.add_argument("--version", action="version", version=f"heightnorm {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks for errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        _command_module(name).add_parser(sub)
    return parser


def _on_sigterm(signum, frame):
    raise Terminated()


class _NativeStderrSilenced:
    """Point file descriptor 2 at /dev/null while ``sys.stderr`` keeps the real stream.

    Native libraries (libpng, libtiff, the OpenCL driver) print their own complaints straight to
    fd 2; heightnorm reports each problem in one line of its own, which already carries the
    library's message. Only done when sys.stderr really is fd 2 (not under a capturing test).
    """

    def __enter__(self):
        self.saved = None
        try:
            if sys.stderr.fileno() != 2:
                return self
        except (AttributeError, OSError, ValueError):
            return self
        sys.stderr.flush()
        real = os.dup(2)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 2)
        os.close(devnull)
        self.saved = (real, sys.stderr)
        sys.stderr = open(real, "w", buffering=1, encoding=sys.stderr.encoding or "utf-8",
                          errors="backslashreplace", closefd=False)
        return self

    def __exit__(self, *exc):
        if self.saved is not None:
            real, original = self.saved
            sys.stderr.flush()
            sys.stderr = original
            os.dup2(real, 2)
            os.close(real)


_VECTOR_OPTIONS = ("--light", "--preview-light")


def _attach_negative_vectors(argv: list[str]) -> list[str]:
    """``--light -1,0,1`` as ``--light=-1,0,1``: argparse takes a value starting with '-' for an
    option unless it is a single number."""
    out = []
    k = 0
    while k < len(argv):
        token = argv[k]
        value = argv[k + 1] if k + 1 < len(argv) else ""
        if token in _VECTOR_OPTIONS and value[:1] == "-" and value[1:2] in "0123456789.":
            out.append(f"{token}={value}")
            k += 2
        else:
            out.append(token)
            k += 1
    return out


def entry_point() -> NoReturn:
    """The ``heightnorm`` command (and ``python -m heightnorm``): :func:`main`, then exit at once.

    Everything main() does is finished when it returns (outputs renamed into place, batch
    threads joined), so the process skips the interpreter's teardown (stopping OpenImageIO's
    and PoCL's threads, unloading every module), which took ~45 ms of a 0.37 s run on a 2048^2
    PNG (benchmarks/RESULTS.md, "Process exit"). Only stdout and stderr are flushed first.
    """
    code = main()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing more can be said
            pass
    os._exit(code)


def main(argv=None) -> int:
    """Run the CLI with ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    parser = build_parser()
    argv = _attach_negative_vectors(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.command_line = argv  # for --like (heightnorm.cli.settings.apply_like)
    if args.command is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    if args.debug:
        previous = os.environ.get("HEIGHTNORM_DEBUG")
        os.environ["HEIGHTNORM_DEBUG"] = "1"  # build logs too (heightnorm.cl.runtime)
        try:
            return _run(args, parser)
        finally:  # main() may be called again in the same process (tests, the studio)
            if previous is None:
                del os.environ["HEIGHTNORM_DEBUG"]
            else:
                os.environ["HEIGHTNORM_DEBUG"] = previous
    with _NativeStderrSilenced():
        return _run(args, parser)


def _run(args, parser) -> int:
    previous = None
    try:
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread
        pass
    try:
        return _command_module(args.command).run(args)
    except KeyboardInterrupt:
        error("interrupted")
        return EXIT_SIGINT
    except Terminated:
        error("terminated")
        return EXIT_SIGTERM
    except USER_ERRORS as exc:
        if args.debug:
            raise
        error(str(exc))
        return EXIT_FAILED
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


if __name__ == "__main__":
    sys.exit(main())
