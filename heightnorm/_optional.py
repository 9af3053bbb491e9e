"""Optional dependencies, imported on use: a missing one fails with the extra that installs it.

Like trimesh and scikit-image, heightnorm imports everything optional here and only when a
feature needs it, so ``import heightnorm`` works without them; the error names the feature's
extra (``pip install "heightnorm[dask]"``). Declare each extra in pyproject.toml.
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["require"]


def require(module: str, *, extra: str) -> ModuleType:
    """Import ``module`` or raise ImportError saying ``pip install "heightnorm[EXTRA]"``.

    Examples
    --------
    >>> require("numpy", extra="core").__name__
    'numpy'
    """
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(f"{module} is needed for this and is not installed; install it with "
                          f"'pip install \"heightnorm[{extra}]\"' ({exc})") from exc
