"""The arena of the simulator: an axis-aligned room with axis-aligned boxes in it (paper §4,
docs/references.md [R-ARENA]).

An arena is a JSON file in ``assets/arenas/`` (format in docs/simulator.md, "Arena and
camera"): a room ``[min_m, max_m]`` in world W (NWU, metres) seen from inside, with textures for
its floor, ceiling and walls, and boxes ``center_m``/``size_m`` seen from outside, each with a
texture. :func:`load_arena` validates the file into frozen dataclasses.

Every surface is a *face*: an axis-aligned rectangle with its normal along W axis ``axis`` at
``plane_m``. Faces are numbered: the room's six first (``2 * axis + side``, side 0 at ``min``,
1 at ``max``), then six per box in the same order. A face's in-plane texture coordinates are the
two other W axes in increasing order (``FACE_UV_AXES``).

:class:`RayCaster` intersects many rays at once (slab method, compiled: :func:`cast_ray` per ray);
:meth:`Arena.clearance` and :meth:`Arena.sphere_touches` answer collision queries.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numba
import numpy as np

from drone_link.assets import asset_path
from drone_link.errors import DroneLinkError

FACE_UV_AXES: tuple[tuple[int, int], ...] = ((1, 2), (0, 2), (0, 1))
"""In-plane (u, v) W axes of a face whose normal is along W axis 0, 1 or 2."""

NO_HIT_M = 1.0e6
"""Ray parameter reported for a ray that hits nothing [m]."""


class ArenaError(DroneLinkError, ValueError):
    """An arena file is missing, malformed or geometrically inconsistent."""


@dataclass(frozen=True)
class Texture:
    """Procedural albedo of a surface (see :mod:`drone_link.sim.arena_texture`).

    ``rgb`` base colour in [0, 1]; ``contrast`` in [0, 1] of the value noise; ``feature_m`` the
    finest noise cell [m] (each of ``octaves`` doubles it); ``checker_m`` the side of a
    checkerboard square [m], 0 for none; ``seed`` of the noise.
    """

    rgb: tuple[float, float, float]
    contrast: float = 0.6
    feature_m: float = 0.02
    octaves: int = 4
    checker_m: float = 0.0
    seed: int = 0


@dataclass(frozen=True)
class Room:
    """The room, seen from inside: the axis-aligned box ``[min_m, max_m]`` in W [m]."""

    min_m: tuple[float, float, float]
    max_m: tuple[float, float, float]
    floor: Texture
    ceiling: Texture
    walls: Texture


@dataclass(frozen=True)
class Box:
    """An axis-aligned box obstacle, seen from outside: centre and full size in W [m]."""

    name: str
    center_m: tuple[float, float, float]
    size_m: tuple[float, float, float]
    texture: Texture

    @property
    def min_m(self) -> np.ndarray:
        return np.asarray(self.center_m) - 0.5 * np.asarray(self.size_m)

    @property
    def max_m(self) -> np.ndarray:
        return np.asarray(self.center_m) + 0.5 * np.asarray(self.size_m)


@dataclass(frozen=True)
class Face:
    """One textured rectangle: normal along W ``axis`` at ``plane_m``, spanning
    ``u_range_m`` × ``v_range_m`` along the axes ``FACE_UV_AXES[axis]``."""

    axis: int
    plane_m: float
    u_range_m: tuple[float, float]
    v_range_m: tuple[float, float]
    texture: Texture


@dataclass(frozen=True)
class Arena:
    """A room and its boxes; ``texel_m`` is the texture resolution [m]."""

    name: str
    room: Room
    boxes: tuple[Box, ...]
    texel_m: float = 0.01
    description: str = ""

    def faces(self) -> tuple[Face, ...]:
        """Every face, numbered as in the module docstring."""
        out: list[Face] = []
        lo, hi = np.asarray(self.room.min_m), np.asarray(self.room.max_m)
        for axis in range(3):
            for side, plane in enumerate((lo[axis], hi[axis])):
                if axis == 2:
                    tex = self.room.floor if side == 0 else self.room.ceiling
                else:
                    tex = self.room.walls
                out.append(_face(axis, float(plane), lo, hi, tex))
        for box in self.boxes:
            blo, bhi = box.min_m, box.max_m
            for axis in range(3):
                for plane in (blo[axis], bhi[axis]):
                    out.append(_face(axis, float(plane), blo, bhi, box.texture))
        return tuple(out)

    def clearance(self, p_W: np.ndarray) -> np.ndarray:
        """Distance [m] from points ``p_W`` (…, 3) to the nearest surface: positive in free
        space, negative inside a box or outside the room."""
        p = np.asarray(p_W, dtype=float)
        d = np.minimum(p - np.asarray(self.room.min_m), np.asarray(self.room.max_m) - p).min(-1)
        for box in self.boxes:
            q = np.abs(p - np.asarray(box.center_m)) - 0.5 * np.asarray(box.size_m)
            outside = np.linalg.norm(np.maximum(q, 0.0), axis=-1)
            d = np.minimum(d, outside + np.minimum(q.max(-1), 0.0))
        return d

    def sphere_touches(self, p_W: np.ndarray, radius_m: float) -> np.ndarray:
        """True where a sphere of ``radius_m`` centred at ``p_W`` (…, 3) touches a surface."""
        return self.clearance(p_W) <= radius_m


def _face(axis: int, plane: float, lo: np.ndarray, hi: np.ndarray, tex: Texture) -> Face:
    ua, va = FACE_UV_AXES[axis]
    return Face(axis, plane, (float(lo[ua]), float(hi[ua])), (float(lo[va]), float(hi[va])), tex)


@numba.njit(cache=True, error_model="numpy", inline="always")
def cast_ray(
    room_lo: np.ndarray,
    room_hi: np.ndarray,
    boxes: np.ndarray,
    ox: float,
    oy: float,
    oz: float,
    dx: float,
    dy: float,
    dz: float,
) -> tuple[float, int]:
    """Ray parameter ``t`` of the first hit (``NO_HIT_M`` if none) and the hit face (−1 if
    none) of the ray ``o + t d`` (``d`` need not be unit) in the room ``room_lo``–``room_hi``
    (3,) with ``boxes`` (n, 6: min then max corner). The origin must be inside the room and
    outside every box."""
    ix, iy, iz = 1.0 / dx, 1.0 / dy, 1.0 / dz
    # Room from inside: exit parameter per axis is the larger of the two slab parameters
    # (that of the max side when the direction is positive along the axis). Both slab
    # parameters of every axis are computed and the min/max taken without branches on the
    # direction's signs, which vary from ray to ray (the same numbers as picking the side).
    tx = max((room_lo[0] - ox) * ix, (room_hi[0] - ox) * ix)
    ty = max((room_lo[1] - oy) * iy, (room_hi[1] - oy) * iy)
    tz = max((room_lo[2] - oz) * iz, (room_hi[2] - oz) * iz)
    t, face = tx, 1 if ix > 0.0 else 0
    if ty < t:
        t, face = ty, 3 if iy > 0.0 else 2
    if tz < t:
        t, face = tz, 5 if iz > 0.0 else 4
    if not (t > 0.0 and t < NO_HIT_M):  # behind, NaN or inf
        t = NO_HIT_M
    for b in range(boxes.shape[0]):
        # Slab parameters of the near (entry) and far side per axis.
        x0, x1 = (boxes[b, 0] - ox) * ix, (boxes[b, 3] - ox) * ix
        y0, y1 = (boxes[b, 1] - oy) * iy, (boxes[b, 4] - oy) * iy
        z0, z1 = (boxes[b, 2] - oz) * iz, (boxes[b, 5] - oz) * iz
        nx, ny, nz = min(x0, x1), min(y0, y1), min(z0, z1)
        near = max(nx, ny, nz)
        far = min(max(x0, x1), max(y0, y1), max(z0, z1))
        if near <= far and near > 0.0 and near < t:
            t = near
            # Entry face: the first axis whose near slab parameter is the largest, through
            # the ``min`` side when the direction is positive along it.
            if nx >= near:
                face = 6 + 6 * b + (0 if ix > 0.0 else 1)
            elif ny >= near:
                face = 8 + 6 * b + (0 if iy > 0.0 else 1)
            else:
                face = 10 + 6 * b + (0 if iz > 0.0 else 1)
    if t >= NO_HIT_M:
        face = -1
    return t, face


@numba.njit(cache=True, error_model="numpy")
def _cast_rays(
    room_lo: np.ndarray,
    room_hi: np.ndarray,
    boxes: np.ndarray,
    o: np.ndarray,
    dirs: np.ndarray,
    t_out: np.ndarray,
    face_out: np.ndarray,
) -> None:
    for i in range(dirs.shape[1]):
        t_out[i], face_out[i] = cast_ray(
            room_lo, room_hi, boxes, o[0], o[1], o[2], dirs[0, i], dirs[1, i], dirs[2, i]
        )


class RayCaster:
    """Nearest intersection of a bundle of rays with an arena (:func:`cast_ray` per ray).

    Rays are ``origin_W + t * dirs_W[:, i]``; directions need not be unit, so ``t`` is in units
    of the direction's length (a camera passes directions with ``z_C = 1`` and gets depth).
    Buffers are preallocated for ``n_rays``; :meth:`cast` returns views of them, overwritten by
    the next call.
    """

    def __init__(self, arena: Arena, n_rays: int) -> None:
        self.arena = arena
        self.n_rays = n_rays
        self.room_lo = np.asarray(arena.room.min_m, dtype=float)
        self.room_hi = np.asarray(arena.room.max_m, dtype=float)
        self.boxes = np.array([[*b.min_m, *b.max_m] for b in arena.boxes], dtype=float).reshape(
            -1, 6
        )
        """Per box its min and max corner [m] (n, 6)."""
        self._t = np.empty(n_rays, np.float32)
        self._face = np.empty(n_rays, np.int16)

    def cast(self, origin_W: np.ndarray, dirs_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ray parameter ``t`` (N,) float32 of the first hit (``NO_HIT_M`` if none) and the hit
        face index (N,) int16 (−1 if none) for rays from ``origin_W`` (3,) along ``dirs_W``
        (3, N) float32. The origin must be inside the room and outside every box."""
        _cast_rays(
            self.room_lo,
            self.room_hi,
            self.boxes,
            np.asarray(origin_W, dtype=float),
            dirs_W,
            self._t,
            self._face,
        )
        return self._t, self._face


def _triple(value: Any, what: str, positive: bool = False) -> tuple[float, float, float]:
    try:
        x, y, z = (float(c) for c in value)
    except (TypeError, ValueError) as exc:
        raise ArenaError(f"{what}: expected 3 numbers, got {value!r}") from exc
    out = (x, y, z)
    if not all(np.isfinite(out)) or (positive and min(out) <= 0.0):
        raise ArenaError(f"{what}: expected {'positive ' if positive else ''}finite numbers")
    return out


def _texture(data: Any, what: str) -> Texture:
    if not isinstance(data, dict):
        raise ArenaError(f"{what}: expected a texture object, got {data!r}")
    unknown = set(data) - {"rgb", "contrast", "feature_m", "octaves", "checker_m", "seed"}
    if unknown:
        raise ArenaError(f"{what}: unknown texture keys {sorted(unknown)}")
    if "rgb" not in data:
        raise ArenaError(f"{what}: texture needs 'rgb'")
    try:
        tex = Texture(
            rgb=_triple(data["rgb"], f"{what}.rgb"),
            contrast=float(data.get("contrast", 0.6)),
            feature_m=float(data.get("feature_m", 0.02)),
            octaves=int(data.get("octaves", 4)),
            checker_m=float(data.get("checker_m", 0.0)),
            seed=int(data.get("seed", 0)),
        )
    except (TypeError, ValueError) as exc:
        raise ArenaError(f"{what}: {exc}") from exc
    if not (min(tex.rgb) >= 0.0 and max(tex.rgb) <= 1.0 and 0.0 <= tex.contrast <= 1.0):
        raise ArenaError(f"{what}: rgb and contrast must lie in [0, 1]")
    if tex.feature_m <= 0.0 or tex.octaves < 1 or tex.checker_m < 0.0:
        raise ArenaError(f"{what}: need feature_m > 0, octaves >= 1, checker_m >= 0")
    return tex


def parse_arena(data: Any, source: str = "arena") -> Arena:
    """Validate a decoded arena mapping into an :class:`Arena`; raises :class:`ArenaError`."""
    if not isinstance(data, dict):
        raise ArenaError(f"{source}: expected a JSON object")
    for key in ("name", "room"):
        if key not in data:
            raise ArenaError(f"{source}: missing {key!r}")
    room_data = data["room"]
    if not isinstance(room_data, dict):
        raise ArenaError(f"{source}: 'room' must be an object")
    for key in ("min_m", "max_m", "floor", "ceiling", "walls"):
        if key not in room_data:
            raise ArenaError(f"{source}: room is missing {key!r}")
    room = Room(
        min_m=_triple(room_data["min_m"], f"{source}: room.min_m"),
        max_m=_triple(room_data["max_m"], f"{source}: room.max_m"),
        floor=_texture(room_data["floor"], f"{source}: room.floor"),
        ceiling=_texture(room_data["ceiling"], f"{source}: room.ceiling"),
        walls=_texture(room_data["walls"], f"{source}: room.walls"),
    )
    lo, hi = np.asarray(room.min_m), np.asarray(room.max_m)
    if np.any(hi <= lo):
        raise ArenaError(f"{source}: room.max_m must exceed room.min_m on every axis")
    boxes = []
    box_list = data.get("boxes", [])
    if not isinstance(box_list, list):
        raise ArenaError(f"{source}: 'boxes' must be a list")
    for i, b in enumerate(box_list):
        what = f"{source}: boxes[{i}]"
        if not isinstance(b, dict) or not {"center_m", "size_m", "texture"} <= set(b):
            raise ArenaError(f"{what}: needs center_m, size_m and texture")
        box = Box(
            name=str(b.get("name", f"box{i}")),
            center_m=_triple(b["center_m"], f"{what}.center_m"),
            size_m=_triple(b["size_m"], f"{what}.size_m", positive=True),
            texture=_texture(b["texture"], f"{what}.texture"),
        )
        if np.any(box.min_m < lo - 1e-9) or np.any(box.max_m > hi + 1e-9):
            raise ArenaError(f"{what} ({box.name}) does not fit inside the room")
        boxes.append(box)
    texel = float(data.get("texel_m", 0.01))
    if not 0.0 < texel <= 0.1:
        raise ArenaError(f"{source}: texel_m must be in (0, 0.1] m")
    return Arena(
        name=str(data["name"]),
        room=room,
        boxes=tuple(boxes),
        texel_m=texel,
        description=str(data.get("description", "")),
    )


def load_arena(name_or_path: str | Path) -> Arena:
    """Load an arena by name (``assets/arenas/<name>.json``) or from a file path."""
    path = Path(name_or_path)
    if path.suffix != ".json":
        path = asset_path("arenas", f"{name_or_path}.json")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError as exc:
        raise ArenaError(f"arena file {path} does not exist") from exc
    except json.JSONDecodeError as exc:
        raise ArenaError(f"{path}: not valid JSON ({exc})") from exc
    return parse_arena(data, str(path))
