"""Render the pictures of docs/ibl.md with envtool itself, from a generated sky.

    python docs/make_ibl_figures.py

The sky is generated here (a gradient, three spherical-Gaussian lobes and a
sun of 2e4 covering a few texels), prefiltered by ``envtool.ibl`` at 128^2 and
shown two ways: every level unrolled as a lat-long strip, and the
``envtool preview ibl`` sphere sheet. Writes docs/img/ibl_*.png.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from envtool.core import conventions as C
from envtool.core.cube.projections import cube_to_latlong
from envtool.core.render.scene import tone_map
from envtool.io import images, ktx2
from envtool.io.sheets import SheetCanvas
from envtool.pipelines.ibl import ibl
from envtool.pipelines.preview_ibl import preview_ibl

ROOT = Path(__file__).resolve().parents[1]
IMG = ROOT / "docs" / "img"
LOBES = [((0.3, 0.8, 0.5), 8.0, (4, 3, 2)), ((-0.7, 0.1, -0.7), 20.0, (0.5, 1, 2)),
         ((0.6, -0.3, 0.7), 12.0, (2, 0.6, 0.3))]  # fmt: skip
SUN = np.array([0.5, 0.45, -0.74])


def generated_sky(height: int = 256) -> np.ndarray:
    d = C.latlong_directions(height, 2 * height)
    out = 0.3 + 0.2 * d[..., 1:2] + np.zeros(d.shape[:-1] + (3,))
    for axis, sharpness, colour in LOBES:
        axis = np.array(axis) / np.linalg.norm(axis)
        out = out + np.exp(sharpness * ((d @ axis)[..., None] - 1)) * np.array(colour)
    sun = SUN / np.linalg.norm(SUN)
    out[(d @ sun) > np.cos(0.02)] = (2e4, 1.8e4, 1.5e4)
    return out.astype(np.float32)


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        sky = tmp / "sky.exr"
        images.write_image(sky, generated_sky(), float_type="float")
        chain = tmp / "sky.ktx2"
        ibl(sky, chain, size=128, irradiance=tmp / "irr.ktx2", brdf_lut=tmp / "lut.ktx2")
        levels = ktx2.read_ktx2(chain)
        rough = [i / (len(levels) - 1) for i in range(len(levels))]
        panels = [tone_map(cube_to_latlong(lv[..., :3], 128), exposure_ev=-3.0) for lv in levels]
        labels = [
            f"level {i}, {lv.shape[1]} px, roughness {r:.2f}"
            for i, (lv, r) in enumerate(zip(levels, rough, strict=True))
        ]
        height, width = panels[0].shape[:2]
        canvas = SheetCanvas(
            len(panels), height, width, columns=2, title="envtool ibl: GGX prefiltered levels"
        )
        for index, (panel, label) in enumerate(zip(panels, labels, strict=True)):
            canvas.place(index, panel, label)
        canvas.write(IMG / "ibl_levels.png")
        preview_ibl(chain, IMG / "ibl_preview.png", irradiance=tmp / "irr.ktx2",
                    brdf_lut=tmp / "lut.ktx2", diameter=64)  # fmt: skip


if __name__ == "__main__":
    main()
