"""Exceptions raised by heightnorm (besides ValueError, TypeError and OSError for bad input)."""

from __future__ import annotations

__all__ = ["HeightnormError", "OpenCLUnavailableError", "KernelBuildError"]


class HeightnormError(Exception):
    """Base class of heightnorm's own errors."""


class OpenCLUnavailableError(HeightnormError, RuntimeError):
    """No OpenCL platform or device could be found."""


class KernelBuildError(HeightnormError, RuntimeError):
    """An OpenCL program failed to build; ``build_log`` holds the compiler's log."""

    def __init__(self, message: str, *, build_log: str = ""):
        super().__init__(message)
        self.build_log = build_log
