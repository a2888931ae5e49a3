"""replay.html shows the avoidance (issue 12 item 3): a default camera from the side, the safety
zones around the protected links, the obstacle as the camera module reported it; and, where a
headless Chromium can render WebGL, a screenshot of the file shows the arm."""

from __future__ import annotations

import base64
import dataclasses
import re
import shutil
import subprocess
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from drake_srs import replay
from drake_srs.diagram import initial_configuration
from drake_srs.scenario import load_scenario

MODELS = Path(__file__).resolve().parents[1] / "models"
BROWSERS = ("chromium", "chromium-browser", "google-chrome")
SHOT_FLAGS = (["--disable-gpu", "--enable-unsafe-swiftshader"], ["--use-gl=swiftshader", "--enable-unsafe-swiftshader"],
              ["--use-angle=swiftshader", "--enable-unsafe-swiftshader"])
"""Tried in turn until the screenshot shows something (WebGL in a headless browser: software,
SwiftShader). The page gets 10 s of real time (--timeout): --virtual-time-budget can hang on a
loaded machine."""
SHOT_TIMEOUT_S = 120


@pytest.fixture(scope="module")
def scenario():
    return dataclasses.replace(load_scenario("fig7_from_right"), duration_s=1.5)


@pytest.fixture(scope="module")
def replay_html(scenario, tmp_path_factory) -> Path:
    from drake_srs.simulation import simulate

    out = tmp_path_factory.mktemp("replay") / "run"
    simulate(scenario, out, progress=None, plots=False)
    return out / "replay.html"


def _commands(html: str) -> list[dict]:
    """The Meshcat commands StaticHtml embedded (base64 msgpack, one per fetch)."""
    msgpack = pytest.importorskip("msgpack")
    blobs = re.findall(r'fetch\("data:application/octet-binary;base64,([^"]*)"\)', html)
    return [msgpack.unpackb(base64.b64decode(blob), raw=False, strict_map_key=False) for blob in blobs]


def test_camera_view_looks_across_the_approach(scenario):
    camera, target = replay.camera_view(scenario, initial_configuration(scenario))
    approach = replay.approach_direction(scenario)
    assert abs(approach[1]) == pytest.approx(1.0)  # the hand comes along W's y
    view = camera - target
    horizontal = view[:2] / np.linalg.norm(view[:2])
    assert abs(horizontal @ approach[:2]) < 1e-9  # from the side
    assert 0 < view[2] < np.linalg.norm(view[:2])  # from slightly above
    assert camera[0] > target[0]  # on the ToF camera's side (x = 1.6)
    # the middle of the arm's base, the flange and the hand's path
    assert target[0] == pytest.approx(0.3, abs=0.1) and -0.75 < target[1] < 0.0
    assert 1.0 < np.linalg.norm(view) < 3.0


def test_html_has_zones_marker_and_camera(replay_html, scenario):
    html = replay_html.read_text()
    commands = _commands(html)
    paths = {c.get("path") for c in commands}
    for link in replay.PROTECTED:
        assert replay.zone_path(link) in paths
    assert replay.MARKER in paths and replay.ball_path(0) in paths
    camera, target = replay.camera_view(scenario, initial_configuration(scenario))
    # Meshcat's three.js frame is y up: (x, y, z) of W is (x, z, -y) there
    position = [c for c in commands if c.get("path") == "/Cameras/default/rotated/<object>"]
    assert position and np.allclose(position[-1]["value"], [camera[0], camera[2], -camera[1]])
    targets = [c for c in commands if c.get("type") == "set_target"]
    assert targets and np.allclose(targets[-1]["value"], [target[0], target[2], -target[1]])
    # the zones and the report move in the animation
    animation = next(c for c in commands if c.get("type") == "set_animation")
    animated = {clip["path"] for clip in animation["animations"]}
    assert {replay.zone_path(link) for link in replay.PROTECTED} <= animated
    assert replay.MARKER in animated


def _pa10_colours() -> dict[str, np.ndarray]:
    root = ET.parse(MODELS / "pa10" / "pa10.urdf").getroot()
    return {m.get("name"): np.array([float(v) for v in m.find("color").get("rgba").split()[:3]])
            for m in root.iter("material") if m.find("color") is not None}


def _screenshot(browser: str, html: Path, flags: list[str], folder: Path) -> np.ndarray | str:
    """The screenshot (h, w, 3) 0-255 of html, or why there is none."""
    import matplotlib.image

    shot = folder / "shot.png"
    shot.unlink(missing_ok=True)
    try:
        subprocess.run([browser, "--headless", "--no-sandbox", *flags, f"--user-data-dir={folder / 'profile'}",
                        f"--screenshot={shot}", "--window-size=1024,768", "--timeout=10000",
                        html.resolve().as_uri()], capture_output=True, timeout=SHOT_TIMEOUT_S, check=False)
    except subprocess.TimeoutExpired:
        return f"no screenshot within {SHOT_TIMEOUT_S} s"
    if not shot.exists():
        return "no screenshot written"
    return np.round(matplotlib.image.imread(shot)[..., :3] * 255).astype(int)


def _not_background(image: np.ndarray) -> float:
    """The share of pixels far (> 40 of 255 in some channel) from the image's commonest colour."""
    flat = image.reshape(-1, 3)
    values, counts = np.unique(flat // 8, axis=0, return_counts=True)
    modal = values[counts.argmax()] * 8 + 4
    return float((np.abs(flat - modal).max(axis=1) > 40).mean())


def test_screenshot_shows_the_arm(replay_html, tmp_path):
    browser = next((found for name in BROWSERS if (found := shutil.which(name))), None)
    if browser is None:
        pytest.skip(f"no headless browser ({', '.join(BROWSERS)}) on PATH: apt-get install chromium")
    failures = []
    for flags in SHOT_FLAGS:
        image = _screenshot(browser, replay_html, flags, tmp_path)
        if isinstance(image, str):
            failures.append(f"{' '.join(flags)}: {image}")
        elif _not_background(image) > 0.05:
            break
        else:
            failures.append(f"{' '.join(flags)}: blank (no WebGL rendering)")
    else:
        pytest.skip(f"headless {Path(browser).name} cannot render replay.html here: {'; '.join(failures)}")
    r, g, b = np.moveaxis(image, -1, 0)
    # the PA-10's blue joints (pa10_blue, seen through the translucent zones): nothing else in
    # the scene is blue (the walls' blue exceeds their red by 0.05)
    blue = _pa10_colours()["pa10_blue"]
    assert blue[2] - blue[0] > 0.3
    assert ((b - r) > 25).sum() > 200
    # the safety zones' yellow and the reported obstacle's red
    assert ((r > 150) & (g > 120) & (b < r - 50)).mean() > 0.01
    assert ((r > 150) & (g < 90) & (b < 90)).sum() > 200


@pytest.mark.parametrize("live", [False, True])
def test_simulate_live_keeps_meshcat_up_until_ctrl_c(live, monkeypatch, tmp_path, capsys):
    """--live draws the run in a Meshcat of the command's own (its URL printed) and keeps it up
    until Ctrl-C; without it the run gets none. The run itself is faked (test_cli runs it)."""
    from drake_srs import cli, simulation

    given, naps = {}, []

    def fake_simulate(scenario, out, **options):
        given.update(options)
        return {**{key: 0 for key in cli.SUMMARY_KEYS}, "collision": False, "files": []}

    def ctrl_c(seconds):
        naps.append(seconds)
        raise KeyboardInterrupt

    monkeypatch.setattr(simulation, "simulate", fake_simulate)
    monkeypatch.setattr(replay.time, "sleep", ctrl_c)
    argv = ["simulate", "--scenario", "fig7_from_right", "--out", str(tmp_path / "run"), "--quiet"]
    assert cli.main(argv + (["--live"] if live else [])) == 0
    err = capsys.readouterr().err
    if live:
        assert given["meshcat"] is not None and naps
        assert given["meshcat"].web_url() in err and "Ctrl-C" in err
    else:
        assert given["meshcat"] is None and not naps and "Meshcat" not in err
