"""Procedural textures of the arena's faces, packed into one atlas image.

Each face gets a texture fixed to its world coordinates (so consecutive frames see the same
pattern where they overlap, as photometric odometry needs): a sum of ``octaves`` of value noise
(random values on a grid of cell ``feature_m · 2**k``, bicubically interpolated) plus an optional
checkerboard, times the face's base colour. Faces are stacked vertically in the atlas, each with
one texel of replicated border so bilinear lookup never bleeds into a neighbour.

Texture coordinates of a hit point ``p_W`` on face ``f`` (normal along ``axis``, in-plane W axes
``(a_u, a_v) = FACE_UV_AXES[axis]``) are ``x = p_W[a_u] / texel_m + u_offset[f]`` and
``y = p_W[a_v] / texel_m + v_offset[f]`` [texels], ready for ``cv2.remap``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from drone_link.sim.arena import Arena, ArenaError, Face

MAX_ATLAS_TEXELS = 32000
"""``cv2.remap`` addresses at most 32767 texels per side."""


@dataclass(frozen=True, eq=False)
class TextureAtlas:
    """All face textures in one uint8 RGB image, with per-face texel offsets.

    ``image`` (H, W, 3) uint8; ``u_offset``/``v_offset`` (n_faces,) float32 [texels];
    ``inv_texel`` = 1 / texel_m [texels/m].
    """

    image: np.ndarray
    u_offset: np.ndarray
    v_offset: np.ndarray
    inv_texel: float


def value_noise(shape: tuple[int, int], cell: int, rng: np.random.Generator) -> np.ndarray:
    """Value noise in [0, 1] of ``shape`` texels: uniform values every ``cell`` texels,
    bicubically interpolated (clipped to [0, 1])."""
    rows = -(-shape[0] // cell) + 1
    cols = -(-shape[1] // cell) + 1
    grid = rng.random((rows, cols), dtype=np.float32)
    up = cv2.resize(grid, (cols * cell, rows * cell), interpolation=cv2.INTER_CUBIC)
    return np.clip(up[: shape[0], : shape[1]], 0.0, 1.0)


def face_texture_shape(face: Face, texel_m: float) -> tuple[int, int]:
    """(rows, cols) of the texture of ``face`` at ``texel_m``, without its border."""
    cols = max(1, round((face.u_range_m[1] - face.u_range_m[0]) / texel_m))
    rows = max(1, round((face.v_range_m[1] - face.v_range_m[0]) / texel_m))
    return rows, cols


def face_texture(face: Face, texel_m: float, rng: np.random.Generator) -> np.ndarray:
    """The (rows, cols, 3) uint8 texture of ``face``: rows along its v axis, cols along u."""
    tex = face.texture
    rows, cols = face_texture_shape(face, texel_m)
    noise = np.zeros((rows, cols), np.float32)
    weights = 0.0
    for k in range(tex.octaves):
        cell = max(1, round(tex.feature_m * 2**k / texel_m))
        weight = 1.0 / (k + 1)
        noise += weight * value_noise((rows, cols), cell, rng)
        weights += weight
    shade = 1.0 + 2.0 * tex.contrast * (noise / weights - 0.5)
    if tex.checker_m > 0.0:
        u = face.u_range_m[0] + (np.arange(cols) + 0.5) * texel_m
        v = face.v_range_m[0] + (np.arange(rows) + 0.5) * texel_m
        odd = (np.floor(v / tex.checker_m)[:, None] + np.floor(u / tex.checker_m)[None]) % 2
        shade *= (1.0 - 0.35 * odd).astype(np.float32)
    rgb = shade[..., None] * np.asarray(tex.rgb, np.float32) * 255.0
    return np.clip(rgb, 0.0, 255.0).astype(np.uint8)


def build_atlas(arena: Arena) -> TextureAtlas:
    """Render every face texture of ``arena`` (deterministic: seeded by each texture's seed and
    the face number) and pack them into a :class:`TextureAtlas`."""
    faces = arena.faces()
    shapes = [face_texture_shape(face, arena.texel_m) for face in faces]
    width = max(cols for _, cols in shapes) + 2
    height = sum(rows for rows, _ in shapes) + 2 * len(faces)
    if max(width, height) > MAX_ATLAS_TEXELS:
        raise ArenaError(
            f"arena {arena.name}: texture atlas of {height}×{width} texels is too large; "
            "raise texel_m"
        )
    tiles = []
    for index, face in enumerate(faces):
        rng = np.random.default_rng([face.texture.seed, index])
        texture = face_texture(face, arena.texel_m, rng)
        tiles.append(cv2.copyMakeBorder(texture, 1, 1, 1, 1, cv2.BORDER_REPLICATE))
    image = np.zeros((height, width, 3), np.uint8)
    inv = 1.0 / arena.texel_m
    u_offset = np.empty(len(faces), np.float32)
    v_offset = np.empty(len(faces), np.float32)
    row = 0
    for index, (face, tile) in enumerate(zip(faces, tiles, strict=True)):
        image[row : row + tile.shape[0], : tile.shape[1]] = tile
        # Texel centre j of the tile sits at u_range_m[0] + (j - 1 + 0.5) * texel_m.
        u_offset[index] = 0.5 - face.u_range_m[0] * inv
        v_offset[index] = row + 0.5 - face.v_range_m[0] * inv
        row += tile.shape[0]
    return TextureAtlas(image, u_offset, v_offset, inv)
