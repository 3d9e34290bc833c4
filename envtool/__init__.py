"""envtool: environment maps, normal maps and tangents for real-time engines.

The Python API works on arrays (channels last, float32 images):

- ``latlong_to_cube``, ``sphere_to_cube``, ``angular_to_cube``,
  ``projection_to_cube``, ``cube_to_latlong``, ``cube_to_projection``
  (``envtool.core.cube.projections``)
- ``cube_to_sphere``, ``cube_to_angular`` (``envtool.core.cube.projections``),
  ``resize_cube`` (``envtool.core.cube.resize``)
- ``convert`` (``envtool.pipelines.convert``): what ``envtool convert`` does
- ``read_image``, ``write_image`` (``envtool.io.images``), ``read_cube``,
  ``write_cube`` (``envtool.io.cubes``)
- ``check_cube_seams`` (``envtool.core.cube.seams``)
- ``pack_layout``, ``unpack_layout`` (``envtool.core.cube.layouts``)
- ``height_to_normals`` (``envtool.core.normals.height``), ``encode_normals``,
  ``decode_normals`` (``envtool.core.normals.encoding``)
- ``bake_normals(inputs, output, **options)``: what ``envtool bake-normals`` does
  (``envtool.pipelines.bake_normals``); ``convert_normals(inputs, output, **options)``:
  what ``envtool normals`` does (``envtool.pipelines.normals``)
- ``vertex_tangents`` (``envtool.core.tangents.mikktspace``)
- ``over``, ``over_premultiplied`` (``envtool.core.render.blend``)
- ``tangents`` (``envtool.pipelines.tangents``): the ``envtool tangents`` command
- ``check`` (``envtool.pipelines.check``): the ``envtool check`` command; its
  report's ``as_dict()`` is what ``--json`` prints
- ``prefilter_specular``, ``irradiance_cube``, ``sh_coefficients``, ``brdf_lut``
  (``envtool.core.ibl``) and the ``ibl`` pipeline (``envtool.pipelines.ibl``)
- ``sky_latlong``, ``height_field``, ``height_field_normals``, ``mirrored_panel``
  (``envtool.core.samples``) and ``write_samples`` (``envtool.io.samples``): the
  generated sample assets of ``samples/``
- ``preview_cube``, ``preview_normals``, ``preview_tangents``
  (``envtool.pipelines.preview``: the ``preview`` command on paths)

Files are read and written by ``envtool.io``; conventions live in
``envtool.core.conventions``. Names are imported on first use, so
``import envtool`` stays cheap.
"""

from __future__ import annotations

from envtool._lazy import lazy_exports

__version__ = "0.1.0"

_API = {
    "latlong_to_cube": "envtool.core.cube.projections",
    "sphere_to_cube": "envtool.core.cube.projections",
    "angular_to_cube": "envtool.core.cube.projections",
    "projection_to_cube": "envtool.core.cube.projections",
    "cube_to_latlong": "envtool.core.cube.projections",
    "cube_to_projection": "envtool.core.cube.projections",
    "cube_to_sphere": "envtool.core.cube.projections",
    "cube_to_angular": "envtool.core.cube.projections",
    "resize_cube": "envtool.core.cube.resize",
    "convert": "envtool.pipelines.convert",
    "read_image": "envtool.io.images",
    "write_image": "envtool.io.images",
    "read_cube": "envtool.io.cubes",
    "write_cube": "envtool.io.cubes",
    "check_cube_seams": "envtool.core.cube.seams",
    "pack_layout": "envtool.core.cube.layouts",
    "unpack_layout": "envtool.core.cube.layouts",
    "height_to_normals": "envtool.core.normals.height",
    "encode_normals": "envtool.core.normals.encoding",
    "decode_normals": "envtool.core.normals.encoding",
    "bake_normals": "envtool.pipelines.bake_normals",
    "convert_normals": "envtool.pipelines.normals",
    "vertex_tangents": "envtool.core.tangents.mikktspace",
    "over": "envtool.core.render.blend",
    "over_premultiplied": "envtool.core.render.blend",
    "tangents": "envtool.pipelines.tangents",
    "check": "envtool.pipelines.check",
    "ibl": "envtool.pipelines.ibl",
    "prefilter_specular": "envtool.core.ibl.specular",
    "irradiance_cube": "envtool.core.ibl.diffuse",
    "sh_coefficients": "envtool.core.ibl.diffuse",
    "brdf_lut": "envtool.core.ibl.brdf",
    "sky_latlong": "envtool.core.samples",
    "height_field": "envtool.core.samples",
    "height_field_normals": "envtool.core.samples",
    "mirrored_panel": "envtool.core.samples",
    "write_samples": "envtool.io.samples",
    "preview_cube": "envtool.pipelines.preview",
    "preview_normals": "envtool.pipelines.preview",
    "preview_tangents": "envtool.pipelines.preview",
}

__all__ = sorted(_API)


__getattr__, __dir__ = lazy_exports(globals(), _API)
