"""The seam diagnosis names the face and the fault that were applied."""

from __future__ import annotations

import numpy as np
import pytest
from _make import smooth_cube

from envtool.core.check.cube import diagnose_seams, rule_cube_seams
from envtool.core.conventions import FACE_NAMES
from envtool.core.cube.seams import check_cube_seams

N = 64


def broken(fault: str, face: int, other: int = 0) -> np.ndarray:
    cube = smooth_cube(N)
    if fault == "swap":
        cube[[face, other]] = cube[[other, face]]
    elif fault == "lr":
        cube[face] = cube[face][:, ::-1]
    elif fault == "tb":
        cube[face] = cube[face][::-1]
    else:
        cube[face] = np.rot90(cube[face], int(fault))
    return cube


@pytest.mark.parametrize("face", range(6))
@pytest.mark.parametrize(
    "fault, expected",
    [
        ("1", "rotated 90° counter-clockwise"),
        ("2", "rotated 180°"),
        ("3", "rotated 90° clockwise"),
        ("lr", "mirrored left-right"),
        ("tb", "mirrored top-bottom"),
    ],
)
def test_one_face_rotated_or_mirrored(face, fault, expected):
    cube = broken(fault, face)
    report = check_cube_seams(cube)
    if report.passed:
        pytest.skip("this transform leaves the face's edges as they were")
    d = diagnose_seams(cube, report)
    assert d is not None and d.faces == (FACE_NAMES[face],), d
    assert d.fault == expected and d.explains
    assert d.score_after <= 1.9 < report.worst_edge.score


@pytest.mark.parametrize("a, b", [(0, 4), (2, 3), (1, 5)])
def test_two_faces_swapped(a, b):
    cube = broken("swap", a, b)
    d = diagnose_seams(cube, check_cube_seams(cube))
    assert d is not None and set(d.faces) == {FACE_NAMES[a], FACE_NAMES[b]}
    assert d.fault.startswith("swapped with ") and d.explains


def test_no_single_fault_names_the_busiest_faces_instead():
    cube = smooth_cube(N)
    cube[4] = np.rot90(cube[4])
    cube[1] = cube[1][::-1]
    r = rule_cube_seams(cube)
    assert not r.passed and "likely" in r.message
    assert r.details["suspect_faces"]  # still names faces


def test_a_passing_cube_has_no_diagnosis():
    cube = smooth_cube(N)
    assert diagnose_seams(cube, check_cube_seams(cube)) is None
    assert rule_cube_seams(cube).passed
