import os
import shutil
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))

# Tests run on the PoCL CPU device unless HEIGHTNORM_DEVICE says otherwise.
os.environ.setdefault("HEIGHTNORM_DEVICE", "pocl")
# No program-binary cache (test_runtime.py tests it on its own): fetching a binary from PoCL
# compiles every kernel of the program, which would double a first run's build times.
os.environ.setdefault("HEIGHTNORM_CACHE_DIR", "off")


def bpy_python():
    """A Python with the bpy wheel (Blender as a module, a test extra, never a dependency):
    $HEIGHTNORM_BPY_PYTHON or /work/bpyvenv/bin/python; None where neither exists."""
    candidate = os.environ.get("HEIGHTNORM_BPY_PYTHON", "/work/bpyvenv/bin/python")
    return candidate if os.path.isfile(candidate) else None


#: Skips tests that run Blender's own code through the bpy wheel where it is not installed.
needs_bpy = pytest.mark.skipif(bpy_python() is None, reason="no Python with the bpy wheel "
                                                            "(set HEIGHTNORM_BPY_PYTHON)")


# Hypothesis: random examples on a developer's machine (new cases each run), the same examples
# on every CI run (a red build is reproducible and not an accident of the draw). CI services set
# CI (a non-empty value other than 0/false/no); .ci/run sets it too. HYPOTHESIS_PROFILE chooses
# explicitly. Both profiles are spelled out because hypothesis picks its own "ci" default when
# the CI variable merely exists, and a profile inherits the default it was registered under.
try:
    from hypothesis import settings as _hypothesis_settings
except ImportError:  # the property tests need it; the rest of the suite does not
    _hypothesis_settings = None
if _hypothesis_settings is not None:
    _hypothesis_settings.register_profile("ci", derandomize=True, print_blob=True)
    _hypothesis_settings.register_profile("dev", derandomize=False)
    _ci = os.environ.get("CI", "").strip().lower() not in ("", "0", "false", "no")
    _hypothesis_settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE")
                                      or ("ci" if _ci else "dev"))


@pytest.fixture
def rng():
    return np.random.default_rng(12345)


#: The bundled sample texture (8-bit grey gravel).
SAMPLE = os.path.join(os.path.dirname(__file__), "..", "examples", "gravel.png")


@pytest.fixture
def sample(tmp_path):
    """A copy of the sample texture in the test's own folder."""
    path = tmp_path / "gravel.png"
    shutil.copy(SAMPLE, path)
    return path


# Scripts that run inside Blender (they import bpy), not modules for pytest (or its doctests).
collect_ignore_glob = ["blender/*", "data/*.py"]
