"""``convert``'s defaults, tone mapping, limits and faults (issues 15 and 16), and its API."""

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from _paths import ASSETS, ROOT
from click.testing import CliRunner

import envtool
from envtool.cli.main import cli
from envtool.core import conventions as C
from envtool.errors import ParameterError
from envtool.io.images import read_image, write_image

SAMPLE = ROOT / "samples" / "sky.hdr"


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def only(result):
    report = json.loads(result.stdout)
    assert len(report["results"]) == 1
    return report["results"][0]


def latlong(path, value, height=32):
    pixels = np.broadcast_to(np.float32(value), (height, 2 * height, 3)).copy()
    write_image(path, pixels, float_type="float")
    return path


def cross_face(path):
    """The first face of the middle row of a 4:3 cross (the rest of the cross is empty)."""
    pixels = read_image(path).pixels
    n = pixels.shape[0] // 3
    return pixels[n : 2 * n, 0:n]


def one_line_error(result, code, *words):
    assert result.exit_code == code, result.output
    assert "Traceback" not in result.output
    line = result.stderr.strip()
    assert len(line.splitlines()) == 1, line
    for word in words:
        assert word in line, line


# ------------------------------------------------------------------ the API


def test_api_report_is_what_json_prints(tmp_path):
    r = run("convert", SAMPLE, "-o", tmp_path / "cli_{face}.exr", "--size", "32", "--json")
    assert r.exit_code == 0, r.output
    report = envtool.convert(SAMPLE, tmp_path / "api_{face}.exr", size=32)
    cli_dict, api_dict = json.loads(r.stdout), report.as_dict()
    for d in (cli_dict, api_dict):
        for item in d["results"]:
            item.pop("seconds")
            item.pop("output")
            item.pop("outputs")
    assert cli_dict == api_dict
    assert (tmp_path / "cli_px.exr").read_bytes() == (tmp_path / "api_px.exr").read_bytes()


def test_api_array_functions_are_exported():
    faces = np.ones((6, 8, 8, 3), np.float32)
    assert envtool.resize_cube(faces, 4).shape == (6, 4, 4, 3)
    assert envtool.cube_to_sphere(faces, 16).shape == (16, 16, 3)
    assert envtool.cube_to_angular(faces, 16).shape == (16, 16, 3)
    for name in ("read_image", "write_image", "read_cube", "write_cube"):
        assert callable(getattr(envtool, name))


# ------------------------------------------------------------------ LDR outputs never clip silently


def test_clipping_warns_with_the_fraction_and_tone_curves_fix_it(tmp_path):
    bright = latlong(tmp_path / "bright.exr", 2.0)
    r = run("convert", bright, "-o", tmp_path / "clip.png", "--to", "hcross", "--json")
    assert r.exit_code == 0
    assert "100.0% of the texels are above 1" in r.stderr and "--tonemap" in r.stderr
    assert only(r)["clipped_fraction"] == 1.0
    assert cross_face(tmp_path / "clip.png").min() == 1.0  # all white
    # one stop down: 2.0 becomes 1.0, which an 8-bit file holds exactly
    r = run("convert", bright, "-o", tmp_path / "ev.png", "--to", "hcross", "--exposure", "-1")
    assert r.exit_code == 0 and "warning" not in r.stderr
    assert cross_face(tmp_path / "ev.png").min() == 1.0
    # Reinhard: 1 -> 1 / (1 + 1) = 0.5 (within an 8-bit sRGB step)
    r = run(
        "convert", bright, "-o", tmp_path / "tm.png", "--to", "hcross", "--exposure", "-1",
        "--tonemap", "reinhard",
    )  # fmt: skip
    assert r.exit_code == 0 and "warning" not in r.stderr
    np.testing.assert_allclose(cross_face(tmp_path / "tm.png"), 0.5, atol=0.004)
    # explicitly accepted clipping is silent
    r = run("convert", bright, "-o", tmp_path / "c.png", "--to", "hcross", "--tonemap", "clip")
    assert r.exit_code == 0 and "warning" not in r.stderr


def test_real_hdr_to_png_warns_and_agx_keeps_highlights_below_white(tmp_path):
    r = run("convert", SAMPLE, "-o", tmp_path / "x.png", "--to", "hcross", "--json")
    fraction = only(r)["clipped_fraction"]
    assert fraction > 0.001 and f"{100 * fraction:.1f}%" in r.stderr
    r = run("convert", SAMPLE, "-o", tmp_path / "agx.png", "--to", "hcross", "--tonemap", "agx")
    assert r.exit_code == 0 and "warning" not in r.stderr
    white = (read_image(tmp_path / "agx.png").pixels == 1.0).all(axis=-1).mean() / (3 / 4)
    assert white < fraction / 4  # AgX rolls highlights off: far fewer texels end at white


def test_tonemap_is_refused_for_float_outputs(tmp_path):
    r = run("convert", SAMPLE, "-o", tmp_path / "f_{face}.exr", "--tonemap", "agx")
    one_line_error(r, 2, "8/16-bit", "--exposure")


# ------------------------------------------------------------------ power-of-two defaults


@pytest.mark.parametrize(
    "shape, source, target, expected",
    [
        ((300, 600), "latlong", "faces", (128, 128)),  # 600 / 4 = 150 -> 128
        ((512, 512), "sphere", "faces", (128, 128)),  # a 201-texel face -> 128
        ((64, 128), "latlong", "sphere", (64, 64)),  # 32 faces -> 8 x 32 / pi = 81 -> 64
        ((64, 128), "latlong", "angular", (128, 128)),
        ((64, 128), "latlong", "latlong", (128, 64)),
    ],
)
def test_default_sizes_are_powers_of_two(tmp_path, shape, source, target, expected):
    pixels = np.full((*shape, 3), 0.5, np.float32)
    src = tmp_path / "src.exr"
    write_image(src, pixels, float_type="float")
    out = tmp_path / ("o_{face}.exr" if target == "faces" else "o.exr")
    r = run("convert", src, "-o", out, "--from", source, "--to", target, "--json")
    assert r.exit_code == 0, r.output
    result = only(r)
    assert (result["width"], result["height"]) == expected
    assert result["filter_used"] not in ("auto", "")


def test_cube_to_cube_keeps_its_size_and_latlong_to_latlong_names_both_filters(tmp_path):
    assert run("convert", SAMPLE, "-o", tmp_path / "f_{face}.exr", "--size", "48").exit_code == 0
    r = run(
        "convert", tmp_path / "f_{face}.exr", "-o", tmp_path / "h.exr", "--to", "hcross", "--json"
    )
    assert only(r)["width"] == 48 and only(r)["filter_used"] == "none"
    r = run("convert", SAMPLE, "-o", tmp_path / "ll.exr", "--to", "latlong", "--json")
    assert only(r)["filter_used"] == "bilinear then bilinear"


# ------------------------------------------------------------------ paths and presets


def test_ext_and_stem_in_templates(tmp_path):
    for name in ("a", "b"):
        latlong(tmp_path / f"{name}.exr", 0.25, 8)
    r = run(
        "convert", tmp_path / "a.exr", tmp_path / "b.exr",
        "-o", tmp_path / "out" / "{stem}_{face}.{ext}", "--size", "4",
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert names == sorted(f"{s}_{t}.exr" for s in "ab" for t in C.FACE_TOKENS)


def test_z_up_preset_refuses_cube_output_and_gltf_is_its_y_up_twin(tmp_path):
    r = run("convert", SAMPLE, "-o", tmp_path / "b_{face}.exr", "--latlong-convention", "blender")
    one_line_error(r, 2, "Z-up", "--latlong-convention gltf")
    assert not list(tmp_path.iterdir())
    # the same map read in Blender's axes and mapped to glTF's (x, z, -y) is the gltf preset
    blender = C.get_latlong_convention("blender").to_canonical
    to_gltf = np.array([[1, 0, 0], [0, 0, 1], [0, -1, 0]])  # (x, y, z)_blender -> glTF axes
    gltf = C.get_latlong_convention("gltf").to_canonical
    np.testing.assert_array_equal(gltf @ to_gltf, blender)


def test_latlong_output_with_a_face_template_is_refused(tmp_path):
    r = run("convert", SAMPLE, "-o", tmp_path / "ll_{face}.exr", "--to", "latlong")
    one_line_error(r, 2, "{face}")
    assert not list(tmp_path.iterdir())


def test_input_cube_failing_its_seam_check_warns(tmp_path):
    assert run("convert", SAMPLE, "-o", tmp_path / "f_{face}.exr", "--size", "64").exit_code == 0
    px = read_image(tmp_path / "f_px.exr").pixels
    write_image(tmp_path / "f_px.exr", np.rot90(px).copy())  # a face exported rotated
    r = run("convert", tmp_path / "f_{face}.exr", "-o", tmp_path / "ll.exr")
    assert r.exit_code == 0
    assert "input cube fails its seam check" in r.stderr
    assert "likely +X rotated 90° counter-clockwise" in r.stderr  # np.rot90 turns it so


def test_ultra_hdr_jpeg_is_reported_as_such_with_no_invented_alpha(tmp_path):
    path = ASSETS / "equirect_ldr" / "spruit_sunrise_2k.hdr.jpg"
    if not path.exists():
        pytest.skip(f"asset missing: {path}")
    r = run("convert", path, "-o", tmp_path / "u_{face}.exr", "--size", "32", "--json")
    assert r.exit_code == 0, r.output
    result = only(r)
    assert result["input_format"].startswith("Ultra HDR JPEG") and result["channels"] == 3
    assert read_image(tmp_path / "u_px.exr").channels == 3


# ------------------------------------------------------------------ limits before work


@pytest.mark.parametrize(
    "args, code, word",
    [
        (["--size", "65536"], 2, "GiB"),
        (["--size", "1e20"], 2, "1e20"),
        (["--exposure", "nan"], 2, "--exposure"),
        (["--exposure", "1e308"], 2, "--exposure"),
        (["--exposure", "inf"], 2, "--exposure"),
    ],
)
def test_absurd_numbers_are_refused_before_any_work(tmp_path, args, code, word):
    r = run("convert", SAMPLE, "-o", tmp_path / "o_{face}.exr", *args)
    assert r.exit_code == code and word in r.stderr and "Traceback" not in r.output
    assert not list(tmp_path.iterdir())


def test_api_refuses_non_integer_and_huge_sizes():
    for size in (1e20, 2.5, float("nan"), True):
        with pytest.raises(ParameterError, match="size"):
            envtool.convert(SAMPLE, "unused_{face}.exr", size=size)
    with pytest.raises(ParameterError, match="GiB"):
        envtool.convert(SAMPLE, "unused_{face}.exr", size=60000)


def test_five_channels_to_png_refused_before_resampling(tmp_path):
    pixels = np.full((16, 32, 5), 0.5, np.float32)
    write_image(tmp_path / "five.exr", pixels, float_type="float")
    r = run("convert", tmp_path / "five.exr", "-o", tmp_path / "c.png", "--to", "hcross")
    one_line_error(r, 1, "c.png", "1 to 4 channels")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["five.exr"]


# ------------------------------------------------------------------ faults and file names


@pytest.mark.parametrize("name", ["c.png", "c.jpg"])
def test_truncated_write_keeps_the_previous_file(tmp_path, monkeypatch, name):
    import OpenImageIO as oiio

    from envtool.io import png

    out = tmp_path / name
    assert run("convert", SAMPLE, "-o", out, "--to", "hcross", "--size", "8").exit_code == 0
    good = out.read_bytes()

    def truncate_temporaries():  # a full disk under libpng: success reported, a short file left
        for temporary in tmp_path.glob(".c.tmp-*"):
            with open(temporary, "r+b") as f:
                f.truncate(os.path.getsize(temporary) // 2)

    real_close = oiio.ImageOutput.close
    real_write_blocks = png._write_blocks

    def close_on_a_full_disk(self):  # JPEG: OpenImageIO and libjpeg
        ok = real_close(self)
        truncate_temporaries()
        return ok

    def write_blocks_on_a_full_disk(*args, **kwargs):  # PNG: envtool's encoder
        real_write_blocks(*args, **kwargs)
        truncate_temporaries()

    monkeypatch.setattr(oiio.ImageOutput, "close", close_on_a_full_disk)
    monkeypatch.setattr(png, "_write_blocks", write_blocks_on_a_full_disk)
    r = run("convert", SAMPLE, "-o", out, "--to", "hcross", "--size", "16")
    one_line_error(r, 1, name, "incomplete")
    assert out.read_bytes() == good
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]


@pytest.fixture
def tiny_disk(tmp_path):
    mount = tmp_path / "disk"
    mount.mkdir()
    done = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(mount)], capture_output=True
    )
    if done.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here (needs root); the patched writer covers it")
    yield mount
    subprocess.run(["umount", str(mount)], check=False)


@pytest.mark.parametrize("ext", ["png", "jpg", "exr", "tif", "hdr"])
def test_full_disk_keeps_the_previous_file(tiny_disk, ext):
    out = tiny_disk / f"c.{ext}"
    code = (
        "import sys; from envtool.cli.main import cli; "
        "sys.exit(cli(sys.argv[1:], standalone_mode=True))"
    )
    tone = ["--tonemap", "clip"] if ext in ("png", "jpg") else []
    cmd = [sys.executable, "-c", code, "convert", str(SAMPLE), "-o", str(out), "--to", "hcross"]
    assert subprocess.run([*cmd, "--size", "4", *tone], capture_output=True).returncode == 0
    good = out.read_bytes()
    big = [*cmd, "--size", "256", *tone]
    r = subprocess.run(big, capture_output=True, text=True)
    assert r.returncode == 1, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert out.read_bytes() == good
    assert sorted(p.name for p in tiny_disk.iterdir()) == [out.name]


def test_file_names_that_are_not_utf8_work(tmp_path):
    name = os.fsdecode(b"sky\xff.exr")
    src = os.path.join(os.fsdecode(bytes(tmp_path)), name)
    latlong(src, 0.5, 8)
    out_dir = os.path.join(os.fsdecode(bytes(tmp_path)), os.fsdecode(b"out\xfe"))
    report = envtool.convert(src, os.path.join(out_dir, "c_{face}.exr"), size=4)
    assert report.failed == 0
    assert len(os.listdir(out_dir)) == 6
    r = run("convert", src, "-o", os.path.join(out_dir, "h.png"), "--to", "hcross")
    assert r.exit_code == 0, r.output


def test_a_newline_in_a_file_name_gives_one_line(tmp_path):
    bad = tmp_path / "two\nlines.hdr"
    bad.write_bytes(b"garbage")
    r = run("convert", bad, "-o", tmp_path / "o_{face}.exr")
    one_line_error(r, 1, "two\\nlines.hdr")


def test_progress_bar_waits_for_a_second_and_quiet_prints_nothing(tmp_path):
    from envtool.batch import Progress

    class Terminal:
        text = ""

        def write(self, s):
            Terminal.text += s

        def flush(self):
            pass

        def isatty(self):
            return True

    bar = Progress(10, stream=Terminal(), delay=60.0)
    bar.advance(10)
    bar.close()
    assert Terminal.text == ""
    bar = Progress(10, stream=Terminal())
    bar.advance(10)
    bar.close()
    assert "10/10" in Terminal.text
    r = run("convert", SAMPLE, "-o", tmp_path / "q_{face}.exr", "--size", "8", "--quiet")
    assert r.exit_code == 0 and r.stdout == "" and r.stderr == ""
    assert Path(tmp_path / "q_px.exr").exists()


def test_a_malformed_scheduler_address_is_one_line(tmp_path):
    pytest.importorskip("distributed", reason="the Dask executor is an optional extra")
    r = run("convert", SAMPLE, "-o", tmp_path / "d_{face}.exr", "--scheduler", "notanaddress")
    one_line_error(r, 2, "--scheduler notanaddress")
    assert not list(tmp_path.iterdir())


def test_a_huge_exposure_saturates_without_warnings_or_infinities(tmp_path):
    huge = latlong(tmp_path / "huge.exr", 1e30, 8)
    out = tmp_path / "h_{face}.exr"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a numpy RuntimeWarning would be a line on stderr
        r = run("convert", huge, "-o", out, "--exposure", "64", "--float", "float", "-q")
    assert r.exit_code == 0 and "RuntimeWarning" not in r.output and r.stderr == ""
    faces = read_image(tmp_path / "h_px.exr").pixels
    assert np.isfinite(faces).all() and faces.max() == np.finfo(np.float32).max


# ------------------------------------------------------------------ KTX2 and DDS cube maps


@pytest.mark.parametrize("ext", ["ktx2", "dds"])
def test_container_output_with_a_seam_aware_area_mip_chain(tmp_path, ext):
    from envtool.core.cube.projections import latlong_to_cube
    from envtool.core.cube.resize import resize_cube

    if ext == "ktx2":
        from envtool.io.ktx2 import read_ktx2 as read_levels
    else:
        from envtool.io.dds import read_dds as read_levels
    out = tmp_path / f"sky.{ext}"
    r = run("convert", SAMPLE, "-o", out, "--size", "32", "--mips", "--json")
    assert r.exit_code == 0, r.output
    result = only(r)
    assert result["mip_levels"] == 6 and result["outputs"] == [str(out)]
    levels = read_levels(out)
    assert [level.shape[1] for level in levels] == [32, 16, 8, 4, 2, 1]
    # level 0 is the conversion, each next level the area-filtered half of the one above
    faces = latlong_to_cube(read_image(SAMPLE).pixels, 32)
    np.testing.assert_allclose(levels[0][..., :3], faces, rtol=2e-3, atol=1e-4)
    half = resize_cube(faces, 16, filter="area")
    np.testing.assert_allclose(levels[1][..., :3], half, rtol=2e-3, atol=1e-4)
    # the solid-angle-weighted mean is kept level to level (the 2x2 box is exact)
    omega = [C.face_texel_solid_angles(n) for n in (32, 16)]
    energy = [
        float((lv[..., :3] * w[None, ..., None]).sum())
        for lv, w in zip(levels[:2], omega, strict=True)
    ]
    assert abs(energy[1] / energy[0] - 1) < 2e-3
    np.testing.assert_array_equal(levels[0][..., 3], 1.0)  # RGB gets alpha 1
    one = run("convert", SAMPLE, "-o", tmp_path / f"flat.{ext}", "--size", "16", "--json")
    assert only(one)["mip_levels"] == 1 and len(read_levels(tmp_path / f"flat.{ext}")) == 1


@pytest.mark.parametrize(
    "name, args, word",
    [
        ("x.exr", ["--mips"], "--mips needs a .ktx2 or .dds"),
        ("x.ktx2", ["--to", "latlong"], "holds a cube map"),
        ("x.dds", ["--tonemap", "agx"], "do not apply"),
        ("x_{face}.ktx2", [], "drop {face}"),
    ],
)
def test_container_misuse_refused_before_work(tmp_path, name, args, word):
    r = run("convert", SAMPLE, "-o", tmp_path / name, *args)
    one_line_error(r, 2, word)
    assert not list(tmp_path.iterdir())
