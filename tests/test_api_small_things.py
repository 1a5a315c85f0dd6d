"""What a user checks first: LICENSE, CITATION.cff, `exowalk config schema`."""

import json
import re
import tomllib
from pathlib import Path

import pytest

from exowalk.cli import main
from exowalk.config import ExowalkConfig

ROOT = Path(__file__).resolve().parents[1]
PAPER = "Divergent Component of Motion Planning and Adaptive Repetitive Control for Wearable Walking Exoskeletons"


def test_license_is_mit_as_pyproject_says():
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License") and "the exowalk developers" in text
    assert tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["license"] == "MIT"


def test_citation_cites_the_paper_by_its_title():
    cff = (ROOT / "CITATION.cff").read_text()
    assert cff.startswith("cff-version: 1.2.0")
    m = re.search(r"^preferred-citation:\n(?:  .*\n)*?  title: \"([^\"]+)\"", cff, re.M)
    assert m and m.group(1) == PAPER
    assert PAPER in " ".join((ROOT / "README.md").read_text().split())  # the README names the same paper
    assert re.search(r"^version: (\S+)", cff, re.M).group(1) == __import__("exowalk").__version__


@pytest.fixture(scope="module")
def schema():
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), pytest.raises(SystemExit) as e:
        main(["config", "schema"])
    assert e.value.code == 0
    return json.loads(buf.getvalue())


def test_schema_is_valid_and_accepts_the_configs_we_ship(schema):
    jsonschema = pytest.importorskip("jsonschema")
    V = jsonschema.Draft202012Validator
    V.check_schema(schema)
    v = V(schema)
    assert set(schema["properties"]) == set(ExowalkConfig.model_fields)
    v.validate(ExowalkConfig().model_dump(mode="json", exclude_none=True))
    for toml in sorted((ROOT / "examples").rglob("*.toml")):
        v.validate(tomllib.loads(toml.read_text()))


def test_schema_refuses_what_load_config_refuses(schema):
    jsonschema = pytest.importorskip("jsonschema")
    v = jsonschema.Draft202012Validator(schema)
    assert not v.is_valid({"gait": {"stepp": {}}})  # unknown key
    assert not v.is_valid({"gait": {"step": {"T_S": "long"}}})  # not a number
    assert not v.is_valid({"plant": {"integrator": "leapfrog"}})  # not one of the choices


def test_schema_out_file(tmp_path, schema):
    out = tmp_path / "exowalk.schema.json"
    with pytest.raises(SystemExit) as e:
        main(["config", "schema", "--out", str(out)])
    assert e.value.code == 0 and json.loads(out.read_text()) == schema
