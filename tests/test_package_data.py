"""The package finds its templates and schema as package data, and pyproject.toml ships them."""

from __future__ import annotations

import tomllib
from pathlib import Path

import ftmodes
from ftmodes import config
from ftmodes.protocol import runner

PACKAGE = Path(ftmodes.__file__).resolve().parent
REPO = Path(__file__).resolve().parents[1]


def test_templates_and_schema_live_in_the_package():
    assert runner.TEMPLATE_DIR.resolve().is_relative_to(PACKAGE)
    assert config.SCHEMA_PATH.resolve().is_relative_to(PACKAGE)
    assert (runner.TEMPLATE_DIR / "shear.in").is_file() and config.SCHEMA_PATH.is_file()
    assert not (REPO / "workflow" / "templates").exists() and not (REPO / "workflow" / "schemas").exists()


def test_package_data_patterns_match_every_template_and_the_schema():
    patterns = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["ftmodes"]
    shipped = {p for pattern in patterns for p in PACKAGE.glob(pattern)}
    wanted = set(runner.TEMPLATE_DIR.glob("*.in")) | {config.SCHEMA_PATH}
    assert len(wanted) > 10 and wanted <= shipped
