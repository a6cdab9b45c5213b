"""Without an extra, what needs it says which one to install (checked by hiding it)."""

from __future__ import annotations

import builtins
import importlib.util
from pathlib import Path

import pytest

from stickslip.cli import main
from stickslip.exceptions import OptionalDependencyError, UnknownNameError
from stickslip.results.plot import pyplot
from stickslip.robot import Robot, catalog


@pytest.fixture
def no_erd(monkeypatch):
    monkeypatch.setattr(catalog, "have_erd", lambda: False)
    monkeypatch.setattr(catalog, "_locate_erd", lambda name: None)
    monkeypatch.setattr(catalog, "erd_robots", lambda: [])


def test_an_arm_of_example_robot_data_names_the_robots_extra(no_erd):
    with pytest.raises(UnknownNameError, match=r'ur5 or panda.*stickslip\[robots\]'):
        Robot.load("ur5")
    assert Robot.load("cai_song_2link").nv == 2  # the shipped robots need no extra


def test_robots_command_says_example_robot_data_is_missing(no_erd, capsys):
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    assert "cai_song_2link" in out and 'not installed (pip install "stickslip[robots]")' in out


def test_plotting_without_matplotlib_names_the_plot_extra(monkeypatch):
    real_import = builtins.__import__

    def hide_matplotlib(name, *args, **kwargs):
        if name.split(".")[0] == "matplotlib":
            raise ImportError(f"No module named {name!r}")
        return real_import(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", hide_matplotlib)
    with pytest.raises(OptionalDependencyError, match=r'pip install "stickslip\[plot\]"'):
        pyplot("Plotting a run")


def test_unknown_name_lists_each_choice_once():
    from stickslip.exceptions import unknown_message

    message = unknown_message("robot", "ur6", ["ur5", "panda", "ur5"])
    assert message.count("ur5") == 2  # the hint and the list, once each
    assert message.endswith("valid: panda, ur5")


def test_readme_quick_start_is_the_command_the_install_benchmark_times():
    """benchmarks/install.py --quick-start runs QUICK_START as written: the README must
    show that very command, so that the sizes and times it reports are the README's."""
    root = Path(__file__).resolve().parents[1]
    spec = importlib.util.spec_from_file_location("install_bench",
                                                  root / "benchmarks" / "install.py")
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    install = (root / "README.md").read_text(encoding="utf-8").split("## Install", 1)[1]
    assert f"```bash\n{bench.QUICK_START}\n```" in install.split("\n## ", 1)[0]


def test_every_subpackage_ships_in_the_wheel():
    """pyproject lists the wheel's packages by hand: a new subpackage left out of the list
    imports from a checkout (as the tests do) but not from `pip install .` (the cli
    package once did exactly that)."""
    from stickslip.results.io import tomllib

    root = Path(__file__).resolve().parents[1]
    listed = set(tomllib.loads((root / "pyproject.toml").read_text("utf-8"))
                 ["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(root).parts)
             for p in (root / "stickslip").rglob("__init__.py")}
    assert found - listed == set(), f"subpackages missing from pyproject.toml: {found - listed}"
