import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(__file__))

# Tests run on the PoCL CPU device unless HEIGHTNORM_DEVICE says otherwise.
os.environ.setdefault("HEIGHTNORM_DEVICE", "pocl")


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
