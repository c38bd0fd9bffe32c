"""Meshcat replay, static HTML export, and the exported page rendered in headless Chromium."""

from __future__ import annotations

import os
import shutil
import subprocess

import numpy as np
import pytest

import ipd_drake.viz.meshcat as mut
from ipd_drake.domains.pouring.scene import POURING_START_Q
from ipd_drake.robots.sawyer import TABLETOP_SCENE_URL

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu",
                  "--disable-background-networking", "--disable-component-update",
                  "--disable-sync", "--no-first-run", "--enable-unsafe-swiftshader"]


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def screenshot(html, png, user_data_dir, *, budget_ms=20000):
    chromium = find_chromium()
    if chromium is None:
        if os.environ.get("CI"):
            pytest.fail("Chromium is missing in CI (.ci/run installs Debian's chromium)")
        pytest.skip("headless Chromium (Debian package 'chromium') is not installed")
    cmd = [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={user_data_dir}",
           "--window-size=800,600", f"--virtual-time-budget={budget_ms}",
           f"--screenshot={png}", html.resolve().as_uri()]
    subprocess.run(cmd, check=True, capture_output=True, timeout=120)
    import matplotlib.image
    return matplotlib.image.imread(str(png))


@pytest.fixture(scope="module")
def meshcat():
    return mut.make_meshcat()


def test_meshcat_is_local_only(meshcat):
    assert "localhost" in meshcat.web_url()


def test_static_replay_renders_in_chromium(meshcat, tmp_path):
    path = np.linspace(POURING_START_Q, np.zeros(7), 20)
    duration = mut.publish_joint_path(meshcat, path=path, scene=TABLETOP_SCENE_URL,
                                      seconds_per_waypoint=0.1)
    assert duration == pytest.approx(1.9)
    mut.draw_points(meshcat, "keyframes", np.array([[0.7, 0.0, 0.2], [0.6, 0.1, 0.3]]))
    html = mut.export_static_html(meshcat, tmp_path / "replay.html")
    text = html.read_text()
    assert "<html" in text.lower() and "animation" in text.lower()
    image = screenshot(html, tmp_path / "replay.png", tmp_path / "chromium")
    rgb = image[..., :3]
    # The Sawyer's red links: many strongly red pixels means the scene really rendered.
    red = (rgb[..., 0] > 0.5) & (rgb[..., 1] < 0.25) & (rgb[..., 2] < 0.25)
    assert red.sum() > 200, f"only {red.sum()} red pixels: the scene did not render"


def test_bad_path_is_rejected(meshcat):
    with pytest.raises(ValueError):
        mut.publish_joint_path(meshcat, path=np.full((3, 7), np.nan), scene=TABLETOP_SCENE_URL)
    with pytest.raises(ValueError, match="columns"):
        mut.publish_joint_path(meshcat, path=np.zeros((3, 5)), scene=TABLETOP_SCENE_URL)


def test_demo_pouring_writes_a_replay_that_renders(tmp_path, capsys):
    from ipd_drake.cli import main

    assert main(["demo", "pouring", "--out", str(tmp_path / "out")]) == 0
    out = capsys.readouterr().out
    assert "success: True" in out and "A2F" in out
    html = tmp_path / "out" / "pouring_replay.html"
    assert html.exists() and html.stat().st_size > 100_000
    image = screenshot(html, tmp_path / "pouring.png", tmp_path / "chromium")
    rgb = image[..., :3]
    red = (rgb[..., 0] > 0.5) & (rgb[..., 1] < 0.25) & (rgb[..., 2] < 0.25)
    assert red.sum() > 200, f"only {red.sum()} red pixels: the scene did not render"
