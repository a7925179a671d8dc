"""The vision benchmark runs on the capture and reports sane numbers (no speed asserted)."""

from __future__ import annotations

import argparse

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
    assert vision.run(parser.parse_args(["--file", "/nonexistent.log"])) == 1
    assert vision.run(parser.parse_args(["--repeat", "0"])) == 2
