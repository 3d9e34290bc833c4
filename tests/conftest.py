"""Shared test set-up: helper modules, the ``shared_assets`` marker and generated assets.

The helper modules beside this file (``_paths``, ``_make``, ...) are importable by
plain name from every test folder.

Tests marked ``@pytest.mark.shared_assets`` read the third-party assets in
``_paths.ASSETS`` (``../shared/assets``, or ``ENVTOOL_SHARED_ASSETS``). Where that
folder is missing or empty (every user's clone), they are *deselected*, not
skipped, and the header says how many and why; the behaviour each of them
checks is also tested on the session fixtures below, which envtool generates
into a temporary folder from :mod:`envtool.core.samples`.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _paths import ASSETS  # noqa: E402

_DESELECTED = pytest.StashKey[int]()


def shared_assets_present() -> bool:
    """True when the shared asset folder exists and holds anything."""
    return ASSETS.is_dir() and any(ASSETS.iterdir())


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "shared_assets: reads the third-party assets of ../shared/assets "
        "(ENVTOOL_SHARED_ASSETS); deselected when that folder is missing or empty",
    )


def pytest_collection_modifyitems(config, items):
    if shared_assets_present():
        return
    keep = [item for item in items if item.get_closest_marker("shared_assets") is None]
    dropped = [item for item in items if item.get_closest_marker("shared_assets") is not None]
    config.stash[_DESELECTED] = len(dropped)
    if dropped:
        config.hook.pytest_deselected(items=dropped)
        items[:] = keep


def pytest_report_collectionfinish(config, start_path, items):
    count = config.stash.get(_DESELECTED, 0)
    if shared_assets_present():
        return f"shared assets: {ASSETS} (the shared_assets tests run)"
    return (
        f"shared assets: {count} shared_assets tests deselected: {ASSETS} is missing or empty "
        "(put ../shared/assets beside the clone or set ENVTOOL_SHARED_ASSETS to run them)"
    )


# ------------------------------------------------------------ generated assets

#: face size of the generated cubes (the seam check judges faces of 64 texels and more)
CUBE_SIZE = 64
#: rows of the generated lat-long sky (columns: twice as many)
SKY_ROWS = 128
#: side of the generated height maps
HEIGHT_SIZE = 128
CUBE_LAYOUTS = ("faces", "hcross", "vcross", "hstrip", "vstrip")


@pytest.fixture(scope="session")
def generated(tmp_path_factory) -> Path:
    """The folder the generated assets are written into."""
    return tmp_path_factory.mktemp("generated")


@pytest.fixture(scope="session")
def sky_hdr(generated) -> Path:
    """The sample sky, ``SKY_ROWS x 2 SKY_ROWS``, as a Radiance .hdr lat-long (cmft)."""
    from envtool.core.samples import sky_latlong
    from envtool.io.images import write_image

    path = generated / "sky.hdr"
    write_image(path, sky_latlong(SKY_ROWS))
    return path


@pytest.fixture(scope="session")
def sky_faces() -> np.ndarray:
    """The exact cube of the sample sky: its radiance at every texel centre, float32."""
    from envtool.core.conventions import face_directions
    from envtool.core.samples import sky_radiance

    return sky_radiance(face_directions(CUBE_SIZE, dtype=np.float64)).astype(np.float32)


@pytest.fixture(scope="session")
def sky_cubes(generated, sky_faces) -> dict:
    """``sky_faces`` written in every layout (float EXR): layout -> path or template."""
    from envtool.io.cubes import write_cube

    folder = generated / "cubes"
    folder.mkdir()
    specs = {}
    for layout in CUBE_LAYOUTS:
        if layout == "faces":
            (folder / "faces").mkdir()
            spec = str(folder / "faces" / "{face}.exr")
        else:
            spec = str(folder / f"sky_{layout}.exr")
        write_cube(spec, sky_faces, layout=layout, float_type="float")
        specs[layout] = spec
    return specs


@pytest.fixture(scope="session")
def height_pair(generated) -> dict:
    """A sample height map (16-bit PNG) with its exact normal maps in both conventions.

    Keys: ``height``, ``opengl``, ``directx`` (8-bit PNG paths), ``height_jpg`` (the
    height as an 8-bit JPEG), ``strength`` (the strength the normal maps are exact for)
    and ``size``.
    """
    from envtool.core.normals.height import encode_normals
    from envtool.core.samples import HEIGHT_STRENGTH, height_field, height_field_normals
    from envtool.io.images import write_image

    folder = generated / "height"
    folder.mkdir()
    pair = {"strength": HEIGHT_STRENGTH, "size": HEIGHT_SIZE}
    height = height_field(HEIGHT_SIZE)
    pair["height"] = folder / "height.png"
    write_image(pair["height"], height, bits=16, colorspace="data")
    pair["height_jpg"] = folder / "height.jpg"
    write_image(pair["height_jpg"], height, colorspace="data")
    for convention in ("opengl", "directx"):
        normals = height_field_normals(HEIGHT_SIZE, convention=convention)
        pair[convention] = folder / f"normal_{convention}.png"
        write_image(pair[convention], encode_normals(normals), colorspace="data")
    return pair


def _obj_text(mesh, *, with_normals: bool = True) -> str:
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.positions]
    lines += [f"vt {u:.9g} {1 - v:.9g}" for u, v in mesh.uvs]  # OBJ v runs up
    if with_normals:
        lines += [f"vn {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.normals]
        corner = "{0}/{0}/{0}"
    else:
        corner = "{0}/{0}"
    lines += ["f " + " ".join(corner.format(i + 1) for i in f) for f in mesh.faces]
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="session")
def meshes(generated, height_pair) -> dict:
    """Generated meshes: the mirrored panel as glTF (wearing the sample normal map), OBJ
    (with and without normals) and ASCII PLY with texture coordinates.

    Keys: ``gltf``, ``obj``, ``obj_no_normals``, ``ply``, ``normal_map`` and ``mesh``
    (the :class:`envtool.core.samples.PanelMesh`).
    """
    import shutil

    from envtool.core.samples import mirrored_panel
    from envtool.io.samples import write_panel_gltf

    folder = generated / "meshes"
    folder.mkdir()
    mesh = mirrored_panel()
    normal_map = folder / "normal_gl.png"
    shutil.copy(height_pair["opengl"], normal_map)
    out = {"mesh": mesh, "normal_map": normal_map}
    out["gltf"] = write_panel_gltf(folder / "panel.gltf", normal_map_uri=normal_map.name)
    out["obj"] = folder / "panel.obj"
    out["obj"].write_text(_obj_text(mesh))
    out["obj_no_normals"] = folder / "panel_no_normals.obj"
    out["obj_no_normals"].write_text(_obj_text(mesh, with_normals=False))
    header = [
        "ply",
        "format ascii 1.0",
        f"element vertex {len(mesh.positions)}",
        *(f"property float {p}" for p in ("x", "y", "z", "nx", "ny", "nz", "s", "t")),
        f"element face {len(mesh.faces)}",
        "property list uchar int vertex_indices",
        "end_header",
    ]
    rows = [
        " ".join(f"{x:.9g}" for x in (*p, *n, uv[0], 1 - uv[1]))
        for p, n, uv in zip(mesh.positions, mesh.normals, mesh.uvs, strict=True)
    ]
    rows += ["3 " + " ".join(str(i) for i in f) for f in mesh.faces]
    out["ply"] = folder / "panel.ply"
    out["ply"].write_text("\n".join(header + rows) + "\n")
    return out


@pytest.fixture(scope="module")
def cluster():
    """A local Dask cluster of two single-threaded worker processes, one per test module."""
    distributed = pytest.importorskip("distributed", reason="dask[distributed] not installed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as c:
        yield c
