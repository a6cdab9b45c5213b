"""`stickslip paper`: the reproductions meet the bars the paper's theory sets."""

from __future__ import annotations

import json

import numpy as np

from stickslip.cli import main
from stickslip.paper.case1 import run_case1


def test_case1_meets_theorem_1_and_the_dead_band(tmp_path):
    summary = run_case1(tmp_path, figures=True)
    q_max = np.array(summary["q_max"])
    np.testing.assert_allclose(q_max, [1.966e-8, 2.165e-8], rtol=1e-3)  # Eq. (8), Tables II-III
    runs = summary["runs"]
    assert set(runs) == {"with_compensator", "without_compensator", "karnopp_with_compensator",
                         "karnopp_without_compensator"}
    assert np.all(np.abs(runs["with_compensator"]["final_error"]) <= q_max)
    assert runs["with_compensator"]["stuck_at_end"] == [True, True]
    dead_band = np.array([1.0 / 41.9, 0.75 / 40.1])
    without = np.abs(runs["without_compensator"]["final_error"])
    assert np.all(np.abs(without - dead_band) <= 0.1 * dead_band)
    for n in range(6, 14):
        assert (tmp_path / f"fig{n:02d}.png").stat().st_size > 10_000
    for name in runs:
        assert (tmp_path / f"{name}.npz").is_file()
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk["runs"]["with_compensator"]["method"] == "event"
    assert on_disk["runs"]["karnopp_with_compensator"]["method"] == "karnopp"


def test_paper_command_without_figures(tmp_path, capsys, monkeypatch):
    import stickslip.paper as paper

    # The command's plumbing, with cheaper Karnopp runs than the bars above need.
    monkeypatch.setitem(paper.CASES, "case1",
                        lambda out, **kw: run_case1(out, karnopp_dt=1e-3, **kw))
    assert main(["paper", "case1", "--out", str(tmp_path), "--no-figures", "--workers", "1"]) == 0
    assert "with_compensator" in capsys.readouterr().out
    assert not list(tmp_path.glob("fig*.png"))
