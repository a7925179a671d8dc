"""The radio benchmark runs end to end (its numbers are reported, never asserted)."""

from __future__ import annotations

import argparse
import json

import pytest

from susano_ai.bench import radio


def test_radio_bench_reports_every_stage(capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    radio.add_arguments(parser)
    assert radio.run(parser.parse_args(["--ticks", "30", "--json"])) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert [m["api_mode"] for m in result["modes"]] == [1, 2]
    for mode in result["modes"]:
        assert mode["payload_bytes"] == 95
        for key in ("encode_us", "frame_us", "write_us", "total_us", "link_send_us"):
            assert mode[key]["median"] > 0


def test_radio_bench_refuses_zero_ticks() -> None:
    parser = argparse.ArgumentParser()
    radio.add_arguments(parser)
    assert radio.run(parser.parse_args(["--ticks", "0"])) == 2
