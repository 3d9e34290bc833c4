"""Which kind an image is: names as evidence, then content, then shape."""

from __future__ import annotations

import numpy as np
import pytest
from _make import normal_map

from envtool.core.check.kinds import detect_image_kind, named_like_normal_map


@pytest.mark.parametrize(
    "name",
    [
        "Chip005_1K_NormalGL.jpg",  # ambientCG
        "Chip005_1K_NormalDX.jpg",
        "Metal08_nrm.jpg",  # cc0textures
        "T_Brick_N.png",  # Unreal
        "wood_nor_gl_1k.png",  # Poly Haven
        "rock_normal.png",
        "brick_Normal_2k.exr",
        "folder/normals.tif",
    ],
)
def test_normal_map_names(name):
    assert named_like_normal_map(name)


@pytest.mark.parametrize(
    "name",
    [
        "NormalTangentMirrorTest_BaseColor.png",  # "Normal" in the model's name only
        "blender_matcap_check_normal+y.exr",
        "sky_nx.png",
        "nz.png",
        "n.png",
        "rock_albedo.png",
        "abnormal_stone.png",
    ],
)
def test_other_names(name):
    assert not named_like_normal_map(name)


def test_detect_kind_by_name_content_and_shape():
    grey = np.full((16, 16, 3), 0.4, np.float32)
    assert detect_image_kind(grey, is_float=False)[0] is None
    assert detect_image_kind(grey, is_float=False, name="rock_n.png") == (
        "normal",
        "named like a normal map",
    )
    nm = normal_map().astype(np.float32)
    assert detect_image_kind(nm, is_float=False)[0] == "normal"
    assert detect_image_kind(nm, is_float=True)[0] is None  # float: not by content
    assert detect_image_kind(np.zeros((6, 8, 3), np.float32), is_float=True) == ("cube", "hcross")
    assert detect_image_kind(np.zeros((8, 16, 3), np.float32), is_float=True)[0] == "latlong"
