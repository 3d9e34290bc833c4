"""Normal-map shading against displaced geometry on the generated height map.

The twin, on generated data, of the ``shared_assets`` test in test_scene.py.
"""

import numpy as np

from envtool.core import samples as S
from envtool.core.render import normals as rn


def test_exact_normal_map_scores_clearly_better_than_its_green_flip():
    h = S.height_field(128)
    gl = S.height_field_normals(128)
    flipped = gl * np.array([1.0, -1.0, 1.0])
    k = rn.fit_strength(h, gl).kx
    reference = rn.displaced_shading(h, rn.DEFAULT_LIGHTS, strength=k)
    right = rn.shading_error(reference, rn.normal_map_shading(gl, rn.DEFAULT_LIGHTS)).rmse
    wrong = rn.shading_error(reference, rn.normal_map_shading(flipped, rn.DEFAULT_LIGHTS)).rmse
    assert np.all(wrong > 1.3 * right)  # every light has a y component
    assert wrong.mean() > 1.6 * right.mean()
    assert rn.fit_strength(h, flipped).ky < 0 < rn.fit_strength(h, gl).ky
