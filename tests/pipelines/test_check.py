"""``envtool.check`` (the pipeline) is what ``envtool check`` runs: the same report."""

from __future__ import annotations

import json

import numpy as np
import pytest
from _make import normal_map, smooth_cube, smooth_latlong
from click.testing import CliRunner

import envtool
from envtool.cli.main import cli
from envtool.errors import ParameterError
from envtool.io.cubes import write_cube
from envtool.io.images import write_image


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "a").mkdir()
    write_cube(tmp_path / "a" / "sky_{face}.exr", smooth_cube(8))
    write_image(tmp_path / "a" / "pano.exr", smooth_latlong(8))
    write_image(tmp_path / "a" / "rock_n.png", normal_map(), colorspace="data")
    write_image(tmp_path / "a" / "albedo.png", np.full((8, 8, 3), 0.3, np.float32))
    return "a"


def test_api_report_is_the_cli_json(folder):
    report = envtool.check([folder])
    cli_json = json.loads(CliRunner().invoke(cli, ["check", folder, "--json"]).stdout)
    assert report.as_dict() == cli_json
    assert report.passed is True and report.summary["assets"] == 4
    assert {a.kind for a in report.assets} == {"cube", "latlong", "normal", ""}
    assert json.loads(report.to_json()) == cli_json


def test_one_path_and_keyword_only_options(folder):
    assert envtool.check(folder).as_dict() == envtool.check([folder]).as_dict()
    with pytest.raises(TypeError):
        envtool.check([folder], None)  # options are keyword-only


def test_parameter_errors_are_value_errors(folder):
    for kwargs in ({"threshold": 0}, {"layout": "dice"}, {"normal_convention": "up"}):
        with pytest.raises(ValueError):
            envtool.check([folder], **kwargs)
    with pytest.raises(ParameterError, match="no such file"):
        envtool.check(["missing"])


def test_junit_from_the_api(folder):
    report = envtool.check([folder], junit="r.xml")
    with open("r.xml", encoding="utf-8") as f:
        assert f.read() == report.format_junit()
