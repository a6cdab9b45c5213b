"""Identification on a real Franka Emika Panda log (Gaz et al. 2019, ../shared/data)."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import numpy as np

from stickslip.cli import main
from stickslip.identification.friction_fit import BASELINE
from stickslip.identification.pipeline import identify
from stickslip.identification.report import report_dict
from stickslip.robot import Robot

LOG = (Path(__file__).resolve().parents[2] / "shared" / "data" / "panda-gaz2019"
       / "exciting_traj_1_first12s.csv")


def _identify(**kwargs):
    assert LOG.is_file(), f"the Panda log is missing: {LOG}"  # fail, never skip
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return identify(LOG, "panda", **kwargs)


def test_friction_on_the_urdf_residual_beats_coulomb_viscous_or_says_why():
    res = _identify(inertia="urdf")
    report = report_dict(res)
    assert res.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    for name, joint in report["joints"].items():
        best = joint["models"][joint["winner"]]["holdout_rms"]
        assert best <= joint["models"][BASELINE]["holdout_rms"], name
        assert joint["beats_coulomb_viscous"] or "why_not" in joint, name
    # the hold-out part is later than every sample fitted
    assert report["log"]["holdout_time"][0] > report["log"]["fit_time"][1]


def test_whole_arm_identification_and_designed_regulator(tmp_path):
    out = tmp_path / "ident"
    assert LOG.is_file(), f"the Panda log is missing: {LOG}"
    code = main(["identify", str(LOG), "--out", str(out), "--robot", "panda", "--inertia",
                 "identify", "--design", "regulator", "--models", "coulomb_viscous",
                 "exponential", "--no-figures"])
    assert code == 0
    report = json.loads((out / "report.json").read_text())
    whole = report["whole_arm"]
    assert whole["holdout_rms"] <= 0.6
    assert whole["holdout_rms"] <= whole["urdf_baseline_rms"] / 3.0
    assert report["rigid_body"]["all_consistent"]
    for body in report["rigid_body"]["bodies"].values():
        assert body["mass"] > 0 and min(body["inertia_eigenvalues"]) > 0
    # the identified URDF loads into the identified model
    robot = Robot.from_urdf(out / "identified.urdf")
    assert robot.nv == 7
    # the designed regulator ends within its requested q_max under the identified friction
    assert main(["run", str(out / "scenario.toml"), "--out", str(tmp_path / "run"),
                 "--quiet"]) == 0
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert all(summary["regulator"]["within_q_max"])
    assert np.all(np.abs(summary["final_error"]) <= summary["regulator"]["q_max"])
