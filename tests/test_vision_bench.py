"""The vision benchmark runs on the capture and reports sane numbers (no speed asserted)."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from susano_ai.bench import vision
from susano_ai.commands import add_config_args


def test_vision_bench_reports_medians_and_percentiles(capsys: object) -> None:
    result = vision.run_vision_bench(repeat=1)
    assert result["packets"] == 1177 and result["rejected"] == 0
    for key in ("decode_track_us", "predict_us"):
        assert 0 < result[key]["median"] <= result[key]["p99"]
    parser = argparse.ArgumentParser()
    add_config_args(parser)
    vision.add_arguments(parser)
    assert vision.run(parser.parse_args(["--repeat", "1", "--json"])) == 0
    assert vision.run(parser.parse_args(["/nonexistent.log"])) == 1
    assert vision.run(parser.parse_args(["--repeat", "0"])) == 2


def test_vision_bench_capture_is_shipped_and_a_path_is_relative_to_the_current_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    # The default capture is package data; tests/data/ links to the same file.
    tests_copy = Path(__file__).resolve().parent / "data" / vision.CAPTURE.name
    assert vision.CAPTURE.is_file() and tests_copy.samefile(vision.CAPTURE)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "capture.log").write_bytes(vision.CAPTURE.read_bytes())
    parser = argparse.ArgumentParser()
    add_config_args(parser)
    vision.add_arguments(parser)
    assert vision.run(parser.parse_args(["capture.log", "--repeat", "1", "--json"])) == 0
    assert json.loads(capsys.readouterr().out)["file"] == "capture.log"
