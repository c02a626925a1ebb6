"""Argument checks name the argument."""

import numpy as np
import pytest

from resilient.method import validation as v


def test_messages_name_the_argument():
    with pytest.raises(ValueError, match="y: expected shape"):
        v.as_float_array("y", np.zeros((2, 3)), trailing=(None, 2))
    with pytest.raises(TypeError, match="k"):
        v.check_int("k", 1.5)
    with pytest.raises(ValueError, match="mu"):
        v.check_probability("mu", 2.0)
    with pytest.raises(ValueError, match="nan"):
        v.as_float_array("x", [1.0, np.nan])
