"""No illustrative hardware in production: the strut catalogue file is named, read, checked
against its JSON Schema and by the core at start-up, with a message naming file and reason."""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import jsonschema_rs
import pytest
from pydantic import ValidationError

from service.app import create_app
from service.settings import Settings

GENERIC = json.loads(
    (resources.files("gsfixator_core") / "data" / "generic_struts.json").read_text("utf-8")
)
SCHEMA = json.loads(
    (resources.files("gsfixator_core") / "data" / "strut_catalogue.schema.json").read_text("utf-8")
)


def _production(tmp_path: Path, **kwargs: object) -> Settings:
    return Settings(env="production", auth="on", data_dir=tmp_path, **kwargs)  # type: ignore[arg-type]


def test_the_shipped_catalogue_follows_the_documented_format() -> None:
    assert jsonschema_rs.validator_for(SCHEMA).is_valid(GENERIC)


def test_production_refuses_to_start_on_the_generic_catalogue(tmp_path: Path) -> None:
    with pytest.raises(ValueError) as info:
        create_app(_production(tmp_path))
    assert "GSFIXATOR_STRUT_CATALOGUE" in str(info.value)
    assert "illustrative" in str(info.value)


def test_production_starts_on_a_named_catalogue(tmp_path: Path) -> None:
    path = tmp_path / "struts.json"
    path.write_text(json.dumps({**GENERIC, "name": "hospital"}), encoding="utf-8")
    assert create_app(_production(tmp_path, strut_catalogue=path)).title == "gsfixator"


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        ("{not json", "is not JSON"),
        (json.dumps({"name": "x"}), "breaks the catalogue format"),
        (json.dumps({**GENERIC, "diameter_mm": "wide"}), "breaks the catalogue format"),
        (
            json.dumps(
                {
                    "name": "x",
                    "sizes": [
                        {
                            "name": "A",
                            "min_length_mm": 200,
                            "max_length_mm": 100,
                            "reading_offset_mm": 0,
                            "graduation_mm": 1,
                            "colour": "grey",
                        }
                    ],
                }
            ),
            "min_length_mm < max_length_mm",
        ),
    ],
)
def test_a_bad_catalogue_file_is_refused_naming_file_and_reason(
    tmp_path: Path, content: str, reason: str
) -> None:
    path = tmp_path / "struts.json"
    path.write_text(content, encoding="utf-8")
    with pytest.raises(ValidationError) as info:
        Settings(strut_catalogue=path, data_dir=tmp_path)
    assert str(path) in str(info.value) and reason in str(info.value)


def test_a_missing_catalogue_file_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ValidationError) as info:
        Settings(strut_catalogue=tmp_path / "absent.json", data_dir=tmp_path)
    assert "cannot be read" in str(info.value)


def test_serve_refuses_to_start_on_the_generic_catalogue_in_production(tmp_path: Path) -> None:
    import os
    import subprocess
    import sys

    result = subprocess.run(
        [sys.executable, "-m", "service.cli", "serve", "--port", "1"],
        env={
            **os.environ,
            "GSFIXATOR_ENV": "production",
            "GSFIXATOR_AUTH": "on",
            "GSFIXATOR_DATA_DIR": str(tmp_path),
        },
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode != 0
    assert "refusing to start" in result.stderr and "GSFIXATOR_STRUT_CATALOGUE" in result.stderr


RINGS = json.loads(
    (resources.files("gsfixator_core") / "data" / "generic_rings.json").read_text("utf-8")
)


def test_a_named_ring_catalogue_is_read_and_a_bad_one_refused(tmp_path: Path) -> None:
    good = tmp_path / "rings.json"
    good.write_text(json.dumps({**RINGS, "name": "hospital rings"}), encoding="utf-8")
    assert Settings(ring_catalogue=good, data_dir=tmp_path).ring_catalogue == good
    bad = tmp_path / "bad-rings.json"
    ring = {"name": "r", "joint_circle_diameter_mm": 150, "holes": [{"label": "1", "angle_deg": 0}]}
    bad.write_text(json.dumps({"name": "x", "rings": [ring]}), encoding="utf-8")
    with pytest.raises(ValidationError) as info:
        Settings(ring_catalogue=bad, data_dir=tmp_path)
    assert "GSFIXATOR_RING_CATALOGUE" in str(info.value) and "breaks the catalogue format" in str(
        info.value
    )
