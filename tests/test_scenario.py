"""Scenario files and ``stickslip run``: valid files run, broken ones fail clearly."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from stickslip import Scenario, StickslipError, Trajectory
from stickslip.cli import main
from stickslip.exceptions import ParameterError, ScenarioError

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

SPRING = """
[robot]
name = "slider_1dof"

[friction]
model = "coulomb"
a = 0.1

[controller]
type = "pd"
kp = 1.0
kv = 0.0

[initial]
q = [1.05]

[simulation]
duration = 20.0
"""


def write(tmp_path: Path, text: str, name: str = "s.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_example_scenarios_load():
    for path in sorted(EXAMPLES.glob("*.toml")):
        Scenario.from_toml(path)


def test_run_from_python_matches_analytic(tmp_path):
    traj = Scenario.from_toml(write(tmp_path, SPRING)).run()
    assert isinstance(traj, Trajectory)
    assert abs(traj.q[-1, 0] + 0.05) < 1e-7 and traj.stuck[-1, 0]


def test_run_overrides_and_with_values(tmp_path):
    scenario = Scenario.from_toml(write(tmp_path, SPRING))
    assert scenario.run(method="timestep", dt=1e-3).method == "timestep"
    stiffer = scenario.with_values({"controller.kp": 4.0})
    assert stiffer.controller.p.kp == 4.0 and scenario.controller.p.kp == 1.0


def test_cli_run_writes_outputs(tmp_path):
    path = write(tmp_path, SPRING)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--quiet"]) == 0
    summary = json.loads((out / "summary.json").read_text())
    for key in ("final_q", "final_v", "final_error", "stuck_at_end", "stick_time", "method",
                "steps", "wall_time_s"):
        assert key in summary
    assert summary["stuck_at_end"] == [True]
    assert summary["stick_time"][0] == pytest.approx(5 * np.pi, abs=1e-4)
    assert (out / "scenario.toml").read_text() == path.read_text()
    traj = Trajectory.load(out / "trajectory.npz")
    assert traj.q.shape == (len(traj.t), 1)


def test_cli_set_overrides(tmp_path):
    out = tmp_path / "out"
    code = main(["run", str(write(tmp_path, SPRING)), "--out", str(out), "--quiet",
                 "--set", 'simulation.method="timestep"', "--set", "simulation.dt=1e-3"])
    assert code == 0
    assert json.loads((out / "summary.json").read_text())["method"] == "timestep"


def test_run_from_an_unrelated_folder(tmp_path):
    """The robots/ stems resolve wherever the command runs."""
    import os

    import stickslip

    path = write(tmp_path, SPRING)
    env = dict(os.environ)  # find this stickslip, installed or not, but not via the cwd
    env["PYTHONPATH"] = str(Path(stickslip.__file__).resolve().parent.parent)
    result = subprocess.run([sys.executable, "-m", "stickslip", "run", str(path), "--out",
                             str(tmp_path / "o")], cwd=tmp_path, capture_output=True, text=True,
                            env=env)
    assert result.returncode == 0, result.stderr
    assert (tmp_path / "o" / "summary.json").is_file()


BROKEN = {
    "unknown model": (SPRING.replace('model = "coulomb"', 'model = "colomb"'),
                      "unknown friction model 'colomb' (did you mean 'coulomb'?)"),
    "negative tau_max": (SPRING.replace("a = 0.1", "a = 0.1\ntau_max = -1.0"),
                         "'tau_max' must be >= 0"),
    "wrong list length": (SPRING.replace("q = [1.05]", "q = [1.05, 0.0]"),
                          "2 values but the robot has nv = 1 joints (slide)"),
    "missing urdf": (SPRING.replace('name = "slider_1dof"', 'urdf = "missing.urdf"'),
                     "URDF file not found"),
    "malformed toml": (SPRING.replace("kp = 1.0", "kp = = 1.0"), "malformed TOML"),
    "nan initial state": (SPRING.replace("q = [1.05]", "q = [nan]"), "'q' must be finite"),
    "negative gain": (SPRING.replace("kp = 1.0", "kp = -1.0"), "'kp' must be >= 0"),
    "misspelled key": (SPRING.replace("duration", "duratoin"),
                       "unknown key in [simulation] 'duratoin' (did you mean 'duration'?)"),
    "unknown table": (SPRING + "\n[frictoin]\nmodel = 'none'\n", "did you mean '[friction]'"),
    "unknown robot": (SPRING.replace("slider_1dof", "slider_2dof"), "slider_1dof"),
    "both urdf and name": (SPRING.replace('name = "slider_1dof"',
                                          'name = "slider_1dof"\nurdf = "x.urdf"'),
                           "exactly one of 'urdf'"),
    "broken urdf": (SPRING.replace('name = "slider_1dof"', 'urdf = "bad.urdf"'),
                    "bad.urdf: not valid XML"),
    "unknown controller": (SPRING.replace('type = "pd"', 'type = "pdd"'),
                           "unknown controller type 'pdd' (did you mean 'pd'?); valid: "),
}
BROKEN_URDF = "<robot name='x'><link name='a'>"


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_broken_scenarios_fail_clearly(tmp_path, case, capsys):
    text, message = BROKEN[case]
    write(tmp_path, BROKEN_URDF, "bad.urdf")
    path = write(tmp_path, text)
    with pytest.raises(StickslipError) as info:
        Scenario.from_toml(path)
    assert message in str(info.value)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err and message in err
    assert not (out / "summary.json").exists()


def test_broken_urdf_reports_the_parser(tmp_path):
    write(tmp_path, BROKEN_URDF, "bad.urdf")
    path = write(tmp_path, SPRING.replace('name = "slider_1dof"', 'urdf = "bad.urdf"'))
    with pytest.raises(StickslipError, match="bad.urdf: not valid XML"):
        Scenario.from_toml(path)


def test_malformed_toml_names_the_line(tmp_path):
    with pytest.raises(ScenarioError, match="line 11"):
        Scenario.from_toml(write(tmp_path, SPRING.replace("kp = 1.0", "kp = = 1.0")))


def test_diverging_run_exits_1_and_keeps_partial_trajectory(tmp_path, capsys):
    # dt sqrt(kp) = 2.2 > 2: semi-implicit Euler is unstable and grows ~2x a step.
    text = SPRING.replace("kp = 1.0", "kp = 5e4").replace(
        "duration = 20.0", 'duration = 1.0\nmethod = "timestep"\ndt = 0.01\nmax_velocity = 1e6')
    out = tmp_path / "out"
    assert main(["run", str(write(tmp_path, text)), "--out", str(out)]) == 1
    assert "diverged at t =" in capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["success"] is False and summary["failed_at"] is not None
    assert len(Trajectory.load(out / "trajectory.npz")) > 1


def test_nominal_masses_give_the_controller_another_model(tmp_path):
    text = SPRING.replace('name = "slider_1dof"', 'name = "cai_song_2link"').replace(
        'type = "pd"', 'type = "pd_gravity"\nnominal_masses = [6.0, 3.0]').replace(
        "q = [1.05]", "q = [0.0, 0.0]")
    scenario = Scenario.from_toml(write(tmp_path, text))
    np.testing.assert_allclose(scenario.controller.model.joint_masses, [6.0, 3.0])
    np.testing.assert_allclose(scenario.robot.joint_masses, [4.0, 2.0])


def test_parameter_error_is_a_value_error():
    assert issubclass(ParameterError, ValueError)
