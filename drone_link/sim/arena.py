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

:class:`RayCaster` intersects many rays at once (slab method, vectorised, no per-pixel Python);
:meth:`Arena.clearance` and :meth:`Arena.sphere_touches` answer collision queries.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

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


class RayCaster:
    """Nearest intersection of a bundle of rays with an arena, vectorised over rays.

    Rays are ``origin_W + t * dirs_W[:, i]``; directions need not be unit, so ``t`` is in units
    of the direction's length (a camera passes directions with ``z_C = 1`` and gets depth).
    Buffers are preallocated for ``n_rays``; :meth:`cast` returns views of them, overwritten by
    the next call.
    """

    def __init__(self, arena: Arena, n_rays: int) -> None:
        self.arena = arena
        self.n_rays = n_rays
        self._room_lo = np.asarray(arena.room.min_m, dtype=np.float32)
        self._room_hi = np.asarray(arena.room.max_m, dtype=np.float32)
        self._boxes = [
            (b.min_m.astype(np.float32), b.max_m.astype(np.float32)) for b in arena.boxes
        ]
        self._inv = np.empty((3, n_rays), np.float32)
        self._ta = np.empty((3, n_rays), np.float32)
        self._tb = np.empty((3, n_rays), np.float32)
        self._tn = np.empty((3, n_rays), np.float32)
        self._near = np.empty(n_rays, np.float32)
        self._far = np.empty(n_rays, np.float32)
        self._t = np.empty(n_rays, np.float32)
        self._face = np.empty(n_rays, np.int16)
        self._positive = np.empty((3, n_rays), bool)
        self._mask = np.empty(n_rays, bool)

    def cast(self, origin_W: np.ndarray, dirs_W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ray parameter ``t`` (N,) float32 of the first hit (``NO_HIT_M`` if none) and the hit
        face index (N,) int16 (−1 if none) for rays from ``origin_W`` (3,) along ``dirs_W``
        (3, N) float32. The origin must be inside the room and outside every box."""
        o = np.asarray(origin_W, dtype=np.float32)
        inv, ta, tb, pos = self._inv, self._ta, self._tb, self._positive
        with np.errstate(divide="ignore"):
            np.divide(1.0, dirs_W, out=inv)
        np.greater(inv, 0.0, out=pos)
        # Room from inside: exit parameter per axis is the larger of the two slab parameters.
        np.multiply((self._room_lo - o)[:, None], inv, out=ta)
        np.multiply((self._room_hi - o)[:, None], inv, out=tb)
        np.maximum(ta, tb, out=ta)
        t, face = self._t, self._face
        t[:] = ta[0]
        face[:] = pos[0]
        for axis in (1, 2):
            np.less(ta[axis], t, out=self._mask)
            np.copyto(t, ta[axis], where=self._mask)
            np.copyto(face, (2 * axis + pos[axis]).astype(np.int16), where=self._mask)
        np.copyto(t, NO_HIT_M, where=~((t > 0.0) & (t < NO_HIT_M)))  # behind, NaN or inf
        for index, (lo, hi) in enumerate(self._boxes):
            self._cast_box(o, lo, hi, 6 + 6 * index)
        np.copyto(face, -1, where=t >= NO_HIT_M)
        return t, face

    def _cast_box(self, o: np.ndarray, lo: np.ndarray, hi: np.ndarray, first_face: int) -> None:
        inv, ta, tb, tn = self._inv, self._ta, self._tb, self._tn
        near, far, hit = self._near, self._far, self._mask
        np.multiply((lo - o)[:, None], inv, out=ta)
        np.multiply((hi - o)[:, None], inv, out=tb)
        np.minimum(ta, tb, out=tn)
        np.maximum(ta, tb, out=tb)
        np.maximum(tn[0], tn[1], out=near)
        np.maximum(near, tn[2], out=near)
        np.minimum(tb[0], tb[1], out=far)
        np.minimum(far, tb[2], out=far)
        np.less_equal(near, far, out=hit)
        hit &= near > 0.0
        hit &= near < self._t
        idx = np.flatnonzero(hit)
        if idx.size == 0:
            return
        # Entry face: the axis whose near slab parameter is the largest; entering through the
        # ``min`` side when the direction is positive along it.
        t_hit = near[idx]
        axis = np.where(tn[0, idx] >= t_hit, 0, np.where(tn[1, idx] >= t_hit, 1, 2))
        side = 1 - self._positive[axis, idx]
        self._t[idx] = t_hit
        self._face[idx] = first_face + 2 * axis + side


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
