"""Operator settings of the station (gains, device, arena, display) and their per-user file.

The file is JSON at ``$XDG_CONFIG_HOME/hapteleop/settings.json`` (``~/.config/...`` when the
variable is unset or not absolute), one key per :class:`Settings` field plus ``"version"``.

Safety of the user's file:

* :func:`load_settings` never writes. A missing file gives the defaults; a corrupt file (not
  JSON, wrong types, out-of-range values) raises :class:`SettingsError` naming the file and the
  key, and the file is left as it is.
* :func:`save_settings` writes a temporary file beside the target, fsyncs it and renames it over
  the target (atomic on POSIX), so a crash leaves the old or the new file, never half of one.
  Keys it does not know (from a newer version) are carried over. A corrupt existing file is
  first renamed to ``settings.json.corrupt-<UTC time>`` and that path is returned.

Settings hold no vehicle number: what belongs to the vehicle (the camera's depth range, …)
comes from the drone over the link (``/drone/camera_info``). Keys of earlier versions that
held one (:data:`RETIRED_KEYS`) are ignored with a note when read and dropped when saved.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from haptics.device import DeviceKind
from station.errors import StationError
from station.teleop.force_cue import ForceCueParams
from station.teleop.haptic_loop import HapticLoopConfig
from station.teleop.mapping import MappingParams

SETTINGS_VERSION = 1
"""Layout version written as ``"version"`` (independent of the package version)."""


RETIRED_KEYS: dict[str, str] = {
    "depth_min_m": "the depth colour scale follows the drone's camera range (camera_info)",
    "depth_max_m": "the depth colour scale follows the drone's camera range (camera_info)",
}
"""Keys earlier versions wrote, and why they are ignored now."""

_MAPPING, _CUE = MappingParams(), ForceCueParams()
"""The defaults of the gains are the mapping's and the cue's (one definition each)."""


class SettingsError(StationError):
    """A settings file is unreadable or holds invalid values, or a value is out of range."""


@dataclass(frozen=True)
class Settings:
    """Everything the operator can change in the settings dialog (SI units).

    k_v                 : velocity gain of eq. 6–8 [1/s] (default: :class:`MappingParams`').
    k_psi               : yaw-rate gain of eq. 10 [rad/(s·m)] (default: :class:`MappingParams`').
    force_k_p_N_per_m   : K_p of the force cue f = K_p p + K_d ṗ − w K_e M⁺(c − ĉ)
                          (:mod:`station.teleop.force_cue`; ≤ 0, centring spring; default
                          :class:`ForceCueParams`', the lab's, docs/references.md
                          [R-HAPTIC-CUE-LAB]).
    force_k_d_Ns_per_m  : K_d, local damping (≤ 0; default :class:`ForceCueParams`').
    force_k_e_N_per_m   : K_e, push back when the UAV does not follow (≥ 0; default
                          :class:`ForceCueParams`').
    device              : haptic device behind the station (omega.6 or the mock).
    arena               : arena name for training (``assets/arenas/<name>.json``).
    deadman_button      : bit of ``HapticState.buttons`` that is the dead-man switch (0–15).
    plot_window_s       : width of the scrolling plots [s].
    trainee             : the trainee's name in the training history (empty: the login
                          name; :mod:`station.training.history`).
    """

    k_v: float = _MAPPING.k_v
    k_psi: float = _MAPPING.k_psi
    force_k_p_N_per_m: float = _CUE.k_p_N_per_m
    force_k_d_Ns_per_m: float = _CUE.k_d_Ns_per_m
    force_k_e_N_per_m: float = _CUE.k_e_N_per_m
    device: DeviceKind = DeviceKind.MOCK
    arena: str = "paper"
    deadman_button: int = 0
    plot_window_s: float = 20.0
    trainee: str = ""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.type == "float" and not math.isfinite(value):
                raise SettingsError(f"{f.name} must be a finite number, got {value!r}")
        checks = (
            ("k_v", self.k_v > 0.0, "> 0"),
            ("k_psi", self.k_psi > 0.0, "> 0"),
            ("force_k_p_N_per_m", self.force_k_p_N_per_m <= 0.0, "<= 0"),
            ("force_k_d_Ns_per_m", self.force_k_d_Ns_per_m <= 0.0, "<= 0"),
            ("force_k_e_N_per_m", self.force_k_e_N_per_m >= 0.0, ">= 0"),
            ("deadman_button", 0 <= self.deadman_button <= 15, "in 0..15"),
            ("plot_window_s", 1.0 <= self.plot_window_s <= 600.0, "in [1, 600]"),
            ("arena", bool(self.arena.strip()), "a non-empty name"),
        )
        for name, ok, what in checks:
            if not ok:
                raise SettingsError(f"{name} must be {what}, got {getattr(self, name)!r}")

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready mapping (enums as their values) with ``"version"``."""
        out: dict[str, Any] = {"version": SETTINGS_VERSION}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.name] = value.value if isinstance(value, DeviceKind) else value
        return out

    @classmethod
    def from_dict(
        cls,
        data: Mapping[str, Any],
        source: str = "settings",
        note: Callable[[str], None] | None = None,
    ) -> Settings:
        """Build from a mapping; missing keys take defaults, unknown keys are ignored, and
        each key of :data:`RETIRED_KEYS` present is passed to ``note`` as one line.

        Raises :class:`SettingsError` naming ``source`` and the key on a wrong type or value.
        """
        if not isinstance(data, Mapping):
            raise SettingsError(f"{source}: expected a JSON object, got {type(data).__name__}")
        version = data.get("version", SETTINGS_VERSION)
        if not isinstance(version, int) or isinstance(version, bool) or version > SETTINGS_VERSION:
            raise SettingsError(
                f"{source}: version {version!r} is not supported (this hapteleop writes "
                f"{SETTINGS_VERSION})"
            )
        for key in sorted(RETIRED_KEYS.keys() & data.keys()):
            if note is not None:
                note(f"{source}: {key} is ignored: {RETIRED_KEYS[key]}")
        kwargs: dict[str, Any] = {}
        for f in dataclasses.fields(cls):
            if f.name in data:
                kwargs[f.name] = _convert(data[f.name], f.type, f"{source}: {f.name}")
        try:
            return cls(**kwargs)
        except SettingsError as exc:
            raise SettingsError(f"{source}: {exc}") from exc


def loop_config_from_settings(settings: Settings, base: HapticLoopConfig) -> HapticLoopConfig:
    """``base`` with the operator's gains (k_v, k_ψ of eq. 6–10; K_p, K_d, K_e of the cue) and
    dead-man bit from the settings dialog. The lab's λ has no setting: the mapping's M⁺ plays
    the role of its 1/λ (see :mod:`station.teleop.force_cue`)."""
    mapping = dataclasses.replace(base.mapping, k_v=settings.k_v, k_psi=settings.k_psi)
    cue = dataclasses.replace(
        base.cue,
        k_p_N_per_m=settings.force_k_p_N_per_m,
        k_d_Ns_per_m=settings.force_k_d_Ns_per_m,
        k_e_N_per_m=settings.force_k_e_N_per_m,
    )
    return dataclasses.replace(
        base, mapping=mapping, cue=cue, deadman_button=settings.deadman_button
    )


def _convert(value: Any, annotation: Any, what: str) -> Any:
    if annotation == "float":
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise SettingsError(f"{what} must be a number, got {value!r}")
        return float(value)
    if annotation == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise SettingsError(f"{what} must be an integer, got {value!r}")
        return value
    if annotation == "str":
        if not isinstance(value, str):
            raise SettingsError(f"{what} must be a string, got {value!r}")
        return value
    try:
        return DeviceKind(value)
    except ValueError as exc:
        choices = ", ".join(k.value for k in DeviceKind)
        raise SettingsError(f"{what} must be one of {choices}, got {value!r}") from exc


def settings_path(environ: Mapping[str, str] | None = None) -> Path:
    """``$XDG_CONFIG_HOME/hapteleop/settings.json``, or ``~/.config/hapteleop/settings.json``
    when ``XDG_CONFIG_HOME`` is unset, empty or relative (XDG Base Directory rules)."""
    env = os.environ if environ is None else environ
    base = env.get("XDG_CONFIG_HOME", "")
    root = Path(base) if base and Path(base).is_absolute() else Path.home() / ".config"
    return root / "hapteleop" / "settings.json"


def _read_json(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise SettingsError(f"{path}: not UTF-8 text ({exc}); the file was not changed") from exc
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise SettingsError(
            f"{path}: not valid JSON (line {exc.lineno}, column {exc.colno}: {exc.msg}); "
            "fix or delete it, the file was not changed"
        ) from exc


def _note_on_stderr(text: str) -> None:
    print(f"station: {text}", file=sys.stderr)


def load_settings(
    path: Path | None = None, note: Callable[[str], None] = _note_on_stderr
) -> Settings:
    """The settings in ``path`` (default :func:`settings_path`); defaults if it does not exist.
    Retired keys in the file are ignored, each with one line to ``note`` (stderr).

    Raises :class:`SettingsError` on a corrupt file (never modifies it), ``OSError`` when it
    cannot be read.
    """
    path = settings_path() if path is None else path
    if not path.exists():
        return Settings()
    return Settings.from_dict(_read_json(path), str(path), note)


def save_settings(settings: Settings, path: Path | None = None) -> Path | None:
    """Write ``settings`` to ``path`` atomically, keeping keys this version does not know
    (except the retired ones).

    Returns the path the previous file was moved to when it was corrupt (else None).
    """
    path = settings_path() if path is None else path
    path.parent.mkdir(parents=True, exist_ok=True)
    data: dict[str, Any] = {}
    moved: Path | None = None
    if path.exists():
        try:
            old = _read_json(path)
        except SettingsError:
            old = None
        if isinstance(old, dict):
            data.update((k, v) for k, v in old.items() if k not in RETIRED_KEYS)
        else:
            stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
            moved = path.with_name(f"{path.name}.corrupt-{stamp}")
            os.replace(path, moved)
    data.update(settings.to_dict())
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(data, f, indent=2, sort_keys=True)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return moved
