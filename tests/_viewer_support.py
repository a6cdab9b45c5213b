"""Helpers for the viewer tests: headless Chromium screenshots and a websocket listener.

The listener connects to a MeshCat server the way its web page does and decodes every
message the server forwards, so a test sees exactly what a browser would receive.
"""

from __future__ import annotations

import asyncio
import re
import shutil
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest

CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--use-angle=swiftshader",
                  "--enable-unsafe-swiftshader", "--hide-scrollbars", "--mute-audio")


def chromium() -> str:
    """Chromium's executable; fails (not skips) the test when it is missing."""
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    pytest.fail("browser tests need headless Chromium: install chromium "
                "(apt-get install -y chromium; .ci/run does this)")


def screenshot(html: Path, size: tuple[int, int] = (800, 600), timeout: float = 120.0,
               budget_ms: int | None = None, offline: bool = True) -> np.ndarray:
    """Open ``html`` (a file) in headless Chromium; return its screenshot, (H, W, 3) uint8.

    ``offline``: no host name resolves, so a page that needed the network would break.
    """
    return shot_and_console(html, size, timeout, budget_ms, offline)[0]


#: what a page's console says when its script failed
CONSOLE_ERROR = re.compile(r"Uncaught|Error|failed|error")


def shot_and_console(html: Path, size: tuple[int, int] = (800, 600), timeout: float = 120.0,
                     budget_ms: int | None = None,
                     offline: bool = True) -> tuple[np.ndarray, list[str]]:
    """:func:`screenshot`, and every message the page wrote to its JavaScript console."""
    from PIL import Image

    with tempfile.TemporaryDirectory(prefix="stickslip-chromium-") as tmp:
        png = Path(tmp) / "shot.png"
        cmd = [chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={tmp}/profile",
               f"--window-size={size[0]},{size[1]}", f"--screenshot={png}",
               "--enable-logging=stderr", "--v=0"]
        if budget_ms is not None:
            cmd.append(f"--virtual-time-budget={budget_ms}")
        if offline:
            cmd.append("--host-resolver-rules=MAP * ~NOTFOUND")
        cmd.append(Path(html).resolve().as_uri())
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
        if not png.is_file():
            pytest.fail(f"Chromium wrote no screenshot (exit {proc.returncode}): "
                        f"{proc.stderr[-800:]}")
        console = [line.split("] ", 1)[-1] for line in proc.stderr.splitlines()
                   if ":CONSOLE" in line]
        with Image.open(png) as img:
            return np.asarray(img.convert("RGB")), console


def screenshots(pages: dict[str, Path], size: tuple[int, int] = (800, 600),
                workers: int = 2) -> dict[str, np.ndarray]:
    """:func:`screenshot` of several pages, ``workers`` Chromiums at a time."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=workers) as pool:
        futures = {name: pool.submit(screenshot, page, size) for name, page in pages.items()}
        return {name: f.result() for name, f in futures.items()}


def differing_pixels(image: np.ndarray, reference: np.ndarray, tol: int = 40) -> np.ndarray:
    """Mask of pixels whose colour differs from ``reference`` by more than ``tol`` (0-255)."""
    if image.shape != reference.shape:
        raise ValueError(f"screenshots differ in size: {image.shape} vs {reference.shape}")
    diff = np.abs(image.astype(int) - reference.astype(int)).max(axis=2)
    return diff > tol


class WebSocketListener:
    """A MeshCat page stand-in: receives and decodes what the server sends to browsers."""

    def __init__(self, web_url: str, timeout: float = 20.0) -> None:
        self.url = web_url.replace("http://", "ws://").split("/static")[0] + "/"
        self.messages: list[dict] = []
        self._lock = threading.Lock()
        self._connected = threading.Event()
        self._error: BaseException | None = None
        self._loop = asyncio.new_event_loop()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()
        if not self._connected.wait(timeout):
            self.close()
            raise TimeoutError(f"could not open a websocket to {self.url}: {self._error}")

    def _run(self) -> None:
        asyncio.set_event_loop(self._loop)
        self._loop.run_until_complete(self._listen())

    async def _listen(self) -> None:
        import umsgpack
        from tornado.websocket import websocket_connect

        try:
            self._ws = await websocket_connect(self.url)
        except Exception as exc:  # reported by the constructor
            self._error = exc
            return
        self._connected.set()
        while True:
            data = await self._ws.read_message()
            if data is None:
                return
            with self._lock:
                self.messages.append(umsgpack.unpackb(data))

    def of_type(self, kind: str) -> list[dict]:
        with self._lock:
            return [m for m in self.messages if m.get("type") == kind]

    def wait_for(self, predicate, timeout: float = 20.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if predicate(self):
                return True
            time.sleep(0.05)
        return predicate(self)

    def close(self) -> None:
        ws = getattr(self, "_ws", None)
        if ws is not None:
            self._loop.call_soon_threadsafe(ws.close)
        self._thread.join(5)


# ------------------------------------------------------------ pages of a robot
def still(robot, q, stuck=None, duration: float = 1.0):
    """A trajectory that holds one pose ``q`` (with the given stuck flags throughout)."""
    from stickslip import Trajectory

    t = np.linspace(0.0, duration, 11)
    qs = np.tile(np.asarray(q, dtype=float), (11, 1))
    z = np.zeros_like(qs)
    flags = np.zeros(qs.shape[1], dtype=bool) if stuck is None else np.asarray(stuck, bool)
    return Trajectory(t=t, q=qs, v=z, tau=z, tau_friction=z, stuck=np.tile(flags, (11, 1)),
                      q_ref=qs, v_ref=z, joint_names=robot.joint_names)


def without_robot(recording):
    """The same recording, then the whole robot made invisible (markers included)."""
    import meshcat
    from meshcat.commands import SetProperty

    vis = meshcat.Visualizer(window=recording)
    recording.send(SetProperty("visible", False, vis["stickslip/robot"].path))
    return recording


def write_page(folder: Path, recording) -> Path:
    """``recording`` as ``folder/run.html`` (a folder of its own: nothing beside it)."""
    from stickslip.visualization import html_document

    folder.mkdir(parents=True)
    page = folder / "run.html"
    page.write_text(html_document(recording), encoding="utf-8")
    return page


def robot_pixels(shot: np.ndarray, reference: np.ndarray) -> tuple[int, tuple[int, ...]]:
    """How many pixels differ from the robot-less reference, and their bounding box
    ``(top, bottom, left, right)`` (empty when none differ)."""
    mask = differing_pixels(shot, reference)
    if not mask.any():
        return 0, ()
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    return int(mask.sum()), (int(rows[0]), int(rows[-1]), int(cols[0]), int(cols[-1]))
