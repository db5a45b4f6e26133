"""Sequences rendered in the arena along a camera trajectory: poses, fit checks, and that the
rendered depth and the ground truth agree (what a real dataset's SfM poses may not)."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.datasets.arena_sequence import (
    ArenaSequenceError,
    StartPose,
    anchored_trajectory,
    check_fits,
    render_frames,
)
from drone_link.datasets.rerender import orbit_poses
from drone_link.frames import R_QW_from_euler
from drone_link.se3 import invert_T, make_T
from drone_link.sim.arena import load_arena
from drone_link.sim.camera import NOISELESS, CameraConfig, RgbdCamera


@pytest.fixture(scope="module")
def arena():
    return load_arena("paper")


@pytest.mark.parametrize(
    ("yaw_deg", "pitch_deg", "axis_W"),
    [
        (0.0, 0.0, (1.0, 0.0, 0.0)),
        (90.0, 0.0, (0.0, 1.0, 0.0)),
        (0.0, 30.0, (np.cos(np.pi / 6), 0.0, -0.5)),
    ],
)
def test_start_pose_points_the_optical_axis(yaw_deg, pitch_deg, axis_W):
    T = StartPose((0.0, 0.0, 1.0), np.deg2rad(yaw_deg), np.deg2rad(pitch_deg)).T_CW()
    R = T[:3, :3]
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    np.testing.assert_allclose(R[:, 2], axis_W, atol=1e-12)  # z_C: optical axis
    assert R[2, 0] == pytest.approx(0.0, abs=1e-12)  # x_C (image right) stays horizontal


def test_anchored_trajectory_starts_at_the_start_and_keeps_the_relative_motion():
    t_src = 1000.0 + np.arange(300) / 100.0  # 3 s at 100 Hz, as a TUM ground truth
    T_src = np.einsum("ij,njk->nik", make_T(np.eye(3), [5.0, -2.0, 1.0]), orbit_poses(300, 100.0))
    start = StartPose().T_CW()
    t, T = anchored_trajectory(t_src, T_src, start, rate_hz=30.0, duration_s=2.0, offset_s=0.5)
    assert t[0] == 0.0 and t.size == 61
    np.testing.assert_allclose(np.diff(t), 1.0 / 30.0, atol=1e-12)
    np.testing.assert_allclose(T[0], start, atol=1e-12)
    # every relative motion equals the source's at the same time (sample 30 is t = 1.5 s)
    src_rel = invert_T(T_src[50]) @ T_src[150]
    np.testing.assert_allclose(invert_T(T[0]) @ T[30], src_rel, atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [({"rate_hz": 0.0}, "rate"), ({"offset_s": 5.0}, "nothing after"), ({"offset_s": -1}, ">=")],
)
def test_anchored_trajectory_refuses_bad_sampling(kwargs, match):
    t_src = np.arange(10) / 10.0
    with pytest.raises(ArenaSequenceError, match=match):
        anchored_trajectory(t_src, np.tile(np.eye(4), (10, 1, 1)), np.eye(4), **kwargs)


def test_check_fits_names_the_frame_that_leaves_the_room(arena):
    T = np.tile(np.eye(4), (5, 1, 1))
    T[:, :3, 3] = [[-2.0, 0.0, 1.0 + 0.3 * k] for k in range(5)]  # rising 0.3 m per frame
    check_fits(arena, T[:4])  # up to 1.9 m: 1 m from the west wall, 1.1 m below the ceiling
    T[4, 2, 3] = 2.95  # 5 cm below the 3 m ceiling, inside the 0.1 m margin
    with pytest.raises(ArenaSequenceError, match="frame 4"):
        check_fits(arena, T)


def test_render_view_is_render_through_the_mount(arena):
    camera = RgbdCamera(CameraConfig(width=80, height=60), arena)
    R_QW = R_QW_from_euler(0.05, -0.1, 0.7)
    p = np.array([-1.0, 0.5, 1.2])
    depth_a, rgb_a = camera.render(R_QW, p)
    depth_b, rgb_b = camera.render_view(*camera.camera_pose_W(R_QW, p))
    np.testing.assert_array_equal(depth_a, depth_b)
    np.testing.assert_array_equal(rgb_a, rgb_b)


def test_rendered_depth_agrees_with_the_ground_truth_motion(arena):
    """Frame 0's depth moved by the ground-truth motion predicts frame k's depth: the images and
    the poses of a rendered sequence are consistent by construction."""
    camera = RgbdCamera(CameraConfig(width=160, height=120, noise=NOISELESS), arena)
    start = StartPose().T_CW()
    motion = orbit_poses(12, period_s=0.4, amplitude_m=0.1, amplitude_rad=0.1)
    T_CW = np.einsum("ij,njk->nik", start, motion)
    frames = list(render_frames(camera, np.arange(12) / 30.0, T_CW, np.random.default_rng(0)))
    K = camera.intrinsics
    z0 = frames[0].depth_mm.astype(float) * 1e-3
    v, u = np.nonzero(z0 > 0.0)
    P0 = np.stack([(u - K.cx) / K.fx * z0[v, u], (v - K.cy) / K.fy * z0[v, u], z0[v, u]], 1)
    for k in (3, 7, 11):
        T_k0 = invert_T(T_CW[k]) @ T_CW[0]
        Pk = P0 @ T_k0[:3, :3].T + T_k0[:3, 3]
        uk = np.rint(K.fx * Pk[:, 0] / Pk[:, 2] + K.cx).astype(int)
        vk = np.rint(K.fy * Pk[:, 1] / Pk[:, 2] + K.cy).astype(int)
        inside = (uk >= 0) & (uk < K.width) & (vk >= 0) & (vk < K.height)
        zk = frames[k].depth_mm[vk[inside], uk[inside]].astype(float) * 1e-3
        seen = zk > 0.0
        # nearest-pixel sampling on slanted surfaces: most within 2 cm, the median far closer
        err = np.abs(zk[seen] - Pk[inside][seen, 2])
        assert np.median(err) < 0.005
        assert np.mean(err < 0.02) > 0.9
        # a wrong motion (the translation doubled) does not agree
        T_bad = T_k0.copy()
        T_bad[:3, 3] *= 2.0
        Pb = P0 @ T_bad[:3, :3].T + T_bad[:3, 3]
        ub = np.rint(K.fx * Pb[:, 0] / Pb[:, 2] + K.cx).astype(int)
        vb = np.rint(K.fy * Pb[:, 1] / Pb[:, 2] + K.cy).astype(int)
        ok = (ub >= 0) & (ub < K.width) & (vb >= 0) & (vb < K.height)
        zb = frames[k].depth_mm[vb[ok], ub[ok]].astype(float) * 1e-3
        assert np.median(np.abs(zb[zb > 0] - Pb[ok][zb > 0, 2])) > 2.0 * np.median(err)


def test_noise_comes_from_the_generator_only(arena):
    camera = RgbdCamera(CameraConfig(width=80, height=60), arena)
    T = StartPose().T_CW()[None]
    a = next(render_frames(camera, np.zeros(1), T, np.random.default_rng(5)))
    b = next(render_frames(camera, np.zeros(1), T, np.random.default_rng(5)))
    c = next(render_frames(camera, np.zeros(1), T, np.random.default_rng(6)))
    np.testing.assert_array_equal(a.depth_mm, b.depth_mm)
    assert np.any(a.depth_mm != c.depth_mm)
    np.testing.assert_array_equal(a.rgb, c.rgb)
