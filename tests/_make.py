"""Small analytic assets shared by several test modules (not tests themselves)."""

import numpy as np

from envtool.core.conventions import FACE_TOKENS
from envtool.core.normals.height import encode_normals, gaussian_prefilter, height_to_normals
from envtool.core.tangents.mikktspace import vertex_tangents


def smooth_latlong(h=32):
    w = 2 * h
    theta = (np.arange(h) + 0.5) / h * np.pi  # polar angle
    phi = (np.arange(w) + 0.5) / w * 2 * np.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    x, y, z = np.sin(t) * np.sin(p), np.cos(t), np.sin(t) * np.cos(p)
    return np.stack([np.exp(x + 0.5 * y), np.exp(0.7 * z), 1.5 + y], -1).astype(np.float32)


def smooth_cube(n=16):
    from envtool.core.conventions import face_directions

    d = face_directions(n, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([np.exp(x + 0.5 * y), np.exp(0.7 * z), 1.5 + y], -1).astype(np.float32)


def grid(n=4):
    xs, ys = np.meshgrid(np.linspace(0, 1, n + 1), np.linspace(0, 1, n + 1))
    p = np.stack([xs, ys, 0.1 * np.sin(3 * xs)], -1).reshape(-1, 3)
    uv = np.stack([xs, ys], -1).reshape(-1, 2)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    from envtool.core.tangents.mikktspace import angle_weighted_normals

    normals = angle_weighted_normals(p, faces)
    return p, normals, uv, faces


def per_vertex_tangents(p, n, uv, f):
    t = vertex_tangents(p, n, uv, f).tangents
    out = np.zeros((len(p), 4))
    out[f.reshape(-1)] = t
    return out


def normal_map(convention="opengl", n=32, seed=0):
    h = gaussian_prefilter(np.random.default_rng(seed).standard_normal((n, n)), 2.0)
    return encode_normals(height_to_normals(h, strength=8.0, convention=convention))


def with_rotated_face(faces, face=4):
    bad = faces.copy()
    bad[face] = np.rot90(faces[face])
    return bad


def mirror_sphere_flips(source, faces, views, size=96):
    """Per view: FLIP of the mirror sphere through ``faces`` against ``source``, and the map."""
    from envtool.core.cube.sampling import sample_cube, sample_projection
    from envtool.core.render import scene as render
    from envtool.io.sheets import flip_error

    out = []
    for view in views:
        cam = render.view_camera(view, size=size)
        ref = render.render_mirror_sphere(lambda d: sample_projection(source, "latlong", d), cam)
        got = render.render_mirror_sphere(lambda d, faces=faces: sample_cube(faces, d), cam)
        out.append(flip_error(render.tone_map(ref.radiance), render.tone_map(got.radiance)))
    return out


def broken_variants(cube):
    """Every single-face rotation and mirror, and swaps of face pairs."""
    for f in range(6):
        for k in (1, 2, 3):
            b = cube.copy()
            b[f] = np.rot90(cube[f], k)
            yield f"{FACE_TOKENS[f]} rotated {90 * k}", b
        b = cube.copy()
        b[f] = cube[f][:, ::-1]
        yield f"{FACE_TOKENS[f]} mirrored left-right", b
        b = cube.copy()
        b[f] = cube[f][::-1]
        yield f"{FACE_TOKENS[f]} mirrored up-down", b
    for f, g in [(0, 1), (2, 3), (4, 5), (0, 4), (2, 4), (1, 5), (0, 2), (3, 5)]:
        b = cube.copy()
        b[f], b[g] = cube[g], cube[f]
        yield f"{FACE_TOKENS[f]} swapped with {FACE_TOKENS[g]}", b
