"""The py360convert side of the whole-process figures in ``bench_convert.py``.

``python benchmarks/_py360_e2c.py SOURCE.exr OUT_DIR SIZE``: read the lat-long
with OpenImageIO (float), convert with ``py360convert.e2c`` (bilinear), write
the six faces as half-float ZIP EXRs named like envtool's (``px.exr`` ...,
mapped from py360convert's F R B L U D), as ``envtool convert`` does.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import py360convert

#: py360convert's list order is F R B L U D = +Z +X -Z -X +Y -Y; envtool's face f
#: is its list entry PY360_INDEX[f] (no flips: see bench_convert.py)
PY360_INDEX = (1, 3, 4, 5, 0, 2)
TOKENS = ("px", "nx", "py", "ny", "pz", "nz")


def main() -> None:
    source, out_dir, size = sys.argv[1], Path(sys.argv[2]), int(sys.argv[3])
    buf = oiio.ImageBuf(source)
    pixels = buf.get_pixels(oiio.FLOAT)
    if pixels is None or buf.has_error:
        raise SystemExit(f"{source}: {buf.geterror()}")
    faces = py360convert.e2c(
        np.ascontiguousarray(pixels[..., :3]), face_w=size, mode="bilinear", cube_format="list"
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    for token, index in zip(TOKENS, PY360_INDEX, strict=True):
        face = np.ascontiguousarray(faces[index])
        spec = oiio.ImageSpec(size, size, face.shape[2], oiio.HALF)
        spec.attribute("compression", "zip")
        out = oiio.ImageOutput.create(str(out_dir / f"{token}.exr"))
        out.open(str(out_dir / f"{token}.exr"), spec)
        out.write_image(face)
        out.close()


if __name__ == "__main__":
    main()
