"""``envtool convert`` end to end: outputs, round trips, every error path."""

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pytest
from _paths import ASSETS as _ASSETS_ROOT
from _paths import ROOT as _ROOT
from click.testing import CliRunner

from envtool.cli.main import cli
from envtool.core import conventions as C
from envtool.core.cube import projections as P

ROOT = _ROOT
ASSETS = _ASSETS_ROOT
SAMPLE = ROOT / "samples" / "sky.hdr"


def run(*args):
    result = CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)
    return result


def only_result(result):
    """The single result of a ``--json`` report (one schema for one input or many)."""
    report = json.loads(result.stdout)
    assert report["failed"] == 0 and len(report["results"]) == 1
    return report["results"][0]


def sha(path):
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def asset(*parts):
    path = ASSETS.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"asset missing: {path}")
    return path


def read(path):
    from envtool.io.images import read_image

    return read_image(path).pixels


def write(path, pixels):
    from envtool.io.images import write_image

    write_image(path, np.asarray(pixels, np.float32), float_type="float")
    return path


def test_sample_to_faces_with_json(tmp_path):
    before = sha(SAMPLE)
    result = run("convert", SAMPLE, "-o", tmp_path / "v_{face}.exr", "--json")
    assert result.exit_code == 0, result.output
    report = only_result(result)
    assert report["from"] == "latlong" and report["to"] == "faces"
    assert report["width"] == report["height"] == 256  # width / 4, a power of two
    assert report["seam_check"]["passed"] is True
    assert len(report["seam_check"]["edges"]) == 12
    assert len(report["seam_check"]["corners"]) == 8
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == sorted(f"v_{t}.exr" for t in C.FACE_TOKENS)  # no temp files left
    assert sha(SAMPLE) == before
    # the files hold exactly what the API computes (half-float rounding aside)
    source = read(SAMPLE)
    faces = P.latlong_to_cube(source, 256)
    px = read(tmp_path / "v_px.exr")
    np.testing.assert_allclose(px, faces[0], rtol=1e-3, atol=1e-6)


def test_output_is_byte_identical_across_runs(tmp_path):
    a = run("convert", SAMPLE, "-o", tmp_path / "a.exr", "--to", "hcross", "--size", "64")
    b = run("convert", SAMPLE, "-o", tmp_path / "b.exr", "--to", "hcross", "--size", "64")
    assert a.exit_code == 0 and b.exit_code == 0
    assert sha(tmp_path / "a.exr") == sha(tmp_path / "b.exr")


def test_default_template_without_face_token(tmp_path):
    result = run("convert", SAMPLE, "-o", tmp_path / "cube.exr", "--size", "16")
    assert result.exit_code == 0, result.output
    assert (tmp_path / "cube_pz.exr").exists() and (tmp_path / "cube_nz.exr").exists()


@pytest.mark.parametrize(
    "layout, shape",
    [
        ("hcross", (48, 64)),
        ("vcross", (64, 48)),
        ("hstrip", (16, 96)),
        ("vstrip", (96, 16)),
    ],
)
def test_layouts_round_trip_through_files(tmp_path, layout, shape):
    out = tmp_path / f"{layout}.exr"
    result = run("convert", SAMPLE, "-o", out, "--to", layout, "--size", "16", "--float", "float")
    assert result.exit_code == 0, result.output
    assert read(out).shape[:2] == shape
    # auto-detected on the way back; lat-long back out
    back = tmp_path / f"{layout}_ll.exr"
    result = run("convert", out, "-o", back, "--size", "16", "--float", "float")
    assert result.exit_code == 0, result.output
    assert read(back).shape[:2] == (16, 32)
    faces = P.latlong_to_cube(read(SAMPLE), 16)
    expected = P.cube_to_latlong(faces, 16)
    np.testing.assert_allclose(read(back), expected, rtol=1e-5, atol=1e-6)


def test_faces_to_latlong(tmp_path):
    assert (
        run(
            "convert", SAMPLE, "-o", tmp_path / "f_{face}.exr", "--size", "32", "--float", "float"
        ).exit_code
        == 0
    )
    result = run("convert", tmp_path / "f_{face}.exr", "-o", tmp_path / "ll.exr", "--json")
    assert result.exit_code == 0, result.output
    report = only_result(result)
    assert report["from"] == "faces" and report["to"] == "latlong"
    assert (report["width"], report["height"]) == (128, 64)
    assert read(tmp_path / "ll.exr").shape == (64, 128, 3)


@pytest.mark.shared_assets
def test_real_cube_folder_to_latlong(tmp_path):
    folder = asset("cubemaps", "citrus_orchard_puresky_512")
    result = run("convert", folder, "-o", tmp_path / "citrus.exr", "--size", "128")
    assert result.exit_code == 0, result.output
    ll = read(tmp_path / "citrus.exr")
    assert ll.shape == (128, 256, 3)
    # sky on top: the +Y half is brighter than the -Y half in this asset
    assert ll[:32].mean() > ll[-32:].mean()


@pytest.mark.shared_assets
def test_sphere_map_needs_from_and_converts(tmp_path):
    matcap = sorted(asset("sphere_maps").glob("*.exr"))[0]
    result = run("convert", matcap, "-o", tmp_path / "m_{face}.exr")
    assert result.exit_code == 2
    assert "--from sphere" in result.stderr
    result = run("convert", matcap, "-o", tmp_path / "m_{face}.exr", "--from", "sphere", "--json")
    assert result.exit_code == 0, result.output
    # the sphere map's resolution is a 201-texel face: the power of two below is 128
    assert P.default_cube_size((512, 512), "sphere") == 201
    assert only_result(result)["width"] == 128


@pytest.mark.shared_assets
@pytest.mark.parametrize("name", ["forest", "interior", "sunrise"])
def test_dwab_exr_keeps_its_range(tmp_path, name):
    path = asset("equirect_hdr", f"blender_studiolight_{name}.exr")
    source = read(path)
    assert source.min() < 0  # the lossy DWAB files hold small negatives
    out = tmp_path / "c_{face}.exr"
    result = run("convert", path, "-o", out, "--size", "32", "--float", "float", "--no-check")
    assert result.exit_code == 0, result.output
    faces = np.stack([read(str(out).replace("{face}", t)) for t in C.FACE_TOKENS])
    # an average never leaves the source's range, and the energy is kept
    assert faces.min() >= source.min() - 1e-6 and faces.max() <= source.max() * (1 + 1e-6)
    omega = C.latlong_pixel_solid_angles(*source.shape[:2])
    total = (source * omega[:, None, None]).sum((0, 1))
    cube = (faces * C.face_texel_solid_angles(32)[None, :, :, None]).sum((0, 1, 2))
    np.testing.assert_allclose(cube, total, rtol=1e-3)
    # nearest lookups copy source values: the negatives come through untouched
    result = run(
        "convert",
        path,
        "-o",
        tmp_path / "n.exr",
        "--to",
        "hstrip",
        "--size",
        "256",
        "--filter",
        "nearest",
        "--float",
        "float",
        "--no-check",
    )
    assert result.exit_code == 0, result.output
    strip = read(tmp_path / "n.exr")
    assert strip.min() < 0 and np.isin(strip.min(), source)


# ------------------------------------------------------------------ bad input


def assert_clean_failure(result, tmp_path, code, *words):
    assert result.exit_code == code, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.output
    for word in words:
        assert word in lines[0], lines[0]
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith("out") or ".tmp" in p.name]
    assert leftovers == []


def test_missing_input(tmp_path):
    r = run("convert", tmp_path / "nope.hdr", "-o", tmp_path / "out_{face}.exr")
    assert_clean_failure(r, tmp_path, 1, "nope.hdr")


@pytest.mark.parametrize("content", [b"", b"not an image at all", None])
def test_corrupt_empty_truncated_input(tmp_path, content):
    bad = tmp_path / "bad.hdr"
    if content is None:  # truncated: half of a real file
        data = SAMPLE.read_bytes()
        bad.write_bytes(data[: len(data) // 2])
    else:
        bad.write_bytes(content)
    before = sha(bad)
    r = run("convert", bad, "-o", tmp_path / "out_{face}.exr")
    assert_clean_failure(r, tmp_path, 1, "bad.hdr")
    assert sha(bad) == before


def test_wrong_aspect_ratio(tmp_path):
    img = write(tmp_path / "wide.exr", np.ones((10, 30, 3)))
    r = run("convert", img, "-o", tmp_path / "out_{face}.exr")
    assert_clean_failure(r, tmp_path, 1, "wide.exr", "30x10")
    r = run("convert", img, "-o", tmp_path / "out_{face}.exr", "--from", "latlong")
    assert_clean_failure(r, tmp_path, 1, "wide.exr", "2:1")


def test_nonfinite_pixels_refused_with_a_count_or_fixed(tmp_path):
    pixels = np.ones((8, 16, 3), np.float32)
    pixels[1, 2, 0] = np.nan
    pixels[3, 4] = np.inf
    img = write(tmp_path / "nan.exr", pixels)
    r = run("convert", img, "-o", tmp_path / "out_{face}.exr")
    assert_clean_failure(r, tmp_path, 1, "nan.exr", "2 pixel(s)", "--fix-nonfinite")
    r = run("convert", img, "-o", tmp_path / "out_{face}.exr", "--fix-nonfinite", "--json")
    assert r.exit_code == 0, r.output
    assert only_result(r)["nonfinite_fixed"] == 2
    assert np.isfinite(read(tmp_path / "out_px.exr")).all()


def test_texels_near_the_float32_range_convert_to_finite_faces_without_warnings(tmp_path):
    # 3e38 beside -3e38 (legal float EXR values): a float32 blend of the two
    # overflows; the faces must still be finite, pass the seam check, and
    # the process print no numpy warning
    pixels = np.ones((64, 128, 3), np.float32)
    pixels[30:34, 60:64] = 3e38
    pixels[30:34, 64:68] = -3e38
    img = write(tmp_path / "huge.exr", pixels)
    r = run("convert", img, "-o", tmp_path / "out_{face}.exr", "--float", "float", "--size", "128")
    assert r.exit_code == 0, r.output
    assert "Warning" not in r.stderr and "overflow" not in r.stderr
    faces = [read(tmp_path / f"out_{f}.exr") for f in C.FACE_TOKENS]
    assert all(np.isfinite(f).all() for f in faces)
    assert max(float(np.abs(f).max()) for f in faces) <= 3e38 * (1 + 1e-6)


def test_output_equal_to_input(tmp_path):
    img = write(tmp_path / "ll.exr", np.ones((8, 16, 3)))
    before = sha(img)
    r = run("convert", img, "-o", img, "--to", "latlong", "--from", "latlong")
    assert r.exit_code != 0
    assert "destroy the input" in r.stderr
    assert sha(img) == before


def test_missing_output_folders_are_created_and_a_file_in_the_way_refused(tmp_path):
    r = run("convert", SAMPLE, "-o", tmp_path / "new" / "dir" / "out_{face}.exr", "--size", "4")
    assert r.exit_code == 0, r.output
    assert len(list((tmp_path / "new" / "dir").iterdir())) == 6
    (tmp_path / "file").write_text("x")
    r = run("convert", SAMPLE, "-o", tmp_path / "file" / "out_{face}.exr", "--size", "4")
    assert r.exit_code == 1
    assert len(r.stderr.strip().splitlines()) == 1 and "not a folder" in r.stderr


@pytest.mark.parametrize(
    "args, word",
    [
        (["--size", "0"], "--size"),
        (["--size", "-3"], "--size"),
        (["--filter", "lanczos"], "lanczos"),
        (["--latlong-convention", "maya"], "maya"),
        (["--to", "sphere", "--bits", "12"], "12"),
    ],
)
def test_usage_errors(tmp_path, args, word):
    r = run("convert", SAMPLE, "-o", tmp_path / "out_{face}.exr", *args)
    assert r.exit_code == 2, r.output
    assert word in r.stderr
    assert "Traceback" not in r.output
    assert not any(p.name.startswith("out") for p in tmp_path.iterdir())


@pytest.mark.parametrize(
    "name, args, word",
    [
        ("out.xyz", ["--to", "hcross"], ".xyz"),
        ("out.hdr", ["--to", "hcross", "--bits", "8"], "bits=8"),
        ("out.exr", ["--to", "hcross", "--compression", "lzw"], "lzw"),
        ("out.png", ["--to", "hcross", "--compression", "zip"], "PNG zlib level"),
        ("out.jpg", ["--to", "hcross", "--compression", "zip"], ".exr and .png output only"),
    ],
)
def test_output_options_refused_before_any_work(tmp_path, name, args, word):
    r = run("convert", SAMPLE, "-o", tmp_path / name, *args)
    assert r.exit_code == 2, r.output
    line = r.stderr.strip()
    assert len(line.splitlines()) == 1 and name in line and word in line
    assert list(tmp_path.iterdir()) == []


def test_missing_face_is_named(tmp_path):
    assert run("convert", SAMPLE, "-o", tmp_path / "f_{face}.exr", "--size", "8").exit_code == 0
    os.remove(tmp_path / "f_ny.exr")
    r = run("convert", tmp_path / "f_{face}.exr", "-o", tmp_path / "out.exr")
    assert r.exit_code == 1
    assert "ny" in r.stderr and len(r.stderr.strip().splitlines()) == 1


# ------------------------------------------------------------------ batches


def test_batch_with_glob_and_jobs_matches_single_runs(tmp_path):
    for name in ("a", "b"):
        (tmp_path / f"{name}.hdr").write_bytes(SAMPLE.read_bytes())
    (tmp_path / "out").mkdir()
    pattern = str(tmp_path / "*.hdr")
    r = run(
        "convert",
        pattern,
        "-o",
        tmp_path / "out" / "{stem}_{face}.exr",
        "--size",
        "16",
        "--jobs",
        "2",
        "--json",
    )
    assert r.exit_code == 0, r.output
    report = json.loads(r.stdout)
    assert report["failed"] == 0 and [Path(x["input"]).name for x in report["results"]] == [
        "a.hdr",
        "b.hdr",
    ]
    single = run(
        "convert", tmp_path / "a.hdr", "-o", tmp_path / "single_{face}.exr", "--size", "16"
    )
    assert single.exit_code == 0
    assert sha(tmp_path / "out" / "a_pz.exr") == sha(tmp_path / "single_pz.exr")
    assert sha(tmp_path / "out" / "b_nx.exr") == sha(tmp_path / "single_nx.exr")


def test_batch_goes_on_after_a_bad_input_and_fails(tmp_path):
    (tmp_path / "good.hdr").write_bytes(SAMPLE.read_bytes())
    (tmp_path / "bad.hdr").write_bytes(b"garbage")
    r = run(
        "convert",
        tmp_path / "bad.hdr",
        tmp_path / "good.hdr",
        "-o",
        tmp_path / "{stem}.exr",
        "--to",
        "hcross",
        "--size",
        "8",
        "--no-check",
    )
    assert r.exit_code == 1
    assert "bad.hdr" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    assert (tmp_path / "good.exr").exists() and not (tmp_path / "bad.exr").exists()


def test_batch_needs_stem_in_the_output(tmp_path):
    r = run("convert", SAMPLE, SAMPLE, "-o", tmp_path / "x_{face}.exr")
    assert r.exit_code == 2 and "{stem}" in r.stderr
    r = run("convert", str(tmp_path / "*.nothing"), "-o", tmp_path / "{stem}.exr")
    assert r.exit_code == 2 and "matches no file" in r.stderr


# ------------------------------------------------------------------ extremes


def test_two_by_one_latlong_and_one_pixel_sphere(tmp_path):
    tiny = write(tmp_path / "tiny.exr", [[[1.0, 2.0, 3.0], [3.0, 2.0, 1.0]]])
    r = run("convert", tiny, "-o", tmp_path / "t_{face}.exr", "--json", "--float", "float")
    assert r.exit_code == 0, r.output
    assert only_result(r)["width"] == 1
    faces = np.stack([read(tmp_path / f"t_{t}.exr") for t in C.FACE_TOKENS])
    assert faces.shape == (6, 1, 1, 3) and np.isfinite(faces).all()
    one = write(tmp_path / "one.exr", [[[0.5, 0.25, 4.0]]])
    r = run(
        "convert",
        one,
        "-o",
        tmp_path / "s.exr",
        "--from",
        "sphere",
        "--to",
        "hstrip",
        "--size",
        "3",
        "--float",
        "float",
        "--no-check",
    )
    assert r.exit_code == 0, r.output
    np.testing.assert_allclose(
        read(tmp_path / "s.exr"), np.broadcast_to([0.5, 0.25, 4.0], (3, 18, 3))
    )


def test_huge_values_pass_through_float_output(tmp_path):
    pixels = np.ones((16, 32, 3), np.float32)
    pixels[5, 7] = 1e30
    pixels[9, 20] = -1e30
    src = write(tmp_path / "huge.exr", pixels)
    r = run(
        "convert",
        src,
        "-o",
        tmp_path / "h.exr",
        "--to",
        "hstrip",
        "--size",
        "32",
        "--filter",
        "nearest",
        "--float",
        "float",
        "--no-check",
    )
    assert r.exit_code == 0, r.output
    out = read(tmp_path / "h.exr")
    assert out.max() == np.float32(1e30) and out.min() == np.float32(-1e30)
    # the default half EXR saturates at the largest half instead of turning them into inf
    r = run(
        "convert",
        src,
        "-o",
        tmp_path / "half.exr",
        "--to",
        "hstrip",
        "--size",
        "32",
        "--filter",
        "nearest",
        "--no-check",
    )
    assert r.exit_code == 0, r.output
    assert read(tmp_path / "half.exr").max() == 65504


def test_alpha_and_sixteen_bits_survive(tmp_path):
    from envtool.io.images import read_image, write_image

    h = 32
    d = C.latlong_directions(h, 2 * h)
    rgba = np.zeros((h, 2 * h, 4), np.float32)
    rgba[..., :3] = 0.5 + 0.5 * d  # linear colour
    rgba[..., 3] = np.where(d[..., 1] > 0, 1.0, 0.0)  # opaque sky, transparent ground
    rgba[..., :3] *= rgba[..., 3:]  # premultiplied in memory
    src = tmp_path / "rgba16.png"
    write_image(src, rgba, bits=16)
    out = tmp_path / "cross.png"
    r = run("convert", src, "-o", out, "--to", "hcross", "--size", "8", "--no-check")
    assert r.exit_code == 0, r.output
    result = read_image(out)
    assert result.bits == 16 and result.alpha_channel == 3  # 16 bits and alpha kept
    faces = np.stack(
        [result.pixels[8:16, 8:16], result.pixels[0:8, 8:16], result.pixels[16:24, 8:16]]
    )
    assert faces[1, ..., 3].min() > 0.99  # +Y: opaque
    assert faces[2, ..., 3].max() < 0.01  # -Y: transparent
    # premultiplied filtering: no colour bleeds out of the transparent ground
    assert faces[2, ..., :3].max() < 0.01
