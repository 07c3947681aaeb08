"""The repository's LICENSE and CITATION.cff agree with pyproject.toml and cite the paper."""

from __future__ import annotations

from pathlib import Path

import yaml  # PyYAML: with dask, in the test extras

from swmr.scenario_file import tomllib

ROOT = Path(__file__).resolve().parents[1]


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]


def test_the_license_file_is_the_license_pyproject_declares():
    assert _pyproject()["license"] == "BSD-3-Clause"
    text = (ROOT / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("BSD 3-Clause License\n")
    assert "Neither the name of the copyright holder nor the names of its" in text  # the third clause


def test_the_citation_file_cites_swmr_and_the_paper():
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text(encoding="utf-8"))
    project = _pyproject()
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software"
    assert cff["version"] == project["version"] and cff["license"] == project["license"]
    paper = cff["preferred-citation"]
    assert [a["family-names"] for a in paper["authors"]] == ["Alipour", "Moosavian", "Bahramzadeh"]
    assert paper["year"] == 2008 and paper["volume"] == 23 and paper["issue"] == 4
    assert paper["doi"] == "10.2316/Journal.206.2008.4.206-3183"
    assert paper["doi"] in (ROOT / "README.md").read_text(encoding="utf-8")  # the README cites the same paper
