"""The arena map's 3-D tab in the station window: off until chosen, then drawn from the same
model as the top-down map, only the tab on screen refreshed; where no OpenGL context can be
made (Qt's offscreen platform here) the tab says why. Under Xvfb
(``DISPLAY=:N QT_QPA_PLATFORM=xcb``) the drawing tests run and render through Mesa."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtWidgets import QLabel

from drone_link.sim.arena import load_arena
from station.window.arena_map import horizontal_fov_rad
from station.window.arena_scene import arena_edges, path_scene, vehicle_scene
from ui.map_panel import DEFAULT_FOV_RANGE_M, DEFAULT_RADIUS_M
from ui.map_tabs import TOP_DOWN

pytestmark = pytest.mark.gui


def _gl_reason() -> str | None:
    from ui.app import make_application
    from ui.map_view_3d import gl_unavailable

    make_application()
    return gl_unavailable()


def test_the_top_down_map_is_shown_and_no_3d_view_made_by_default(
    make_window, feed, synthetic_items, clock
) -> None:
    window = make_window(training=True)
    clock.now += 1.0
    feed(window, synthetic_items)
    assert window.map_tabs.currentIndex() == TOP_DOWN
    assert window.map_tabs.view_3d is None
    assert window.map.redraws > 0


def test_without_opengl_the_3d_tab_says_why(make_window) -> None:
    reason = _gl_reason()
    if reason is None:
        pytest.skip("an OpenGL context can be made here: the 3-D view runs instead")
    window = make_window(training=True)
    window.map_tabs.show_3d()
    assert window.map_tabs.view_3d is None and window.map_tabs.unavailable == reason
    labels = [w.text() for w in window.map_tabs.findChildren(QLabel)]
    assert reason in labels


def test_the_3d_view_draws_the_model_and_only_the_shown_tab_refreshes(
    make_window, feed, synthetic_items, clock
) -> None:
    reason = _gl_reason()
    if reason is not None:
        pytest.skip(f"{reason} (run under Xvfb with QT_QPA_PLATFORM=xcb)")
    window = make_window(training=True)
    model = window.bridge.model
    arena = load_arena("paper")
    model.arena_map.set_arena(arena)
    window.map_tabs.show_3d()
    view = window.map_tabs.view_3d
    assert view is not None
    top_down_redraws = window.map.redraws
    clock.now += 1.0
    feed(window, synthetic_items)
    assert view.redraws == 1 and window.map.redraws == top_down_redraws
    room, boxes = arena_edges(arena)
    np.testing.assert_allclose(view.walls.pos, room, rtol=1e-6)
    np.testing.assert_allclose(view.boxes.pos, boxes, rtol=1e-6)
    np.testing.assert_allclose(view.path.pos, path_scene(model.arena_map), rtol=1e-6)
    geometry = model.geometry or view.geometry_fallback
    assert model.vehicle_info is None and model.camera_info is None  # the defaults are drawn
    camera = (geometry.heading_rad, horizontal_fov_rad(geometry), DEFAULT_FOV_RANGE_M)
    scene = vehicle_scene(model.arena_map, DEFAULT_RADIUS_M, camera, float(room[:, 2].min()))
    assert scene is not None
    np.testing.assert_allclose(view.vehicle.pos, scene.glyph, rtol=1e-6)
    np.testing.assert_allclose(view.drop.pos, scene.drop, rtol=1e-6)
    # rendered: the vehicle's blue is on screen
    image = view.view.grabFramebuffer()
    pixels = np.array(
        [[image.pixelColor(x, y).getRgb()[:3] for x in range(0, image.width(), 2)]
         for y in range(0, image.height(), 2)]
    )  # fmt: skip
    blue = (pixels[..., 2] > 150) & (pixels[..., 0] < 80)
    assert blue.sum() > 3, "the vehicle was not drawn"


@pytest.fixture
def xvfb_display() -> Iterator[str]:
    """A private Xvfb server (the display it chose, e.g. ``:5``); skips where there is none."""
    if shutil.which("Xvfb") is None:
        pytest.skip("needs Xvfb (Debian: xvfb) for an OpenGL context")
    read, write = os.pipe()
    server = subprocess.Popen(
        ["Xvfb", "-displayfd", str(write), "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
        pass_fds=(write,),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    os.close(write)
    try:
        with os.fdopen(read) as f:
            number = f.readline().strip()  # written once the server accepts clients
        if not number:
            pytest.skip("Xvfb did not start")
        yield f":{number}"
    finally:
        server.terminate()
        server.wait(10)


@pytest.mark.integration
def test_the_3d_view_renders_under_xvfb(xvfb_display: str) -> None:
    """The drawing test above, in a fresh interpreter on a private Xvfb (Qt's platform is
    chosen once per process, and this one is offscreen): it must run, not skip."""
    here = Path(__file__)
    test = f"{here}::test_the_3d_view_draws_the_model_and_only_the_shown_tab_refreshes"
    env = {**os.environ, "DISPLAY": xvfb_display, "QT_QPA_PLATFORM": "xcb"}
    done = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-rs", test],
        env=env,
        cwd=here.parents[2],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0 and "1 passed" in done.stdout, done.stdout[-2000:]
