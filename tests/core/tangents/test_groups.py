"""The edge pairing of MikkTSpace's neighbour search, against the rule written as a loop."""

from __future__ import annotations

import numpy as np
import pytest

from envtool.core.tangents.groups import neighbours
from envtool.core.tangents.mikktspace import vertex_tangents


def greedy_pairing(weld: np.ndarray, good: np.ndarray):
    """The reference's rule, literally: each free edge takes the first later free edge
    with the same end points running the other way (quadratic; small meshes only)."""
    n = weld.shape[0]
    nb_tri = np.full((n, 3), -1)
    nb_edge = np.full((n, 3), -1)
    edges = [(f, e) for f in range(n) if good[f] for e in range(3)]
    key = {fe: tuple(sorted((weld[fe[0], fe[1]], weld[fe[0], (fe[1] + 1) % 3]))) for fe in edges}
    forward = {fe: weld[fe[0], fe[1]] < weld[fe[0], (fe[1] + 1) % 3] for fe in edges}
    free = dict.fromkeys(edges, True)
    for i, a in enumerate(edges):
        if not free[a]:
            continue
        for b in edges[i + 1 :]:
            if free[b] and key[b] == key[a] and forward[b] != forward[a]:
                nb_tri[a], nb_edge[a] = b[0], b[1]
                nb_tri[b], nb_edge[b] = a[0], a[1]
                free[a] = free[b] = False
                break
    return nb_tri, nb_edge


@pytest.mark.parametrize("seed", range(40))
def test_linear_pairing_is_the_greedy_rule(seed):
    rng = np.random.default_rng(seed)
    n_vertices, n_tri = int(rng.integers(3, 7)), int(rng.integers(1, 40))
    weld = np.array([rng.choice(n_vertices, 3, replace=False) for _ in range(n_tri)])
    good = rng.random(n_tri) > 0.2
    got = neighbours(weld, good)
    expected = greedy_pairing(weld, good)
    np.testing.assert_array_equal(got[0], expected[0])
    np.testing.assert_array_equal(got[1], expected[1])


def test_twenty_thousand_copies_of_a_triangle_and_its_flip():
    # 20k copies of one triangle, every other one reversed: the edges pair up in order
    n = 20000
    weld = np.tile([0, 1, 2], (n, 1))
    weld[1::2] = weld[1::2, ::-1]
    nb_tri, _ = neighbours(weld, np.ones(n, bool))
    assert (nb_tri[0::2] == np.arange(1, n, 2)[:, None]).all()
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    result = vertex_tangents(
        np.tile(p, (n, 1)), np.tile([0, 0, 1.0], (3 * n, 1)), np.tile(p[:, :2], (n, 1))
    )
    np.testing.assert_allclose(result.tangents, np.tile([1, 0, 0, 1.0], (3 * n, 1)))


def _components_by_search(count: int, a, b) -> list[int]:
    """Smallest node of each node's component, by breadth-first search (the definition)."""
    adjacent: list[list[int]] = [[] for _ in range(count)]
    for x, y in zip(a.tolist(), b.tolist(), strict=True):
        adjacent[x].append(y)
        adjacent[y].append(x)
    label = [-1] * count
    for start in range(count):  # in increasing order: the first node reached is the smallest
        if label[start] >= 0:
            continue
        label[start] = start
        frontier = [start]
        while frontier:
            frontier = [y for x in frontier for y in adjacent[x] if label[y] < 0]
            for y in frontier:
                label[y] = start
    return label


@pytest.mark.parametrize("seed", range(6))
def test_connected_components_label_each_node_with_the_smallest_of_its_component(seed):
    from envtool.core.tangents.groups import connected_components

    rng = np.random.default_rng(seed)
    count = int(rng.integers(1, 400))
    edges = int(rng.integers(0, 2 * count))
    a, b = rng.integers(0, count, edges), rng.integers(0, count, edges)
    assert connected_components(count, a, b).tolist() == _components_by_search(count, a, b)


def test_connected_components_of_paths_cycles_and_isolated_nodes():
    from envtool.core.tangents.groups import connected_components

    # a path 9-8-...-0 given from its far end, a cycle 10..14, node 15 alone, a self-loop
    a = np.array([9, 8, 7, 6, 5, 4, 3, 2, 1, 10, 11, 12, 13, 14, 16])
    b = np.array([8, 7, 6, 5, 4, 3, 2, 1, 0, 11, 12, 13, 14, 10, 16])
    expected = [0] * 10 + [10] * 5 + [15, 16]
    assert connected_components(17, a, b).tolist() == expected
    assert connected_components(3, np.zeros(0, int), np.zeros(0, int)).tolist() == [0, 1, 2]
