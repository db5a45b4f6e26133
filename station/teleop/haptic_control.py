"""Control messages GUI → haptic process, checked at the boundary.

Every control message the haptic process receives goes through :func:`parse_control` before
anything acts on it: a message of the wrong shape, type or value (a hand target of length 1
or ``{}``, a NaN or infinite coordinate, a configuration message without a configuration, a
dead-man state given as a string) raises :class:`ControlError` with the reason, which the
process reports and counts instead of acting on it (:mod:`station.processes.haptic_server`).

Layout: one MessagePack map (decoded by the caller) with ``kind`` a :class:`ControlKind` and
the kind's fields:

=============== ============================================================================
kind            fields
=============== ============================================================================
``hand``        ``p_D``: None (the hand lets go) or 3 numbers [m, D] within
                :data:`HAND_TARGET_LIMIT_M` of the rest position
``deadman``     ``pressed``: true, false, or None (held while the hand holds the pad)
``forces``      ``on``: true or false
``config``      ``config``: ``dataclasses.asdict`` of a :class:`HapticLoopConfig`, every
                field of the dataclass and no other, numbers where numbers are expected
``mode``        ``request``: a :class:`~drone_link.messages.ModeRequestKind` value
``script_start``, ``stop``  no fields
=============== ============================================================================

Booleans are not numbers here (``True`` is no coordinate) and numbers are not booleans.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

from drone_link.messages import ModeRequestKind
from station.errors import StationError
from station.teleop.force_cue import ForceCueParams, Vec3
from station.teleop.haptic_loop import HapticLoopConfig
from station.teleop.mapping import MappingParams
from station.teleop.passivity import PassivityParams
from station.teleop.passivity_mode import PassivityMode

HAND_TARGET_LIMIT_M = 1.0
"""Largest hand target coordinate [m] (the workspace radius is 0.075 m; a target of 1e308
would overflow the mock's hand spring into NaN states and commands)."""


class ControlError(StationError, ValueError):
    """A control message that the haptic process does not act on; the text says why."""


class ControlKind(StrEnum):
    """Control messages GUI → loop."""

    HAND = "hand"
    DEADMAN = "deadman"
    FORCES = "forces"
    CONFIG = "config"
    MODE = "mode"
    SCRIPT_START = "script_start"
    STOP = "stop"


@dataclass(frozen=True)
class Control:
    """One checked control message; only the fields of its ``kind`` are set.

    p_D     : HAND, the hand's target [m, D] (finite) or None (let go).
    pressed : DEADMAN, forced dead-man state or None (held while the hand is).
    on      : FORCES, forces enabled.
    config  : CONFIG, the new loop configuration.
    request : MODE, the mode request for the drone.
    """

    kind: ControlKind
    p_D: Vec3 | None = None
    pressed: bool | None = None
    on: bool = False
    config: HapticLoopConfig | None = None
    request: ModeRequestKind | None = None


def _field(body: dict[str, Any], name: str, kind: ControlKind) -> Any:
    if name not in body:
        raise ControlError(f"{kind.value}: missing {name!r}")
    return body[name]


def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ControlError(f"{what} must be a number, got {value!r:.40}")
    return float(value)


def _bool(value: Any, what: str) -> bool:
    if not isinstance(value, bool):
        raise ControlError(f"{what} must be true or false, got {value!r:.40}")
    return value


def check_target(value: Any) -> Vec3 | None:
    """A hand target: None, or 3 finite numbers [m, D] within :data:`HAND_TARGET_LIMIT_M`."""
    if value is None:
        return None
    if not isinstance(value, list | tuple) or len(value) != 3:
        raise ControlError(f"hand: p_D must be 3 numbers or None, got {value!r:.60}")
    x, y, z = (_number(c, "hand: p_D") for c in value)
    if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(z)):
        raise ControlError(f"hand: p_D must be finite, got {value!r:.60}")
    if max(abs(x), abs(y), abs(z)) > HAND_TARGET_LIMIT_M:
        raise ControlError(
            f"hand: p_D must be within {HAND_TARGET_LIMIT_M} m of the rest position, "
            f"got {value!r:.60}"
        )
    return (x, y, z)


def _params(cls: type, data: Any, what: str, nested: dict[str, Any]) -> dict[str, Any]:
    """The keyword arguments of dataclass ``cls`` from ``data``: exactly its fields, numbers
    for ``float`` fields (or None for ``float | None``), integers for ``int`` fields,
    ``nested`` for the others."""
    if not isinstance(data, dict):
        raise ControlError(f"config: {what} must be a map, got {type(data).__name__}")
    fields = {f.name: str(f.type) for f in dataclasses.fields(cls)}
    if set(data) != set(fields):
        missing, extra = sorted(set(fields) - set(data)), sorted(map(str, set(data) - set(fields)))
        raise ControlError(f"config: {what}: missing {missing}, unknown {extra}")
    out = dict(nested)
    for name, annotation in fields.items():
        if name in nested:
            continue
        value = data[name]
        if annotation == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ControlError(f"config: {what}.{name} must be an integer, got {value!r:.40}")
            out[name] = value
        elif annotation == "float | None" and value is None:
            out[name] = None
        else:
            out[name] = _number(value, f"config: {what}.{name}")
    return out


def loop_config_from_dict(data: Any) -> HapticLoopConfig:
    """Rebuild a :class:`HapticLoopConfig` from ``dataclasses.asdict`` (checked: types here,
    ranges by the dataclasses)."""
    if not isinstance(data, dict):
        raise ControlError(f"config: expected a map, got {type(data).__name__}")
    mapping_args = _params(MappingParams, data.get("mapping"), "mapping", {})
    cue_args = _params(ForceCueParams, data.get("cue"), "cue", {})
    passivity_data = data.get("passivity")
    mode = passivity_data.get("mode") if isinstance(passivity_data, dict) else None
    if mode not in tuple(PassivityMode):
        raise ControlError(f"config: passivity.mode must be one of {list(map(str, PassivityMode))}")
    passivity_args = _params(
        PassivityParams, passivity_data, "passivity", {"mode": PassivityMode(mode)}
    )
    try:
        mapping, cue = MappingParams(**mapping_args), ForceCueParams(**cue_args)
        passivity = PassivityParams(**passivity_args)
        nested = {"mapping": mapping, "cue": cue, "passivity": passivity}
        return HapticLoopConfig(**_params(HapticLoopConfig, data, "loop", nested))
    except ControlError:
        raise
    except ValueError as exc:  # the dataclasses' range checks
        raise ControlError(f"config: {exc}") from exc


def parse_control(body: Any) -> Control:
    """The checked :class:`Control` of one decoded control message (see the module doc);
    raises :class:`ControlError` with the reason."""
    if not isinstance(body, dict):
        raise ControlError(f"expected a map, got {type(body).__name__}")
    try:
        kind = ControlKind(body.get("kind", ""))
    except (TypeError, ValueError):
        raise ControlError(f"unknown control kind {body.get('kind')!r:.40}") from None
    if kind is ControlKind.HAND:
        return Control(kind, p_D=check_target(_field(body, "p_D", kind)))
    if kind is ControlKind.DEADMAN:
        pressed = _field(body, "pressed", kind)
        return Control(kind, pressed=None if pressed is None else _bool(pressed, "deadman"))
    if kind is ControlKind.FORCES:
        return Control(kind, on=_bool(_field(body, "on", kind), "forces: on"))
    if kind is ControlKind.CONFIG:
        return Control(kind, config=loop_config_from_dict(_field(body, "config", kind)))
    if kind is ControlKind.MODE:
        request = _field(body, "request", kind)
        try:
            return Control(kind, request=ModeRequestKind(request))
        except (TypeError, ValueError):
            raise ControlError(f"mode: unknown request {request!r:.40}") from None
    return Control(kind)
