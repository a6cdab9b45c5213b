"""`stickslip view DIR --html FILE --plots`: the run's plots under the 3D playback.

The page embeds the very PNG `stickslip plot DIR` writes (as a data URI), and headless
Chromium shows it under the MeshCat view: the part of the screenshot below the view
matches that PNG scaled to the page's width; a page without ``--plots`` (the control)
does not match it.
"""

from __future__ import annotations

import base64
import re
from pathlib import Path

import numpy as np
import pytest
from _viewer_support import CONSOLE_ERROR, screenshots, shot_and_console

from stickslip.cli import main

pytestmark = pytest.mark.browser

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SIZE = (800, 1500)  # a tall window: the view (720 px high at most), then the plots
VIEW_HEIGHT = 720  # [px], html.VIEW_HEIGHT_WITH_FIGURES in this window
MARGIN = 16  # [px], around a figure (1em)
MIN_MATCH = 0.9  # correlation of the screenshot's lower part with the scaled PNG


@pytest.fixture(scope="module")
def pages(tmp_path_factory) -> dict:
    work = tmp_path_factory.mktemp("plots")
    run = work / "ur5"
    assert main(["run", str(EXAMPLES / "ur5_stick_slip.toml"), "--out", str(run), "--quiet",
                 "--set", "simulation.duration=0.3"]) == 0
    assert main(["plot", str(run)]) == 0  # run/plot.png: the reference
    out = {"plot": (run / "plot.png").read_bytes()}
    for name, extra in (("with", ["--plots"]), ("without", [])):
        page = work / name / "run.html"
        assert main(["view", str(run), "--html", str(page), *extra]) == 0
        out[name] = page
    shot, out["console"] = shot_and_console(out["with"], SIZE)
    out["shots"] = {"with": shot, **screenshots({"without": out["without"]}, SIZE)}
    return out


def test_the_page_embeds_the_plot_of_stickslip_plot(pages):
    text = pages["with"].read_text(encoding="utf-8")
    found = re.findall(r"class=\"stickslip-plot\"><img alt=\"[^\"]*\" "
                       r"src=\"data:image/png;base64,([A-Za-z0-9+/=]+)\"", text)
    assert [base64.b64decode(f) for f in found] == [pages["plot"]]
    assert "stickslip-plot\"><img" not in pages["without"].read_text(encoding="utf-8")


def _match(shot: np.ndarray, png: bytes) -> float:
    """Best correlation of the screenshot below the view with ``png`` at page width."""
    import io

    from PIL import Image

    with Image.open(io.BytesIO(png)) as img:
        width = SIZE[0] - 2 * MARGIN
        height = round(img.height * width / img.width)
        ref = np.asarray(img.convert("L").resize((width, height), Image.BILINEAR), float)
    gray = shot.astype(float).mean(axis=2)
    rows = min(height, SIZE[1] - VIEW_HEIGHT - 2 * MARGIN - 10)
    ref = ref[:rows] - ref[:rows].mean()
    best = -1.0
    for dy in range(-6, 7):
        for dx in range(-3, 4):
            top, left = VIEW_HEIGHT + MARGIN + dy, MARGIN + dx
            part = gray[top:top + rows, left:left + width]
            part = part - part.mean()
            denom = np.sqrt((part ** 2).sum() * (ref ** 2).sum())
            best = max(best, float((part * ref).sum() / denom) if denom else 0.0)
    return best


def test_the_browser_shows_the_plot_under_the_playback(pages):
    errors = [m for m in pages["console"] if CONSOLE_ERROR.search(m)]
    assert not errors, errors
    shot = pages["shots"]["with"]
    view = shot[:VIEW_HEIGHT - 10].astype(int)
    assert (view[..., 2] - view[..., 0]).mean() > 40, "no MeshCat view above the plots"
    match = _match(shot, pages["plot"])
    assert match >= MIN_MATCH, f"the part below the view matches the plot only at {match:.2f}"


def test_the_check_fails_on_a_page_without_plots(pages):
    """Control: the page without --plots shows the 3D view there, not the plot."""
    assert _match(pages["shots"]["without"], pages["plot"]) < 0.5
