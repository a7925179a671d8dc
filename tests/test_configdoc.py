"""docs/configuration.md is generated from the settings and must match them; the effective
configuration prints as TOML that loads back to the same configuration."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from susano_ai.config import CONFIG_DIR, Config, load_config
from susano_ai.configdoc import render_doc, to_toml

ROOT = Path(__file__).resolve().parents[1]


def test_configuration_reference_is_fresh() -> None:
    committed = (ROOT / "docs" / "configuration.md").read_text()
    assert committed == render_doc(), (
        "docs/configuration.md is stale: run .venv/bin/susano-ai config --doc > "
        "docs/configuration.md"
    )


def test_every_key_is_in_the_reference() -> None:
    doc = render_doc()
    for section in dataclasses.fields(Config):
        if section.name in ("geometry", "sources"):
            continue
        cfg = load_config([CONFIG_DIR / "sim.toml"])
        for key in dataclasses.fields(getattr(cfg, section.name)):
            assert f"`{section.name}.{key.name}`" in doc


def test_printed_config_loads_back(tmp_path: Path) -> None:
    cfg = load_config([CONFIG_DIR / "sim.toml"], ["vision.port=10020", "team.robot_ids=[1, 2]"])
    printed = tmp_path / "printed.toml"
    printed.write_text(to_toml(cfg))
    again = load_config([printed])
    assert dataclasses.replace(again, sources=()) == dataclasses.replace(cfg, sources=())
