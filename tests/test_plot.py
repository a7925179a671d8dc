"""``susano-ai plot``: PNGs from finished and torn recordings, clear errors for bad input."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from susano_ai.cli import main
from susano_ai.commands.plot import collect, lateness_summary
from susano_ai.config import load_field_profile
from susano_ai.plotting import PAPER_STYLE, PITCH_STYLE, FieldStyle, draw_field
from susano_ai.recording.writer import Recorder

sys.path.insert(0, str(Path(__file__).parent))
from test_recording import make_tick, rec_settings, write_recording

PNG = b"\x89PNG\r\n\x1a\n"


def _pngs(out: Path, stem: str) -> list[Path]:
    return [out / f"{stem}-{kind}.png" for kind in ("field", "speed", "lateness")]


def test_plot_writes_three_pngs(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "run.mcap"
    write_recording(path, 80, chunk_every=20)
    out = tmp_path / "plots"
    assert main(["plot", str(path), "--out", str(out), "--dpi", "40"]) == 0
    for png in _pngs(out, "run"):
        assert png.read_bytes()[:8] == PNG and png.stat().st_size > 2000
    text = capsys.readouterr().out
    assert "finished; 80 ticks" in text and "lateness p50 1 us" in text


def test_plot_reads_a_torn_recording(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "full.mcap"
    write_recording(path, 80, chunk_every=20)
    data = path.read_bytes()
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(data[: len(data) * 3 // 4])
    assert main(["plot", str(torn), "--dpi", "40"]) == 0  # default: beside the recording
    assert all(p.is_file() for p in _pngs(tmp_path, "torn"))
    assert "unfinished" in capsys.readouterr().out


def test_plot_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["plot", str(tmp_path / "missing.mcap")]) == 2
    assert "cannot open" in capsys.readouterr().err
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not mcap at all")
    assert main(["plot", str(junk)]) == 2
    capsys.readouterr()
    league = tmp_path / "match.log"
    league.write_bytes(b"SSL_LOG_FILE" + (1).to_bytes(4, "big"))
    assert main(["plot", str(league)]) == 2
    assert "is an SSL league log: replay it into a recording first" in capsys.readouterr().err
    empty = tmp_path / "empty.mcap"
    rec = Recorder(empty, rec_settings(tmp_path))
    rec.start()
    rec.close()
    assert main(["plot", str(empty)]) == 1
    assert "no ticks" in capsys.readouterr().err


def test_collect_gathers_series_per_robot() -> None:
    data = collect(make_tick(i) for i in range(10))
    assert data.ticks == 10 and sorted(data.own) == list(range(6))
    assert len(data.own[0].x) == 10 and data.own[0].x[1] - data.own[0].x[0] == 10.0
    assert len(data.decisions[0].ttp) == 10 and data.decisions[1].ttp == []  # NaN TTPs skipped
    assert data.decisions[0].targets == [(3000.0, -2000.0)]
    assert lateness_summary(data.lateness_us) == {"p50": 1.0, "p99": 1.0, "max": 1.0}
    assert lateness_summary([]) == {"p50": 0.0, "p99": 0.0, "max": 0.0}


def _shapes(style: FieldStyle) -> tuple[list[tuple[str, list[list[float]]]], list[str]]:
    """What ``draw_field`` puts on an axes: each artist's kind and points (data coordinates),
    and the legend labels."""
    from matplotlib.figure import Figure

    ax = Figure().add_subplot()
    draw_field(ax, load_field_profile("div-a-2026"), style)
    shapes = [("line", np.asarray(ln.get_xydata()).round(6).tolist()) for ln in ax.lines]
    for p in ax.patches:
        pts = p.get_patch_transform().transform(p.get_path().vertices)
        shapes.append((type(p).__name__, pts.round(6).tolist()))
    return shapes, ax.get_legend_handles_labels()[1]


def test_one_field_drawing_in_two_styles() -> None:
    """``bench planner --plot`` and ``plot`` draw the same field: the lines, circle, areas and
    goals coincide; the styles differ in colours, the ground (a patch on the pitch, the axes'
    face on the paper style, which outlines the outer area instead) and the area's legend entry."""
    paper, paper_labels = _shapes(PAPER_STYLE)
    pitch, pitch_labels = _shapes(PITCH_STYLE)
    outer = load_field_profile("div-a-2026").outer_area()
    box = [[outer.x_min, outer.y_min], [outer.x_max, outer.y_min], [outer.x_max, outer.y_max]]
    assert [s for s in paper if s[1][:3] != box] == [s for s in pitch if s[1][:3] != box]
    # lines: halfway, 2 goals; patches: outer area, playing area, centre circle, 2 areas
    assert len(paper) == len(pitch) == 8
    assert paper_labels == ["own area"] and pitch_labels == []
