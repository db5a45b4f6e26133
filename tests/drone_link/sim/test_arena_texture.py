"""Procedural face textures and their atlas."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from drone_link.sim.arena import FACE_UV_AXES, ArenaError, load_arena
from drone_link.sim.arena_texture import build_atlas, face_texture_shape, value_noise


def test_atlas_is_deterministic_and_every_face_has_its_own_pattern() -> None:
    arena = load_arena("paper")
    a, b = build_atlas(arena), build_atlas(arena)
    np.testing.assert_array_equal(a.image, b.image)
    faces = arena.faces()
    assert a.u_offset.shape == a.v_offset.shape == (len(faces),)
    # Walls 0 and 1 share texture parameters but not the pattern (seeded by face number).
    tile = [a.image[int(a.v_offset[i]) + 5 : int(a.v_offset[i]) + 45, 5:45] for i in (0, 1)]
    assert np.mean(np.abs(tile[0].astype(int) - tile[1].astype(int))) > 10.0


def test_texture_coordinates_of_face_corners_land_inside_their_tile() -> None:
    """Tiles are stacked in face order, each its interior texels plus a 1-texel border; a face's
    corners map to the centres of its first and last interior texels ± half a texel."""
    arena = load_arena("paper")
    atlas = build_atlas(arena)
    row = 0
    for index, face in enumerate(arena.faces()):
        rows, cols = face_texture_shape(face, arena.texel_m)
        x = np.array(face.u_range_m) * atlas.inv_texel + atlas.u_offset[index]
        y = np.array(face.v_range_m) * atlas.inv_texel + atlas.v_offset[index]
        np.testing.assert_allclose(x, [0.5, cols + 0.5], atol=1e-3)
        np.testing.assert_allclose(y, [row + 0.5, row + rows + 0.5], atol=1e-3)
        row += rows + 2
    assert row == atlas.image.shape[0]
    assert FACE_UV_AXES[2] == (0, 1)


def test_value_noise_range_and_correlation_length() -> None:
    rng = np.random.default_rng(1)
    fine = value_noise((200, 300), 2, rng)
    coarse = value_noise((200, 300), 16, rng)
    assert fine.shape == coarse.shape == (200, 300)
    assert fine.min() >= 0.0 and fine.max() <= 1.0
    step = [np.mean(np.abs(np.diff(n, axis=1))) for n in (fine, coarse)]
    assert step[0] > 4.0 * step[1]


def test_a_too_fine_texel_is_rejected() -> None:
    arena = dataclasses.replace(load_arena("paper"), texel_m=0.0001)
    with pytest.raises(ArenaError, match="raise texel_m"):
        build_atlas(arena)
