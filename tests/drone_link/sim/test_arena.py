"""The arena file, its validation, the vectorised ray caster and the collision queries."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from drone_link.assets import ASSETS_ENV, AssetError, asset_path, assets_dir
from drone_link.sim.arena import NO_HIT_M, ArenaError, RayCaster, load_arena, parse_arena

REPO_ROOT = Path(__file__).resolve().parents[3]


def _paper_dict() -> dict:
    return json.loads((REPO_ROOT / "assets" / "arenas" / "paper.json").read_text())


def _reference_cast(arena, origin, dirs):
    """Brute force in float64: every face rectangle, plane intersection plus bounds check."""
    o = np.asarray(origin, dtype=float)
    d = np.asarray(dirs, dtype=float)
    best_t = np.full(d.shape[1], np.inf)
    best_face = np.full(d.shape[1], -1)
    for index, face in enumerate(arena.faces()):
        a = face.axis
        ua, va = [(1, 2), (0, 2), (0, 1)][a]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (face.plane_m - o[a]) / d[a]
        p_u = o[ua] + t * d[ua]
        p_v = o[va] + t * d[va]
        inside = (
            (p_u >= face.u_range_m[0] - 1e-9)
            & (p_u <= face.u_range_m[1] + 1e-9)
            & (p_v >= face.v_range_m[0] - 1e-9)
            & (p_v <= face.v_range_m[1] + 1e-9)
        )
        better = inside & (t > 0) & (t < best_t)
        best_t[better] = t[better]
        best_face[better] = index
    return best_t, best_face


def test_paper_arena_is_the_4_by_6_m_room_with_a_box_at_its_centre() -> None:
    arena = load_arena("paper")
    size = np.subtract(arena.room.max_m, arena.room.min_m)
    assert sorted(size[:2]) == [4.0, 6.0]
    assert len(arena.boxes) == 1
    centre_xy = 0.5 * (np.add(arena.room.max_m, arena.room.min_m))[:2]
    np.testing.assert_allclose(arena.boxes[0].center_m[:2], centre_xy)
    assert arena.boxes[0].min_m[2] == pytest.approx(arena.room.min_m[2])  # on the floor
    assert len(arena.faces()) == 12


def test_ray_cast_matches_brute_force_reference() -> None:
    arena = load_arena("paper")
    rng = np.random.default_rng(7)
    caster = RayCaster(arena, 20000)
    worst = 0.0
    for origin in ([-2.0, 1.0, 1.0], [0.9, -0.4, 0.5], [0.0, 0.0, 2.2], [2.5, 1.5, 0.2]):
        dirs = rng.normal(size=(3, 20000)).astype(np.float32)
        dirs *= rng.uniform(0.3, 2.0, size=20000).astype(np.float32)
        t, face = caster.cast(np.array(origin), dirs)
        t_ref, face_ref = _reference_cast(arena, origin, dirs)
        assert np.all(face >= 0) and np.all(face_ref >= 0)
        worst = max(worst, float(np.max(np.abs(t - t_ref) * np.linalg.norm(dirs, axis=0))))
        assert np.mean(face == face_ref) > 0.999  # ties only on edges
    assert worst < 2e-6  # metres along the ray: float32 rounding only (measured 5.6e-7)


def test_ray_cast_reports_no_hit_outside_every_surface() -> None:
    arena = load_arena("paper")
    caster = RayCaster(arena, 3)
    dirs = np.array([[1.0, 0.0, 0.6], [0.0, 1.0, 0.8], [0.0, 0.0, 0.1]], np.float32)
    t, face = caster.cast(np.array([10.0, 10.0, 1.0]), dirs)  # outside the room, looking out
    assert np.all(t == NO_HIT_M) and np.all(face == -1)


def test_clearance_is_the_distance_to_the_nearest_surface() -> None:
    arena = load_arena("paper")
    points = np.array(
        [
            [-1.0, 0.0, 0.75],  # 0.7 m south of the box's south face
            [0.0, 0.0, 2.0],  # 0.5 m above the box top, 1.0 m below the ceiling
            [-2.9, 1.5, 1.5],  # 0.1 m from the south wall
            [0.0, 0.0, 0.5],  # inside the box: 0.3 m from its sides
            [0.7, 0.7, 1.0],  # beside a vertical edge of the box
        ]
    )
    expected = [0.7, 0.5, 0.1, -0.3, np.hypot(0.4, 0.4)]
    np.testing.assert_allclose(arena.clearance(points), expected, atol=1e-12)
    np.testing.assert_array_equal(
        arena.sphere_touches(points, 0.3), [False, False, True, True, False]
    )


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.pop("room"), "missing 'room'"),
        (lambda d: d["room"].pop("walls"), "missing 'walls'"),
        (lambda d: d["room"].update(max_m=[-4.0, 2.0, 3.0]), "must exceed"),
        (lambda d: d["boxes"][0].update(center_m=[2.9, 0.0, 0.75]), "does not fit"),
        (lambda d: d["boxes"][0].update(size_m=[0.6, -1.0, 1.5]), "positive"),
        (lambda d: d["room"]["floor"].update(rgb=[1.5, 0.0, 0.0]), "rgb and contrast"),
        (lambda d: d["room"]["floor"].update(shiny=True), "unknown texture keys"),
        (lambda d: d["room"].update(min_m=[0.0, 0.0]), "expected 3 numbers"),
        (lambda d: d.update(texel_m=0.0), "texel_m"),
    ],
)
def test_invalid_arenas_are_rejected_with_a_clear_message(edit, message: str) -> None:
    data = _paper_dict()
    edit(data)
    with pytest.raises(ArenaError, match=message):
        parse_arena(data, "test")


def test_load_errors(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ArenaError, match="not valid JSON"):
        load_arena(bad)
    with pytest.raises(ArenaError, match="does not exist"):
        load_arena(tmp_path / "absent.json")
    with pytest.raises(AssetError, match="does not exist"):
        load_arena("no_such_arena")


def test_assets_dir_override(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    assert assets_dir() == REPO_ROOT / "assets"
    (tmp_path / "arenas").mkdir()
    data = _paper_dict()
    data["name"] = "mine"
    (tmp_path / "arenas" / "mine.json").write_text(json.dumps(data))
    monkeypatch.setenv(ASSETS_ENV, str(tmp_path))
    assert load_arena("mine").name == "mine"
    assert asset_path("arenas", "mine.json").parent == tmp_path / "arenas"
    monkeypatch.setenv(ASSETS_ENV, str(tmp_path / "absent"))
    with pytest.raises(AssetError, match="HAPTELEOP_ASSETS"):
        assets_dir()
