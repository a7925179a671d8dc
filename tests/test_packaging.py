"""The wheel ships what the program reads: the profiles, field files and scenarios of config/ (as
``susano_ai.profiles``), the grSim capture, every module; and an installed wheel finds them from
any folder. Built offline from a copy of the sources (setuptools from the venv, no download)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
# What the build reads; copied so that the build's own files (build/, *.egg-info) stay out of
# the work tree.
SOURCES = ("pyproject.toml", "README.md", "susano_ai", "config")


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    src = tmp_path_factory.mktemp("src")
    for name in SOURCES:
        if (ROOT / name).is_dir():
            ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
            shutil.copytree(ROOT / name, src / name, ignore=ignore)
        else:
            shutil.copy2(ROOT / name, src / name)
    out = tmp_path_factory.mktemp("wheel")
    cmd = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation"]
    cmd += ["--no-index", "--disable-pip-version-check", "-w", str(out), str(src)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "license" not in done.stderr.lower(), done.stderr  # no TOML-table licence warning
    (built,) = out.glob("susano_ai-*.whl")
    return built


def _names(wheel: Path) -> set[str]:
    with zipfile.ZipFile(wheel) as zf:
        return set(zf.namelist())


def test_wheel_ships_the_profiles_fields_scenarios_and_capture(wheel: Path) -> None:
    names = _names(wheel)
    shipped = {
        f"susano_ai/profiles/{p.relative_to(ROOT / 'config')}"
        for p in ROOT.glob("config/**/*.toml")
    }
    for needed in ("default.toml", "match.toml", "sim.toml", "sim-slippery.toml"):
        assert f"susano_ai/profiles/{needed}" in shipped
    assert "susano_ai/profiles/fields/div-a-2026.toml" in shipped
    assert "susano_ai/profiles/scenarios/sim-default.toml" in shipped
    assert shipped <= names, sorted(shipped - names)
    assert "susano_ai/data/grsim-divA-static-5s.log" in names
    assert "susano_ai/py.typed" in names


def test_wheel_has_every_module(wheel: Path) -> None:
    # The packages are listed by hand in pyproject.toml: a new folder must be added there.
    modules = {p.relative_to(ROOT).as_posix() for p in ROOT.glob("susano_ai/**/*.py")}
    missing = modules - _names(wheel)
    assert not missing, f"add their packages to [tool.setuptools] packages: {sorted(missing)}"


def test_wheel_metadata_has_an_spdx_licence(wheel: Path) -> None:
    with zipfile.ZipFile(wheel) as zf:
        meta = zf.read("susano_ai-0.1.0.dist-info/METADATA").decode()
    assert "License-Expression: MIT" in meta.splitlines()


def test_unpacked_wheel_finds_its_files_from_any_folder(wheel: Path, tmp_path: Path) -> None:
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as zf:
        zf.extractall(site)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    script = (
        "import susano_ai, susano_ai.config as c, susano_ai.scenario as s\n"
        "from susano_ai.bench import vision\n"
        "print(susano_ai.__file__)\n"
        "print(c.load_config(['sim']).sources[-1])\n"
        "print(c.load_config(['match'], ['team.color=blue']).geometry.name)\n"
        "print(s.find_scenario('sim-default').source)\n"
        "print(vision.CAPTURE)\n"
    )
    env = {**os.environ, "PYTHONPATH": str(site)}  # before the editable install's finder
    done = subprocess.run(
        [sys.executable, "-c", script],
        cwd=elsewhere,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    module, sim, field, scenario, capture = done.stdout.splitlines()
    pkg = site / "susano_ai"
    assert module == str(pkg / "__init__.py")
    assert sim == str(pkg / "profiles" / "sim.toml")
    assert field == "div-a-2026"
    assert scenario == str(pkg / "profiles" / "scenarios" / "sim-default.toml")
    assert capture == str(pkg / "data" / "grsim-divA-static-5s.log")
