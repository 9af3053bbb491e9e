"""Optional dependencies fail on use, with the extra that installs them."""

import pytest

from heightnorm._optional import require


def test_missing_module_names_the_extra():
    with pytest.raises(ImportError, match=r'pip install "heightnorm\[dask\]"'):
        require("heightnorm_no_such_module", extra="dask")


def test_present_module_is_returned():
    assert require("json", extra="none").dumps([1]) == "[1]"
