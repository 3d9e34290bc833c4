"""MikkTSpace's grouping of corners: neighbours across shared edges, and groups per vertex.

The reference's ``BuildNeighborsFast`` and ``Build4RuleGroups`` (Mikkelsen 2008,
``mikktspace.c``), vectorised: sorting edges by their welded end points, and
connected components of corners linked across edges (:func:`connected_components`,
hooking and pointer jumping in numpy, after Shiloach and Vishkin 1982).
Linear in the number of triangles (plus a sort), whatever the duplication.
"""

from __future__ import annotations

import numpy as np

__all__ = ["neighbours", "corner_groups", "connected_components"]


def connected_components(count: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Component of every node of an undirected graph: its smallest node index.

    Parameters
    ----------
    count : int
        Nodes ``0 .. count - 1``.
    a, b : ndarray of int
        Edge ``i`` joins ``a[i]`` and ``b[i]``.

    Returns
    -------
    ndarray of int64, shape ``(count,)``
        ``label[x]`` is the smallest node of the component of ``x``.

    Notes
    -----
    Every node points at a node no larger than itself; roots point at
    themselves. Each round hooks the larger of two roots joined by an edge
    under the smaller one (the smallest such, by ``np.minimum.at``), then
    jumps pointers (``label = label[label]``) until every node points at its
    root (Shiloach and Vishkin 1982). A component's smallest node can never
    be hooked, so it is the root. The rounds are few for the short paths and
    cycles of corners around a vertex; the graphs of scipy's
    ``connected_components`` give the same partition (the tests compare), without
    its import (a quarter of a second).
    """
    label = np.arange(int(count), dtype=np.int64)
    a = np.asarray(a, dtype=np.int64).reshape(-1)
    b = np.asarray(b, dtype=np.int64).reshape(-1)
    while a.size:
        la, lb = label[a], label[b]
        apart = la != lb
        if not apart.any():
            break
        a, b, la, lb = a[apart], b[apart], la[apart], lb[apart]
        np.minimum.at(label, np.maximum(la, lb), np.minimum(la, lb))
        while True:
            jumped = label[label]
            if np.array_equal(jumped, label):
                break
            label = jumped
    return label


def neighbours(weld: np.ndarray, good: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Triangle across each edge, paired as the reference's BuildNeighborsFast.

    Edge ``e`` of triangle ``f`` runs from corner ``e`` to corner ``e + 1``.
    Returns ``(F, 3)`` arrays: the neighbour triangle (-1 for none) and its edge.
    An edge is paired only with an edge running the other way; where more than
    two triangles share an edge, each takes the first free partner in triangle
    order.
    """
    n_tri = weld.shape[0]
    nb_tri = np.full((n_tri, 3), -1, dtype=np.int64)
    nb_edge = np.full((n_tri, 3), -1, dtype=np.int64)
    tri = np.flatnonzero(good)
    if tri.size == 0:
        return nb_tri, nb_edge
    a = weld[tri]  # (G, 3)
    start = a.reshape(-1)
    end = np.roll(a, -1, axis=1).reshape(-1)
    lo = np.minimum(start, end)
    hi = np.maximum(start, end)
    base = np.int64(int(weld.max()) + 1)
    key = lo * base + hi
    order = np.argsort(key, kind="stable")  # by (key, triangle, edge)
    ks = key[order]
    run_start = np.ones(ks.size, dtype=bool)
    run_start[1:] = ks[1:] != ks[:-1]
    run = np.cumsum(run_start) - 1
    edge_tri = np.repeat(tri, 3)
    edge_num = np.tile(np.arange(3), tri.size)
    # The reference pairs each free edge with the first free later edge running the
    # other way. Over one run of equal keys that is a first-in first-out queue, which
    # pairs the k-th edge of one direction with the k-th edge of the other: ranks
    # within (run, direction) give every pair at once, in linear time.
    forward = (start < end)[order]
    pairs = []
    for direction in (forward, ~forward):
        count = np.cumsum(direction)
        before_run = (count - direction)[run_start]
        rank = count - 1 - before_run[run]
        pairs.append((run[direction] * np.int64(ks.size + 1) + rank[direction], order[direction]))
    (key_f, edge_f), (key_b, edge_b) = pairs
    _, at_f, at_b = np.intersect1d(key_f, key_b, assume_unique=True, return_indices=True)
    e0, e1 = edge_f[at_f], edge_b[at_b]
    nb_tri[edge_tri[e0], edge_num[e0]] = edge_tri[e1]
    nb_edge[edge_tri[e0], edge_num[e0]] = edge_num[e1]
    nb_tri[edge_tri[e1], edge_num[e1]] = edge_tri[e0]
    nb_edge[edge_tri[e1], edge_num[e1]] = edge_num[e0]
    return nb_tri, nb_edge


def corner_groups(weld, healthy, good, orient, nb_tri, nb_edge):
    """Group of every corner, as the reference's Build4RuleGroups assigns them.

    Corner ``(f, e)`` and corner ``(t, j)`` of the same welded vertex are linked
    when ``t`` is the neighbour of ``f`` across one of the two edges at that
    corner. Between two healthy triangles of the same orientation the link
    always holds, so those groups are connected components. Triangles with zero
    UV area ("group with anything") take the orientation of the first group
    that reaches them (groups are created in corner order) and then pass it on;
    that part is order dependent, as in the reference, and is replayed here
    corner by corner.

    Returns ``corner_group`` ``(F, 3)`` int64 (-1: no group) and the orientation
    of every group (bool).
    """
    n_tri = weld.shape[0]
    n_corner = 3 * n_tri
    # links: edge e of f (corners e -> e+1) against edge j of t (corners j -> j+1,
    # running the other way): corner e of f ~ corner j+1 of t, e+1 of f ~ j of t
    f_idx, e_idx = np.nonzero(nb_tri >= 0)
    t_idx = nb_tri[f_idx, e_idx]
    j_idx = nb_edge[f_idx, e_idx]
    keep = f_idx < t_idx  # each shared edge once
    f_idx, e_idx, t_idx, j_idx = f_idx[keep], e_idx[keep], t_idx[keep], j_idx[keep]
    ca = np.concatenate([3 * f_idx + e_idx, 3 * f_idx + (e_idx + 1) % 3])
    cb = np.concatenate([3 * t_idx + (j_idx + 1) % 3, 3 * t_idx + j_idx])
    ta, tb = ca // 3, cb // 3
    both_healthy = healthy[ta] & healthy[tb]
    strong = both_healthy & (orient[ta] == orient[tb])
    label = connected_components(n_corner, ca[strong], cb[strong])
    healthy_corner = np.repeat(healthy, 3)
    # components of healthy corners, numbered 0..C-1 in order of their first corner
    comp_of_label = np.full(label.max() + 1, -1, dtype=np.int64)
    hc = np.flatnonzero(healthy_corner)
    first_labels, first_pos = np.unique(label[hc], return_index=True)
    order = np.argsort(hc[first_pos], kind="stable")
    comp_of_label[first_labels[order]] = np.arange(order.size)
    corner_comp = np.full(n_corner, -1, dtype=np.int64)
    corner_comp[hc] = comp_of_label[label[hc]]
    n_comp = order.size
    comp_orient = np.zeros(n_comp, dtype=bool)
    comp_orient[corner_comp[hc]] = np.repeat(orient, 3)[hc]

    corner_group = corner_comp.copy()
    gwa_tri = good & ~healthy
    if gwa_tri.any() and n_comp:
        _replay_group_with_any(
            ca, cb, healthy, gwa_tri, corner_comp, comp_orient, corner_group, n_comp
        )
    return corner_group.reshape(n_tri, 3), comp_orient


def _replay_group_with_any(
    ca, cb, healthy, gwa_tri, corner_comp, comp_orient, corner_group, n_comp
):
    """Assign corners of zero-UV-area triangles to groups in the reference's order.

    Components of healthy corners are visited in creation order; from each, a
    depth-first walk over the zero-UV-area corners linked to it gives those
    corners (and their triangles' orientation, fixed by the first group to touch
    them) to the group, and absorbs the healthy components of the same
    orientation that the walk reaches. Only the corners touching zero-UV-area
    triangles are walked, in plain Python over lists.
    """
    ta, tb = ca // 3, cb // 3
    touches = gwa_tri[ta] | gwa_tri[tb]
    src = np.concatenate([ca[touches], cb[touches]])
    dst = np.concatenate([cb[touches], ca[touches]])
    order = np.argsort(src, kind="stable")
    src, dst = src[order], dst[order]
    src_gwa = gwa_tri[src // 3]
    dst_gwa = gwa_tri[dst // 3]
    # what the walk needs to know about a corner it steps onto: -1 for a
    # zero-area corner, else the component of the healthy corner
    dst_info = np.where(dst_gwa, -1, corner_comp[dst])

    def lists_by(keys, values):
        if keys.size == 0:
            return {}
        cuts = np.flatnonzero(np.diff(keys)) + 1
        heads = keys[np.concatenate([[0], cuts])].tolist()
        flat = values.tolist()
        bounds = [0, *cuts.tolist(), len(flat)]
        return {h: flat[a:b] for h, a, b in zip(heads, bounds[:-1], bounds[1:], strict=False)}

    # zero-area corner -> linked corners (and their info)
    g_src, g_dst, g_info = src[src_gwa], dst[src_gwa], dst_info[src_gwa]
    adjacency = lists_by(g_src, g_dst)
    adjacency_info = lists_by(g_src, g_info)
    # healthy component -> the zero-area corners linked to it
    h = ~src_gwa & dst_gwa
    h_comp, h_dst = corner_comp[src[h]], dst[h]
    by_comp = np.argsort(h_comp, kind="stable")
    frontier = lists_by(h_comp[by_comp], h_dst[by_comp])

    orient = comp_orient.tolist()
    processed = bytearray(n_comp)
    group_of_comp = np.arange(n_comp)
    gwa_group: dict[int, int] = {}  # zero-area corner -> group
    gwa_orient: dict[int, bool] = {}  # zero-area triangle -> orientation, once touched
    for comp in sorted(frontier):  # components are numbered in creation order
        if processed[comp]:
            continue
        processed[comp] = 1
        o = orient[comp]
        stack = [(c, -1) for c in reversed(frontier[comp])]
        while stack:
            c, info = stack.pop()
            if info < 0:  # a zero-area corner
                if c in gwa_group:
                    continue
                t = c // 3
                if gwa_orient.setdefault(t, o) != o:
                    continue
                gwa_group[c] = comp
                stack.extend(
                    zip(
                        reversed(adjacency.get(c, [])),
                        reversed(adjacency_info.get(c, [])),
                        strict=True,
                    )
                )
            else:  # a healthy corner of component ``info``
                if processed[info] or orient[info] != o:
                    continue
                processed[info] = 1  # absorbed into this group
                group_of_comp[info] = comp
                stack.extend((d, -1) for d in reversed(frontier.get(info, [])))
    healthy_corner = corner_comp >= 0
    corner_group[healthy_corner] = group_of_comp[corner_comp[healthy_corner]]
    if gwa_group:
        corners = np.fromiter(gwa_group.keys(), dtype=np.int64, count=len(gwa_group))
        groups = np.fromiter(gwa_group.values(), dtype=np.int64, count=len(gwa_group))
        corner_group[corners] = groups
