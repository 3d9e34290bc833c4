"""Lat-long to cube on the generated sky: energy with a 1e4 sun.

The twin, on generated data, of the ``shared_assets`` test in test_projections.py.
"""

import numpy as np
from _paths import ROOT

from envtool.core import conventions as C
from envtool.core.cube import projections as P
from envtool.io.images import read_image


def test_energy_of_the_sample_sky_with_its_sun():
    image = read_image(ROOT / "samples" / "sky.hdr").pixels
    assert image.max() > 5e3  # the sun
    omega = C.latlong_pixel_solid_angles(*image.shape[:2])
    source = (image * omega[:, None, None]).sum(axis=(0, 1))
    for size in (64, 32):
        faces = P.latlong_to_cube(image, size)  # auto picks area here
        cube = (faces * C.face_texel_solid_angles(size)[None, :, :, None]).sum(axis=(0, 1, 2))
        np.testing.assert_allclose(cube, source, rtol=1e-3)
        assert faces.max() < image.max()  # averaging never overshoots
