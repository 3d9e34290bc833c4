"""Image and cube I/O on generated files: the sample sky as HDR, EXR (DWAB), JPEG, PNG.

Each test here checks on data envtool generates a behaviour that the tests marked
``shared_assets`` in test_images.py, test_exr_reference.py and test_cubes.py check
on third-party files.
"""

import hashlib
import subprocess
import sys

import numpy as np
import pytest
from _paths import ROOT

from envtool.core import conventions as C
from envtool.core import samples as S
from envtool.io.cubes import read_cube
from envtool.io.images import read_image, write_image

SKY = ROOT / "samples" / "sky.hdr"


def sha256(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def dwab_sky(tmp_path_factory):
    """The sample sky at 128 rows with small negatives, as a DWAB-compressed half EXR."""
    pixels = S.sky_latlong(128)
    pixels[20:24, 10:60] = -0.03
    path = tmp_path_factory.mktemp("dwab") / "sky_dwab.exr"
    write_image(path, pixels, float_type="half", compression="dwab")
    return path


def test_dwab_negatives_come_through_untouched(dwab_sky, tmp_path):
    import OpenImageIO as oiio

    before = sha256(dwab_sky)
    image = read_image(dwab_sky)
    inp = oiio.ImageInput.open(str(dwab_sky))
    raw = inp.read_image(0, 0, 0, inp.spec().nchannels, "float")
    compression = inp.spec().getattribute("compression")
    inp.close()
    assert compression == "dwab"
    np.testing.assert_array_equal(image.pixels, raw)
    assert image.pixels.min() < 0 and image.pixels.max() > 1000  # negatives and the sun
    write_image(tmp_path / "copy.exr", image.pixels, float_type="float")
    np.testing.assert_array_equal(read_image(tmp_path / "copy.exr").pixels, image.pixels)
    assert sha256(dwab_sky) == before


def test_dwab_decodes_as_openexr_decodes_it(dwab_sky):
    OpenEXR = pytest.importorskip("OpenEXR")
    f = OpenEXR.File(str(dwab_sky))
    channels = f.channels()
    if "RGB" in channels:
        reference = channels["RGB"].pixels
    else:
        reference = np.stack([channels[c].pixels for c in "RGB"], -1)
    assert "DWAB" in f.header()["compression"].name
    ours = read_image(dwab_sky).pixels[..., :3]
    np.testing.assert_array_equal(ours, reference.astype(np.float32))
    assert ours.min() < 0


def test_sample_hdr_keeps_its_sun_peak():
    image = read_image(SKY)
    assert image.pixels.shape == (512, 1024, 3)
    # RGBE keeps 8 mantissa bits: the peak is the sun's radiance to 1/128
    assert image.pixels.max() == pytest.approx(S.SUN_RADIANCE.max(), rel=1 / 128)


def test_exr_and_hdr_of_the_same_sky_agree(tmp_path):
    hdr = read_image(SKY).pixels
    write_image(tmp_path / "sky.exr", hdr, float_type="float")
    np.testing.assert_array_equal(read_image(tmp_path / "sky.exr").pixels, hdr)


def test_generated_jpeg_and_png_read_as_srgb_colour(tmp_path, sky_hdr):
    from envtool.core.render.scene import tone_map

    display = np.clip(tone_map(read_image(sky_hdr).pixels, exposure_ev=-1.0), 0, 1)
    write_image(tmp_path / "sky.jpg", display)
    jpeg = read_image(tmp_path / "sky.jpg")
    assert jpeg.pixels.shape == display.shape and jpeg.bits == 8 and jpeg.colorspace == "srgb"
    # a sphere map with alpha 0 outside its disc (PNG stores it straight)
    d, inside = C.sphere_directions(64)
    alpha = inside[..., None].astype(np.float64)
    rgba = np.concatenate([np.clip(S.sky_radiance(d), 0, 1) * alpha, alpha], -1)  # associated
    write_image(tmp_path / "ball.png", rgba.astype(np.float32), alpha_channel=3)
    png = read_image(tmp_path / "ball.png")
    assert png.alpha_channel == 3
    assert np.all(png.pixels[..., :3] <= png.pixels[..., 3:] + 1e-6)  # premultiplied
    assert png.pixels[0, 0, 3] == 0 and png.pixels[32, 32, 3] == 1


def test_reading_never_changes_the_input(tmp_path, sky_hdr, sky_cubes, dwab_sky):
    paths = [sky_hdr, dwab_sky, SKY]
    write_image(tmp_path / "px.png", np.clip(read_image(sky_hdr).pixels, 0, 1))
    paths.append(tmp_path / "px.png")
    before = [(sha256(p), p.stat().st_mtime_ns) for p in paths]
    for i, path in enumerate(paths):
        image = read_image(path)
        write_image(tmp_path / f"copy{i}{path.suffix}", image.pixels)
    assert [(sha256(p), p.stat().st_mtime_ns) for p in paths] == before


def test_reading_a_large_jpeg_peaks_below_three_times_its_float32_size(tmp_path):
    rows, cols = 1500, 3000
    y, x = np.mgrid[0:rows, 0:cols].astype(np.float32)
    pixels = np.stack([x / cols, y / rows, 0.5 + 0.5 * np.sin(x * 0.05) * np.cos(y * 0.03)], -1)
    big, small = tmp_path / "big.jpg", tmp_path / "small.jpg"
    write_image(big, pixels)
    write_image(small, pixels[:256, :512])
    del pixels, x, y
    code = (
        "import resource\n"
        "from envtool.io.images import read_image\n"
        f"read_image({str(small)!r})\n"  # warm up: libraries, tables
        "base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
        f"image = read_image({str(big)!r})\n"
        "peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
        "print((peak - base) * 1024, image.pixels.nbytes)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    grown, result_bytes = map(int, result.stdout.split())
    assert result_bytes == rows * cols * 3 * 4
    assert grown <= 3 * result_bytes, f"peak grew by {grown / 2**20:.0f} MiB"


def test_generated_cube_folder(sky_cubes, sky_faces):
    folder = sky_cubes["faces"].rsplit("/", 1)[0]
    cube = read_cube(folder)
    assert cube.faces.shape == (6, 64, 64, 3) and cube.faces.dtype == np.float32
    np.testing.assert_array_equal(cube.faces, sky_faces)
    means = cube.faces.mean(axis=(1, 2, 3))
    assert means.argmax() == C.FACE_TOKENS.index("pz")  # the sun is on +Z
    assert means.argmin() == C.FACE_TOKENS.index("ny")  # the ground
    for layout in ("hcross", "vcross", "hstrip", "vstrip"):
        np.testing.assert_array_equal(read_cube(sky_cubes[layout], layout=layout).faces, sky_faces)
