"""Fixtures of the haptics tests: the simulated SDK (tests/fixtures/fake_dhd.c), built on demand
with gcc and loaded through the same loader path as a user's SDK (``HAPTELEOP_DHD_LIBRARY``)."""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from collections.abc import Iterator
from ctypes import POINTER, c_double, c_int, c_uint
from pathlib import Path

import pytest

from haptics.dhd import ENV_LIBRARY, ENV_SDK_ROOT, DhdLibrary, load_library

FIXTURES = Path(__file__).resolve().parents[1] / "fixtures"
SOURCE = FIXTURES / "fake_dhd.c"
FAKE_LIB = FIXTURES / "build" / "libdhd.so.3"
FAKE_OLD_LIB = FIXTURES / "build" / "old" / "libdhd.so.3"


class FakeHooks:
    """The test hooks of the fake SDK (``fake*`` symbols), typed."""

    def __init__(self, path: Path) -> None:
        lib = ctypes.CDLL(str(path))
        self._lib = lib
        P3 = POINTER(c_double)
        for name, res, args in (
            ("fakeReset", None, ()),
            ("fakeSetDeviceCount", None, (c_int,)),
            ("fakeSetOpenError", None, (c_int,)),
            ("fakeSetSystemType", None, (c_int,)),
            ("fakeSetSuccessCode", None, (c_int,)),
            ("fakeSetButtons", None, (c_uint,)),
            ("fakeDisconnect", None, ()),
            ("fakeSetManualTime", None, (c_int, c_double)),
            ("fakeAdvance", None, (c_double,)),
            ("fakeSetDynamics", None, (c_double, c_double, c_double)),
            ("fakeSetPosition", None, (c_double, c_double, c_double)),
            ("fakeSetHand", None, (c_double, c_double, c_double, c_double)),
            ("fakeGetState", None, (P3, P3, P3)),
            ("fakeGetCommandedForce", None, (P3,)),
            ("fakeGetFlags", c_int, ()),
            ("fakeGetMaxForceRaw", c_double, ()),
            ("fakeGetForceCalls", c_int, ()),
        ):
            f = getattr(lib, name)
            f.restype = res
            f.argtypes = list(args)
            setattr(self, name[4].lower() + name[5:], f)

    def state(self) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
        """(p, v, applied force) of the simulated handle, SDK frame."""
        p, v, f = (c_double * 3)(), (c_double * 3)(), (c_double * 3)()
        self.getState(p, v, f)
        return tuple(p), tuple(v), tuple(f)

    def commanded_force(self) -> tuple[float, ...]:
        """The last dhdSetForce arguments [N, SDK frame]."""
        f = (c_double * 3)()
        self.getCommandedForce(f)
        return tuple(f)

    def flags(self) -> dict[str, bool]:
        """open / force / gravity / brakes."""
        bits = self.getFlags()
        names = ("open", "force", "gravity", "brakes")
        return {name: bool(bits >> i & 1) for i, name in enumerate(names)}


def _build() -> None:
    if shutil.which("gcc") is None:
        pytest.skip("gcc not found: cannot build the simulated SDK (apt-get install gcc)")
    result = subprocess.run(
        ["bash", str(FIXTURES / "build.sh")], capture_output=True, text=True, timeout=120
    )
    if result.returncode != 0:
        pytest.fail(f"tests/fixtures/build.sh failed:\n{result.stderr}")


@pytest.fixture(scope="session")
def fake_lib_paths() -> tuple[Path, Path]:
    """(SDK 3.17 fake, SDK 3.9 fake): built when missing or older than their sources."""
    newest_source = max(SOURCE.stat().st_mtime, (FIXTURES / "build.sh").stat().st_mtime)
    if any(not p.is_file() or p.stat().st_mtime < newest_source for p in (FAKE_LIB, FAKE_OLD_LIB)):
        _build()
    return FAKE_LIB, FAKE_OLD_LIB


@pytest.fixture
def fake_env(monkeypatch: pytest.MonkeyPatch, fake_lib_paths: tuple[Path, Path]) -> Path:
    """``HAPTELEOP_DHD_LIBRARY`` set to the fake SDK (``FDSDK`` unset); returns its path."""
    monkeypatch.setenv(ENV_LIBRARY, str(fake_lib_paths[0]))
    monkeypatch.delenv(ENV_SDK_ROOT, raising=False)
    return fake_lib_paths[0]


@pytest.fixture
def hooks(fake_lib_paths: tuple[Path, Path]) -> Iterator[FakeHooks]:
    """The fake's test hooks, reset, with the manual clock at t = 0."""
    h = FakeHooks(fake_lib_paths[0])
    h.reset()
    h.setManualTime(1, 0.0)
    yield h
    h.reset()


@pytest.fixture
def sdk(fake_env: Path, hooks: FakeHooks) -> DhdLibrary:
    """The binding, loaded from ``HAPTELEOP_DHD_LIBRARY`` like a user's SDK."""
    return load_library()


@pytest.fixture
def old_hooks(fake_lib_paths: tuple[Path, Path]) -> Iterator[FakeHooks]:
    """Hooks of the SDK 3.9 fake (no dhdSetMaxForce etc.), reset, manual clock."""
    h = FakeHooks(fake_lib_paths[1])
    h.reset()
    h.setManualTime(1, 0.0)
    yield h
    h.reset()
