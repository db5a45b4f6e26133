"""The replay window: the live panels show the replayed model; timeline, keys and export."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pyqtgraph as pg
import pytest
from PySide6.QtCore import QPoint, Qt

from drone_link.flightlog import FlightLogReader, ImagePolicy, WriterOptions
from drone_link.messages import Estimate, FlightMode, ModeRequestKind, Obstacle, YawRate
from station.cli import main
from station.replay.export import PLOTTED_SERIES, read_series_csv
from station.replay.markers import MarkerKind
from station.replay.replay_model import ReplayConfig, ReplayModel
from station.testdata.synthetic_log import FlightEvents, synthetic_flight, write_synthetic_log
from station.window.depth_colormap import depth_index_table
from ui.camera_view import depth_palette
from ui.plots import SERIES

pytestmark = pytest.mark.gui


class WallClock:
    """The wall clock playback advances on, moved by hand."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture(scope="module")
def log(tmp_path_factory) -> Path:
    rng = np.random.default_rng(8)
    frames = [
        (rng.integers(500, 4000, (24, 32), dtype=np.uint16),
         rng.integers(0, 256, (24, 32, 3), dtype=np.uint8))
        for _ in range(3)
    ]  # fmt: skip
    path = tmp_path_factory.mktemp("replay_ui") / "flight.mcap"
    options = WriterOptions(max_chunk_duration_s=0.5, images=ImagePolicy.lossless())
    events = FlightEvents(
        modes=((5.0, FlightMode.LANDING),),
        collisions=(1.0,),
        pushes=((3.0, 0.5),),
        requests=((4.9, ModeRequestKind.LAND),),
    )
    flight = synthetic_flight(6.0, np.random.default_rng(9), frames, events=events)
    write_synthetic_log(path, flight, options)
    return path


@pytest.fixture
def window(qtbot, log: Path):
    from ui.app import make_application
    from ui.replay_window import ReplayWindow

    make_application()
    clock = WallClock()
    replay = ReplayModel(log, ReplayConfig(window_s=2.0), clock=lambda: 0.0)
    w = ReplayWindow(replay, clock=clock, start_timer=False)
    w.wall = clock
    qtbot.addWidget(w)
    w.show()
    w.activateWindow()
    qtbot.waitUntil(w.isActiveWindow, timeout=2000)
    return w


def test_panels_show_the_replayed_state(window) -> None:
    window.seek(4.0)
    model = window.replay.telemetry
    assert "replay of flight.mcap" in window.windowTitle()
    # Camera: the newest depth frame at t through the palette of the live view.
    assert model.depth.t == pytest.approx(4.0)
    table = depth_palette()[depth_index_table(800.0, 3500.0)]
    np.testing.assert_array_equal(window.camera.image.buffer, table[model.depth.depth_mm])
    assert window.camera.age_label.text() == "age 0 ms"
    assert not window.camera.stale_badge.isVisible()
    # Plots: the whole flight, with the cursor at t.
    assert window.plots.whole_flight_shown() and window.plots.cursor_s == 4.0
    with FlightLogReader(window.replay.path) as reader:
        typed = {
            "v_est": [(m.t, *m.v) for m in _typed(reader, Estimate)],
            "v_obs": [(m.t, *m.v_obs) for m in _typed(reader, Obstacle)],
            "yaw_rate": [(m.t, m.commanded, m.measured) for m in _typed(reader, YawRate)],
        }
    checked = 0
    for curves in window.plots.curves:
        for curve, name, column in curves:
            if name in typed:
                t_curve, y_curve = curve.getOriginalDataset()
                rows = np.array(typed[name])
                np.testing.assert_array_equal(t_curve, rows[:, 0])
                np.testing.assert_array_equal(y_curve, rows[:, 1 + column])
                checked += 1
    assert checked == 3 + 3 + 2 and len(typed["v_est"]) >= 175  # 30 Hz estimate × 6 s
    # Haptic panel and status.
    assert window.haptic.position_label.text().startswith("p_D [mm]:")
    assert "flying" in window.status.mode_label.text()
    assert "replay" in window.status.link_label.text()
    assert "CONNECTED" not in window.status.link_label.text()
    assert window.timeline.position_label.text().startswith("0:04.000 / 0:06.000")


def _typed(reader: FlightLogReader, cls: type) -> list:
    return [e.message for e in reader.iter_messages(cls.TOPIC)]


def test_zoom_follow_and_whole_flight(window, qtbot) -> None:
    plots = window.plots
    window.seek(3.0)
    window.setFocus()
    qtbot.keyClick(window, Qt.Key.Key_Plus)
    a, b = plots.x_range()
    assert b - a == pytest.approx(3.0) and a <= 3.0 <= b  # 6 s halved around the cursor
    qtbot.keyClick(window, Qt.Key.Key_Plus)
    assert plots.x_range()[1] - plots.x_range()[0] == pytest.approx(1.5)
    assert not plots.whole_flight_shown()
    for plot in plots.plots:  # the rows share the zoom
        assert plot.vb.viewRange()[0] == pytest.approx(list(plots.x_range()))
    window.seek(5.5)  # out of view: the view pans along, keeping its span
    a, b = plots.x_range()
    assert a < 5.5 <= b and b - a == pytest.approx(1.5)
    qtbot.keyClick(window, Qt.Key.Key_Minus)
    assert plots.x_range()[1] - plots.x_range()[0] == pytest.approx(3.0)
    qtbot.keyClick(window, Qt.Key.Key_0)
    assert plots.whole_flight_shown()
    qtbot.keyClick(window, Qt.Key.Key_Plus)
    qtbot.mouseClick(window.timeline.whole_button, Qt.MouseButton.LeftButton)
    assert plots.whole_flight_shown()


def test_a_click_in_the_plots_seeks_there(window, qtbot) -> None:
    plot = window.plots.plots[0]
    scene_point = plot.vb.mapViewToScene(pg.Point(2.5, 0.0))
    widget_point = window.plots.mapFromScene(scene_point)
    qtbot.mouseClick(window.plots.viewport(), Qt.MouseButton.LeftButton, pos=widget_point)
    assert window.replay.position_s == pytest.approx(2.5, abs=6.0 / plot.vb.width() * 2)
    assert window.plots.cursor_s == window.replay.position_s


def test_clicking_a_timeline_marker_jumps_to_it(window, qtbot) -> None:
    strip = window.timeline.markers
    kinds = {m.kind for m in strip.markers}
    assert kinds == set(MarkerKind)  # the log's collision, push, request and mode change
    in_plots = sorted(set(np.concatenate([c.getData()[0] for c in window.plots.marker_lines])))
    assert in_plots == sorted(m.t_s for m in strip.markers)  # the same markers in the plots
    window.seek(0.0)
    for marker in strip.markers:
        x = strip.marker_x(marker)
        qtbot.mouseClick(strip, Qt.MouseButton.LeftButton, pos=QPoint(x + 2, strip.height() // 2))
        assert window.replay.position_s == marker.t_s, marker
        assert window.plots.cursor_s == marker.t_s
    # between markers: nothing happens
    window.seek(0.0)
    gap = (strip.marker_x(strip.markers[0]) + strip.marker_x(strip.markers[1])) // 2
    assert min(abs(gap - strip.marker_x(m)) for m in strip.markers) > 6
    qtbot.mouseClick(strip, Qt.MouseButton.LeftButton, pos=QPoint(gap, strip.height() // 2))
    assert window.replay.position_s == 0.0


def test_play_pause_speed_and_reverse(window, qtbot) -> None:
    window.seek(2.0)
    qtbot.mouseClick(window.timeline.play_button, Qt.MouseButton.LeftButton)
    assert window.replay.playback.playing and "Pause" in window.timeline.play_button.text()
    window.wall.now += 0.5
    window.step()
    assert window.replay.position_s == pytest.approx(2.5)
    window.timeline.speed_box.setCurrentIndex(window.timeline.speed_box.findText("−2×"))
    window.timeline.speed_box.activated.emit(window.timeline.speed_box.currentIndex())
    assert window.replay.playback.speed == -2.0
    window.wall.now += 0.5
    window.step()
    assert window.replay.position_s == pytest.approx(1.5)
    assert window.replay.telemetry.drone_time == pytest.approx(1.5)
    qtbot.keyClick(window, Qt.Key.Key_Space)
    assert not window.replay.playback.playing
    window.wall.now += 1.0
    window.step()
    assert window.replay.position_s == pytest.approx(1.5)


def test_typed_time_slider_and_keys_seek(window, qtbot) -> None:
    edit = window.timeline.time_edit
    edit.setText("0:03.25")
    qtbot.keyClick(edit, Qt.Key.Key_Return)
    assert window.replay.position_s == 3.25 and window.timeline.error == ""
    edit.setText("later")
    qtbot.keyClick(edit, Qt.Key.Key_Return)
    assert window.replay.position_s == 3.25 and "not a time" in edit.toolTip()
    window.timeline.slider.sliderMoved.emit(1500)
    assert window.replay.position_s == 1.5
    assert window.timeline.slider.value() == 1500
    window.setFocus()
    qtbot.keyClick(window, Qt.Key.Key_Right)
    assert window.replay.position_s == 2.5
    qtbot.keyClick(window, Qt.Key.Key_End)
    assert window.replay.position_s == 6.0
    qtbot.keyClick(window, Qt.Key.Key_Home)
    assert window.replay.position_s == 0.0


def test_export_csv_and_png(window, tmp_path: Path) -> None:
    assert set(PLOTTED_SERIES) == set(SERIES)  # the export covers what is plotted
    window.seek(5.0)
    n = window.export_csv(tmp_path / "series.csv")
    back = read_series_csv(tmp_path / "series.csv")
    model = window.replay.telemetry
    t, y = model.v_est.since(3.0)
    np.testing.assert_array_equal(back["v_est"][0], t)
    np.testing.assert_array_equal(back["v_est"][1], y)
    assert n == sum(len(v[0]) for v in back.values())
    assert window.save_png(tmp_path / "plots.png", "plots")
    image = cv2.imread(str(tmp_path / "plots.png"))
    assert image.shape[:2] == (window.plots.height(), window.plots.width())
    assert window.export_csv(tmp_path / "no" / "such" / "dir.csv") == -1
    assert "CSV not written" in window.replay.telemetry.log[-1].text


def test_cli_screenshot(log: Path, tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("XDG_CONFIG_HOME", str(tmp_path / "config"))
    out = tmp_path / "shot.png"
    assert main(["replay", str(log), "--at", "3", "--screenshot", str(out), "--quiet"]) == 0
    assert "window at t = 3.000 s saved" in capsys.readouterr().out
    image = cv2.imread(str(out))
    assert image.shape[:2] == (1000, 1600)


@pytest.mark.parametrize("key", [Qt.Key.Key_Return, Qt.Key.Key_Escape], ids=["Enter", "Esc"])
def test_the_go_to_field_gives_the_keyboard_back(window, qtbot, key) -> None:
    edit = window.timeline.time_edit
    edit.setFocus()
    qtbot.waitUntil(edit.hasFocus, timeout=2000)
    qtbot.keyClicks(edit, "0:02")
    qtbot.keyClick(edit, key)
    assert not edit.hasFocus()
    playing = window.replay.playback.playing
    qtbot.keyClick(window, Qt.Key.Key_Space)  # play/pause again, not a space in the field
    assert window.replay.playback.playing != playing and " " not in edit.text()


def test_ctrl_q_closes_the_replay(window, qtbot) -> None:
    qtbot.keyClick(window, Qt.Key.Key_Q, Qt.KeyboardModifier.ControlModifier)
    assert not window.isVisible()
