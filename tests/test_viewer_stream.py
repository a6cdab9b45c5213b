"""Streaming to a real MeshCat server on 127.0.0.1, listened to as a browser would.

Every server here is started by the test (ports chosen by MeshCat) and stopped by it.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.request
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from _viewer_support import WebSocketListener

from stickslip import Scenario
from stickslip.cli import main
from stickslip.exceptions import ViewerError
from stickslip.visualization import MeshcatServer, MeshcatViewer, ViewerWarning

ROOT = Path(__file__).resolve().parent.parent
UR5 = ROOT / "examples" / "ur5_stick_slip.toml"
TWO_LINK = ROOT / "examples" / "two_link_pd_gravity.toml"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _transforms(listener, path: str) -> list[np.ndarray]:
    return [np.array(m["matrix"]).reshape(4, 4).T for m in listener.of_type("set_transform")
            if m["path"] == "/meshcat/" + path]


@pytest.fixture
def ur5_scenario() -> Scenario:
    return Scenario.from_toml(UR5).with_values({"simulation.duration": 1.0})


def test_streamed_frames_reach_the_browser(ur5_scenario):
    plain = ur5_scenario.run()
    with MeshcatViewer(fps=20, rate=0, timeout=30) as viewer:
        listener = WebSocketListener(viewer.url)
        try:
            traj = ur5_scenario.run(observers=[viewer])
            assert listener.wait_for(lambda ls: ls.of_type("set_animation"))
        finally:
            listener.close()
        assert viewer.error is None
        scene = viewer._scene
    # the viewer only watched: the simulation is the same
    np.testing.assert_array_equal(traj.q, plain.q)
    np.testing.assert_array_equal(traj.stuck, plain.stuck)
    assert viewer.stats["frames"] == 21  # t = 0, 0.05, ..., 1.0
    model, data = scene.model, scene.model.createData()
    for jid, path in enumerate(scene.body_paths, start=1):
        got = _transforms(listener, path)
        assert len(got) == 1 + 21  # the pose drawn at start, then one per frame
        for q, T in ((traj.q[0], got[1]), (traj.q[-1], got[-1])):
            pin.forwardKinematics(model, data, q)
            np.testing.assert_allclose(T, data.oMi[jid].homogeneous, atol=1e-12)
    shown = {m["path"]: m["value"] for m in listener.of_type("set_property")
             if m["property"] == "visible" and m["path"].endswith("/stuck")}
    assert [shown["/meshcat/" + p] for p in scene.marker_paths] == traj.stuck[-1].tolist()
    assert traj.stuck[-1].any() and not traj.stuck[0].all()  # something to show
    (anim,) = listener.of_type("set_animation")
    assert {a["path"] for a in anim["animations"]} >= {"/meshcat/" + p for p in scene.body_paths}
    assert not viewer.server.running  # closed with the viewer


def test_pacing_holds_the_stream_to_the_given_rate():
    """Samples handed over as fast as they come are held back to the given rate.

    The samples (0.4 s of them, one per millisecond) are handed to the observer directly,
    so that the check does not depend on how fast a simulation runs on a loaded machine.
    """
    robot = Scenario.from_toml(TWO_LINK).robot
    q, stuck = np.zeros(robot.nq), np.zeros(robot.nv, dtype=bool)

    def stream(viewer) -> float:
        viewer.on_start(robot, None)
        start = time.perf_counter()
        for t in np.arange(401) * 1e-3:
            viewer.on_sample(float(t), q, q, stuck)
        return time.perf_counter() - start

    with MeshcatViewer(fps=25, rate=1.0, replay=False, timeout=30) as viewer:
        real_time = stream(viewer)
        assert viewer.stats["sleep_time_s"] > 0 and viewer.stats["frames"] == 11
        viewer.rate = 4.0
        fast = stream(viewer)
        viewer.rate = 0.0
        stream(viewer)
        assert viewer.stats["sleep_time_s"] == 0 and viewer.error is None
    assert real_time >= 0.4 * 0.95  # simulated 0.4 s shown over at least 0.4 s of wall time
    assert fast >= 0.1 * 0.95


def test_a_viewer_that_dies_mid_run_leaves_the_run_alone():
    scenario = Scenario.from_toml(TWO_LINK).with_values({"simulation.duration": 0.5})
    plain = scenario.run()

    class Killer:  # takes the server down a fifth of the way in
        def __init__(self, viewer):
            self.viewer = viewer

        def on_sample(self, t, q, v, stuck):
            if t >= 0.1 and self.viewer.server.running:
                self.viewer.server.process.kill()
                self.viewer.server.process.wait()

    viewer = MeshcatViewer(fps=50, rate=0, timeout=60)
    with pytest.warns(ViewerWarning, match="MeshCat server exited"):
        traj = scenario.run(observers=[viewer, Killer(viewer)])
    start = time.monotonic()
    viewer.close()  # does not wait out the (60 s) timeout for a server known to be gone
    assert time.monotonic() - start < 30
    assert traj.success
    np.testing.assert_array_equal(traj.q, plain.q)
    assert "exited" in viewer.error
    assert 5 <= viewer.stats["frames"] <= 7


def test_commands_sent_just_before_closing_still_reach_the_browser():
    # The socket drops what is still queued when it closes; close() must wait for it.
    import meshcat

    from stickslip.visualization.connection import Connection

    with MeshcatServer(timeout=30) as server:
        listener = WebSocketListener(server.web_url)
        try:
            for round_ in range(5):
                connection = Connection(server.zmq_url, timeout=20)
                probe = meshcat.Visualizer(window=connection)["probe"][str(round_)]
                for i in range(200):
                    probe.set_property("value", float(i))
                connection.close()
                assert connection.closed
            assert listener.wait_for(lambda ls: len(ls.of_type("set_property")) == 1000)
        finally:
            listener.close()


def test_the_live_viewer_frames_the_robot_as_the_export_does():
    """`view` and `run --meshcat` aim the camera as `view --html` does: at the middle of
    the raised UR5, the scene moved by minus that point, the camera at the same offset."""
    import umsgpack
    from _viewer_support import still

    from stickslip import Robot
    from stickslip.visualization import record_playback
    from stickslip.visualization.scene import CAMERA_NODE, SHIFTED_NODES

    def framing_commands(messages):
        return [m for m in messages if m["path"] in SHIFTED_NODES
                or (m["path"] == CAMERA_NODE and m["property"] == "position")]

    ur5 = Robot.load("ur5")
    traj = still(ur5, [0.0, -np.pi / 2, 0.0, -np.pi / 2, 0.0, 0.0])
    exported = framing_commands(umsgpack.unpackb(m) for m in
                                record_playback(ur5, traj).messages)
    assert exported[-1]["path"] == CAMERA_NODE and exported[0]["matrix"][14] < -0.4  # ~0.5 m down
    with MeshcatViewer(timeout=30) as viewer:
        listener = WebSocketListener(viewer.url)
        try:
            viewer.play(traj, ur5)
            assert listener.wait_for(lambda ls: ls.of_type("set_animation"), timeout=60)
            live = framing_commands(m for m in listener.messages
                                    if m["type"] in ("set_transform", "set_property"))
        finally:
            listener.close()
    assert live == exported  # drawn at the first pose, then framed over the motion


def test_no_server_at_the_address_fails_within_the_timeout():
    start = time.perf_counter()
    with pytest.raises(ViewerError, match="did not answer within 0.5 s"):
        MeshcatViewer(f"tcp://127.0.0.1:{_free_port()}", timeout=0.5)
    assert time.perf_counter() - start < 30  # it gives up: no hang (a bound loose for load)


def test_cli_run_without_a_viewer_still_completes(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr("stickslip.cli.viewer.VIEWER_TIMEOUT", 0.5)
    out = tmp_path / "run"
    assert main(["run", str(TWO_LINK), "--out", str(out), "--set", "simulation.duration=0.2",
                 "--zmq-url", f"tcp://127.0.0.1:{_free_port()}"]) == 0
    err = capsys.readouterr().err
    assert "MeshCat viewer could not start" in err and "running without it" in err
    assert (out / "summary.json").is_file()


def test_cli_streams_to_a_given_server_then_view_replays_there(tmp_path, capsys):
    out = tmp_path / "run"
    with MeshcatServer(timeout=30) as server:
        listener = WebSocketListener(server.web_url)
        try:
            assert main(["run", str(TWO_LINK), "--out", str(out), "--zmq-url", server.zmq_url,
                         "--rate", "0", "--fps", "10", "--set", "simulation.duration=0.3"]) == 0
            printed = capsys.readouterr().out
            assert server.web_url in printed and "4 frames streamed" in printed
            assert listener.wait_for(lambda ls: len(ls.of_type("set_animation")) == 1)
            assert main(["view", str(out), "--zmq-url", server.zmq_url, "--once"]) == 0
            assert listener.wait_for(lambda ls: len(ls.of_type("set_animation")) == 2)
        finally:
            listener.close()
        anim = listener.of_type("set_animation")[-1]
        assert anim["options"]["repetitions"] == 1
        assert server.running  # not ours to stop: the CLI left it running
    assert not server.running


def test_cli_view_serves_until_terminated(tmp_path):
    out = tmp_path / "run"
    assert main(["run", str(TWO_LINK), "--out", str(out), "--quiet",
                 "--set", "simulation.duration=0.2"]) == 0
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]))
    proc = subprocess.Popen([sys.executable, "-m", "stickslip", "view", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        line = proc.stdout.readline()  # "MeshCat: http://127.0.0.1:PORT/static/ (...)"
        assert line.startswith("MeshCat: http://127.0.0.1:"), line + proc.stderr.read()
        url = line.split()[1]
        listener = WebSocketListener(url)
        try:  # the scene, animation included, is sent to a page when it connects
            assert listener.wait_for(lambda ls: ls.of_type("set_animation"))
        finally:
            listener.close()
        proc.terminate()
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    with pytest.raises((urllib.error.URLError, ConnectionError)):
        urllib.request.urlopen(url, timeout=5)  # the server went with it
