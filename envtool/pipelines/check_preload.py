"""What a worker of ``envtool check`` imports: the fork server preloads it once.

A module of its own, importing nothing, so that the command can start the fork
server (:func:`envtool.batch.start_workers`) before its own imports of numpy
and the rules, and the two overlap (:mod:`envtool.cli.early_workers`).
"""

#: the readers and rules :func:`envtool.pipelines.check_assets.check_asset` uses
WORKER_MODULES = (
    "envtool.pipelines.check_assets",
    "envtool.io.images",
    "envtool.io.cubes",
    "envtool.io.headers",
    "envtool.io.meshes",
    "envtool.io.gltf.flatten",
    "envtool.core.check.kinds",
    "envtool.core.check.latlong",
    "envtool.core.check.normals",
    "envtool.core.check.cube",
    "envtool.core.check.meshes",
    "OpenImageIO",
)
