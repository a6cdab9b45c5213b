"""Progress lines: shown on a terminal, quiet with --quiet or when stderr is not one."""

from __future__ import annotations

import io

from stickslip.paper.runs import Variant, case_data, run_variants
from stickslip.progress import Progress, wanted


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_wanted_only_on_a_terminal_and_not_quiet():
    assert wanted(stream=_Terminal())
    assert not wanted(quiet=True, stream=_Terminal())
    assert not wanted(stream=io.StringIO())  # a pipe or a log file


def test_plain_line_names_the_last_item():
    stream = io.StringIO()
    with Progress(2, "paper case1", "run", bar="plain", stream=stream) as bar:
        bar.update(note="with_compensator")
        bar.update(failed=True, note="without_compensator")
    last = stream.getvalue().splitlines()[-1]
    assert last.startswith("paper case1: 2/2 runs, 1 failed, last: without_compensator")


def test_paper_runs_count_on_stderr(capsys):
    short = {"simulation.duration": 0.05}
    variants = [Variant("a", "a", short), Variant("b", "b", {**short, "controller.kp": 30.0})]
    runs = run_variants(case_data("case1"), variants, workers=1, progress=True, label="paper x")
    assert list(runs) == ["a", "b"]
    err = capsys.readouterr().err
    assert "paper x" in err and "2/2" in err
    run_variants(case_data("case1"), variants, workers=1, progress=False)
    assert "paper x" not in capsys.readouterr().err
