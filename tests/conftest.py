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
