"""Hostile glTF and OBJ: random damage gives an envtool error (one line) or a valid result.

Seeded hypothesis runs mutate one value of a valid two-mesh scene (delete a key, or
put a wrong type, a negative, a huge or a fractional number in its place), cut a
GLB at a random length, or garble OBJ lines; every outcome must be success or an
``EnvtoolError`` with a one-line message, no output file after a failure.
"""

from __future__ import annotations

import json

import pytest
from _gltf_scene import generated_scene
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import envtool
from envtool.errors import EnvtoolError
from envtool.io.gltf import read_triangles

REPLACEMENTS = [None, -1, 10**12, "x", [], {}, 1.5, True, [0, 0], {"a": 1}]


def _paths(node, prefix=()):
    if isinstance(node, dict):
        for key, value in node.items():
            yield (*prefix, key)
            yield from _paths(value, (*prefix, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield (*prefix, i)
            yield from _paths(value, (*prefix, i))


def _mutate(doc, path, replacement):
    parent = doc
    for key in path[:-1]:
        parent = parent[key]
    if replacement == "delete":
        del parent[path[-1]]
    else:
        parent[path[-1]] = replacement


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    folder = tmp_path_factory.mktemp("fuzz")
    src = generated_scene(folder)
    return folder, json.loads(src.read_text())


def _expect_clean(call, out=None):
    try:
        call()
    except EnvtoolError as exc:
        assert "\n" not in str(exc), str(exc)
        if out is not None:
            assert not out.exists()


@settings(
    max_examples=120,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture],
)
@given(data=st.data())
def test_one_damaged_value(scene, data):
    folder, doc = scene
    paths = sorted(_paths(doc), key=repr)
    path = data.draw(st.sampled_from(paths))
    replacement = data.draw(st.sampled_from(["delete", *REPLACEMENTS]))
    damaged = json.loads(json.dumps(doc))
    _mutate(damaged, path, replacement)
    src = folder / "damaged.gltf"
    src.write_text(json.dumps(damaged))
    out = folder / "damaged_out.glb"
    out.unlink(missing_ok=True)
    _expect_clean(lambda: envtool.tangents(src, out, all_primitives=True), out)
    _expect_clean(lambda: read_triangles(src))


@settings(max_examples=40, deadline=None, derandomize=True)
@given(cut=st.floats(0, 1), flip=st.integers(0, 10**6))
def test_damaged_glb_bytes(tmp_path_factory, cut, flip):
    folder = tmp_path_factory.mktemp("glb")
    good = folder / "good.glb"
    envtool.tangents(generated_scene(folder), good)
    data = bytearray(good.read_bytes())
    data = data[: int(len(data) * cut)] if cut < 1 else data
    if data:
        data[flip % len(data)] ^= 0xFF
    src = folder / "bad.glb"
    src.write_bytes(bytes(data))
    out = folder / "out.glb"
    _expect_clean(lambda: envtool.tangents(src, out), out)


OBJ_LINES = [
    "v 0 0 0",
    "v 1 0 0",
    "v 0 1 0",
    "vt 0 0",
    "vt 1 0",
    "vn 0 0 1",
    "f 1/1/1 2/2/1 3/1/1",
    "f 1 2 3 4",
    "f -1 -2 -3",
    "f 0 1 2",
    "f 1//1 2//1 3//1",
    "f a b c",
    "v x y z",
    "vt",
    "usemtl m",
    "mtllib missing.mtl",
    "f 1/9 2/9 3/9",
    "\ufeffv 0 0 1",
]


@settings(max_examples=80, deadline=None, derandomize=True)
@given(lines=st.lists(st.sampled_from(OBJ_LINES), max_size=12))
def test_garbled_obj(tmp_path_factory, lines):
    folder = tmp_path_factory.mktemp("obj")
    src = folder / "g.obj"
    src.write_text("\n".join(lines) + "\n", encoding="utf-8")
    out = folder / "g.glb"
    _expect_clean(lambda: envtool.tangents(src, out), out)
