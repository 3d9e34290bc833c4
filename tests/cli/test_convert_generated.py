"""`envtool convert` on generated assets: the sample sky, its exact cube, a sphere map, DWAB.

Each test here checks on data envtool generates a behaviour that the tests marked
``shared_assets`` in test_convert.py check on third-party files.
"""

import json

import numpy as np
from _paths import ROOT
from click.testing import CliRunner

from envtool.cli.main import cli
from envtool.core import conventions as C
from envtool.core import samples as S
from envtool.core.cube import projections as P
from envtool.io.images import read_image, write_image

SKY = ROOT / "samples" / "sky.hdr"


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args], catch_exceptions=False)


def read(path):
    return read_image(path).pixels


def read_faces(template):
    return np.stack([read(str(template).replace("{face}", t)) for t in C.FACE_TOKENS])


def assert_markers_in_place(faces):
    """Every face shows its axis marker at its centre, large dot up, small dot right."""
    n = faces.shape[1]

    def texel(direction):
        face, sc, tc = C.directions_to_cube(np.asarray(direction, float)[None])
        col = min(int(sc[0] * n), n - 1)  # s, t in [0, 1]
        row = min(int(tc[0] * n), n - 1)
        return int(face[0]), faces[face[0], row, col]

    for face in range(6):
        axis, s_axis, t_axis = C.FACE_AXES[face]
        colour = S.AXIS_MARKER_COLOURS[face]
        turn = S.MARKER_DOT_OFFSET
        for side, expected in ((-t_axis, True), (s_axis, True), (t_axis, False), (-s_axis, False)):
            found, value = texel(np.cos(turn) * axis + np.sin(turn) * side)
            assert found == face
            is_marker = np.abs(value - colour).max() < 0.15 * colour.max()
            assert is_marker == expected, (C.FACE_NAMES[face], side)
        found, value = texel(axis)
        assert (np.abs(value - colour).max() < 0.15 * colour.max()) != bool(face % 2)


def test_quick_start_sample_lands_every_marker_on_its_face(tmp_path):
    # the README's first Quick start command, on the committed sample
    result = run("convert", SKY, "-o", tmp_path / "sky_{face}.exr", "--json")
    assert result.exit_code == 0, result.output
    (report,) = json.loads(result.stdout)["results"]
    assert (report["width"], report["height"]) == (256, 256)
    assert report["seam_check"]["passed"] is True
    faces = read_faces(tmp_path / "sky_{face}.exr")
    assert_markers_in_place(faces)
    # the sun keeps its energy: the cube integral of the sun's neighbourhood matches the source
    source = read(SKY)
    omega = C.latlong_pixel_solid_angles(*source.shape[:2])
    total = (source * omega[:, None, None]).sum((0, 1))
    cube = (faces * C.face_texel_solid_angles(256)[None, :, :, None]).sum((0, 1, 2))
    np.testing.assert_allclose(cube, total, rtol=2e-3)  # half-float faces


def test_exact_cube_survives_every_layout(tmp_path, sky_cubes, sky_faces):
    for layout, spec in sky_cubes.items():
        out = tmp_path / f"{layout}_{{face}}.exr"
        args = ["--to", "faces", "--float", "float", "--no-check"]
        result = run("convert", spec, "-o", out, *args)
        assert result.exit_code == 0, (layout, result.output)
        np.testing.assert_array_equal(read_faces(out), sky_faces)


def test_cube_folder_to_latlong_matches_the_sky_function(tmp_path, sky_cubes):
    folder = sky_cubes["faces"].rsplit("/", 1)[0]
    result = run("convert", folder, "-o", tmp_path / "ll.exr", "--size", "64")
    assert result.exit_code == 0, result.output
    ll = read(tmp_path / "ll.exr")
    assert ll.shape == (64, 128, 3)
    truth = S.sky_radiance(C.latlong_directions(64, 128))
    # away from the sun and the marker edges the resampled sky is the function itself
    far = (S.sky_radiance(C.latlong_directions(64, 128)).max(-1) < 2.5)[..., None]
    relative = np.abs(ll - truth) / (truth + 0.05)
    assert np.median(relative[np.broadcast_to(far, relative.shape)]) < 0.02
    assert ll[:16].mean() > ll[-16:].mean()  # sky on top


def test_sphere_map_needs_from_and_converts(tmp_path):
    size = 128
    d, inside = C.sphere_directions(size)
    sphere = (S.sky_radiance(d) * inside[..., None]).astype(np.float32)
    path = tmp_path / "sky_sphere.exr"
    write_image(path, sphere, float_type="float")
    result = run("convert", path, "-o", tmp_path / "m_{face}.exr")
    assert result.exit_code == 2 and "--from sphere" in result.stderr
    result = run("convert", path, "-o", tmp_path / "m_{face}.exr", "--from", "sphere", "--json")
    assert result.exit_code == 0, result.output
    (report,) = json.loads(result.stdout)["results"]
    n = P.power_of_two_floor(P.default_cube_size((size, size), "sphere"))
    assert (report["width"], report["height"]) == (n, n)
    faces = read_faces(tmp_path / "m_{face}.exr")
    c = faces.shape[1] // 2
    # the sphere map's centre is +Z: the blue disc comes out on the +Z face
    np.testing.assert_allclose(faces[4, c, c], S.AXIS_MARKER_COLOURS[4], rtol=0.05)


def test_dwab_exr_with_negatives_keeps_its_range(tmp_path):
    source = S.sky_latlong(64)
    source[10:12, 20:40] = -0.02  # lossy DWAB files hold small negatives
    path = tmp_path / "sky_dwab.exr"
    write_image(path, source, float_type="half", compression="dwab")
    source = read(path)
    assert source.min() < 0
    out = tmp_path / "c_{face}.exr"
    result = run("convert", path, "-o", out, "--size", "32", "--float", "float", "--no-check")
    assert result.exit_code == 0, result.output
    faces = read_faces(out)
    assert faces.min() >= source.min() - 1e-6 and faces.max() <= source.max() * (1 + 1e-6)
    omega = C.latlong_pixel_solid_angles(*source.shape[:2])
    total = (source * omega[:, None, None]).sum((0, 1))
    cube = (faces * C.face_texel_solid_angles(32)[None, :, :, None]).sum((0, 1, 2))
    np.testing.assert_allclose(cube, total, rtol=1e-3)
    strip = tmp_path / "n.exr"
    args = ["--to", "hstrip", "--size", "64", "--filter", "nearest", "--float", "float"]
    result = run("convert", path, "-o", strip, *args, "--no-check")
    assert result.exit_code == 0, result.output
    strip = read(strip)
    assert strip.min() < 0 and np.isin(strip.min(), source)


def test_faces_written_while_the_hdr_decodes_are_the_api_faces(tmp_path, monkeypatch):
    # a Radiance source streams, and each face is encoded once it is done: the
    # files are those of the API's resampling written in one go, on 1 or 2 threads
    from envtool.io.cubes import write_cube

    expected = P.projection_to_cube(read(SKY), "latlong", 64, filter="bilinear")
    api = write_cube(tmp_path / "api_{face}.hdr", expected)
    for threads in ("1", "2"):
        monkeypatch.setenv("ENVTOOL_THREADS", threads)
        out = tmp_path / f"cli{threads}_{{face}}.hdr"
        result = run("convert", SKY, "-o", out, "--size", 64, "--filter", "bilinear", "-q")
        assert result.exit_code == 0, result.output
        for a, token in zip(api, C.FACE_TOKENS, strict=True):
            assert (tmp_path / f"cli{threads}_{token}.hdr").read_bytes() == open(a, "rb").read()


def test_a_truncated_hdr_leaves_no_face_behind(tmp_path):
    data = SKY.read_bytes()
    cut = tmp_path / "cut.hdr"
    cut.write_bytes(data[: len(data) * 2 // 3])  # the faces above the cut are done first
    out = tmp_path / "out"
    result = CliRunner().invoke(cli, ["convert", str(cut), "-o", str(out / "{face}.exr")])
    assert result.exit_code != 0
    assert "truncated or corrupt" in result.output and str(cut) in result.output
    assert not out.exists() or list(out.iterdir()) == []  # no face, no temporary
