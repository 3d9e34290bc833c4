"""The error hierarchy is also the built-in one a Python caller catches."""

import numpy as np
import pytest

import envtool
from envtool.errors import (
    EnvtoolError,
    ImageIOError,
    InvalidInputError,
    MeshIOError,
    ParameterError,
)
from envtool.io.images import read_image


@pytest.mark.parametrize(
    ("cls", "builtin", "code"),
    [
        (ParameterError, ValueError, 2),
        (InvalidInputError, ValueError, 1),
        (ImageIOError, OSError, 1),
        (MeshIOError, OSError, 1),
    ],
)
def test_each_error_is_its_builtin_too(cls, builtin, code):
    err = cls("broken", path="x.exr")
    assert isinstance(err, EnvtoolError) and isinstance(err, builtin)
    assert str(err) == "x.exr: broken" and err.exit_code == code


def test_a_bad_parameter_is_caught_as_value_error():
    with pytest.raises(ValueError, match="size"):
        envtool.latlong_to_cube(np.ones((8, 16, 3), np.float32), -4)


def test_a_missing_file_is_caught_as_os_error(tmp_path):
    with pytest.raises(OSError, match="nothing.exr"):
        read_image(tmp_path / "nothing.exr")
