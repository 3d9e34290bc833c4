"""EXR files checked with a second implementation: the OpenEXR library's own reader."""

import numpy as np
import pytest
from _paths import ASSETS as _ASSETS_ROOT

from envtool.io.images import read_image, write_image

OpenEXR = pytest.importorskip("OpenEXR")
ASSETS = _ASSETS_ROOT


def openexr_rgb(path) -> tuple[np.ndarray, dict]:
    f = OpenEXR.File(str(path))
    channels = f.channels()
    if "RGB" in channels:
        pixels = channels["RGB"].pixels
    else:
        pixels = np.stack([channels[c].pixels for c in "RGB"], -1)
    return pixels, f.header()


@pytest.mark.parametrize(
    "float_type, dtype, compression, expected",
    [
        ("half", np.float16, None, "ZIP_COMPRESSION"),  # the default of every command
        ("float", np.float32, "piz", "PIZ_COMPRESSION"),
        ("half", np.float16, "none", "NO_COMPRESSION"),
        ("float", np.float32, "zips", "ZIPS_COMPRESSION"),
    ],
)
def test_written_exr_as_openexr_reads_it(tmp_path, float_type, dtype, compression, expected):
    rng = np.random.default_rng(1)
    pixels = (rng.standard_normal((5, 7, 3)) * 100).astype(np.float32)  # negatives, > 1
    path = tmp_path / "x.exr"
    write_image(path, pixels, float_type=float_type, compression=compression)
    stored, header = openexr_rgb(path)
    assert stored.dtype == dtype and stored.shape == (5, 7, 3)
    assert header["compression"].name == expected
    np.testing.assert_array_equal(stored, pixels.astype(dtype))
    # reproducible files: nothing in the header that changes from run to run
    assert not any("date" in key.lower() or "time" in key.lower() for key in header)


@pytest.mark.shared_assets
@pytest.mark.parametrize("name", ["forest", "interior", "sunrise"])
def test_dwab_assets_decode_as_openexr_decodes_them(name):
    path = ASSETS / "equirect_hdr" / f"blender_studiolight_{name}.exr"
    if not path.exists():
        pytest.skip(f"asset missing: {path}")
    reference, header = openexr_rgb(path)
    assert "DWAB" in header["compression"].name
    ours = read_image(path).pixels[..., :3]
    np.testing.assert_array_equal(ours, reference.astype(np.float32))
    assert ours.min() < 0  # the lossy codec's small negatives come through
