"""Finding and loading the SDK: HAPTELEOP_DHD_LIBRARY, then FDSDK, then the system."""

from __future__ import annotations

import ctypes.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from haptics.dhd import ENV_LIBRARY, ENV_SDK_ROOT, find_library, load_library
from haptics.errors import SdkNotFoundError

REPO_ROOT = Path(__file__).resolve().parents[2]


def _sdk_tree(root: Path, lib: Path) -> Path:
    target = root / "lib" / "release" / "lin-x86_64-gcc" / "libdhd.so.3"
    target.parent.mkdir(parents=True)
    shutil.copy(lib, target)
    return target


def test_explicit_library_wins_over_fdsdk(tmp_path: Path, fake_lib_paths: tuple[Path, Path]):
    in_sdk = _sdk_tree(tmp_path, fake_lib_paths[0])
    env = {ENV_LIBRARY: str(fake_lib_paths[1]), ENV_SDK_ROOT: str(tmp_path)}
    assert find_library(env, system_dirs=()) == str(fake_lib_paths[1])
    del env[ENV_LIBRARY]
    assert find_library(env, system_dirs=()) == str(in_sdk)


def test_fdsdk_tree_is_loaded_and_bound(tmp_path: Path, fake_lib_paths: tuple[Path, Path]):
    path = _sdk_tree(tmp_path, fake_lib_paths[0])
    lib = load_library(find_library({ENV_SDK_ROOT: str(tmp_path)}, system_dirs=()))
    assert lib.path == str(path)
    assert lib.sdk_version() == (3, 17, 0, 9999)


def test_explicit_path_that_does_not_exist_is_an_error_not_a_fallback(tmp_path: Path):
    with pytest.raises(SdkNotFoundError, match=ENV_LIBRARY):
        find_library({ENV_LIBRARY: str(tmp_path / "nope.so")}, system_dirs=())


def test_nothing_found_says_what_to_set(tmp_path: Path) -> None:
    with pytest.raises(SdkNotFoundError) as info:
        find_library({ENV_SDK_ROOT: str(tmp_path)}, system_dirs=(), use_linker_path=False)
    text = str(info.value)
    assert ENV_LIBRARY in text and ENV_SDK_ROOT in text and "--device mock" in text
    assert str(tmp_path / "lib" / "release" / "lin-x86_64-gcc") in text


def test_a_library_that_is_not_the_sdk_is_rejected() -> None:
    libm = ctypes.util.find_library("m")
    if libm is None:
        pytest.skip("no libm to load")
    with pytest.raises(SdkNotFoundError, match="not a Force Dimension SDK library"):
        load_library(libm)


def test_an_unloadable_file_is_reported(tmp_path: Path) -> None:
    bogus = tmp_path / "libdhd.so.3"
    bogus.write_text("not an ELF file")
    with pytest.raises(SdkNotFoundError, match="cannot load"):
        load_library(bogus)


def test_import_needs_no_sdk_and_no_qt(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k not in (ENV_LIBRARY, ENV_SDK_ROOT)}
    env[ENV_LIBRARY] = str(tmp_path / "missing.so")
    code = (
        "import sys, haptics.dhd, haptics.omega, haptics.mock, haptics.scripted_hand\n"
        "import station.commands.device_info\n"
        "assert 'PySide6' not in sys.modules and 'pyqtgraph' not in sys.modules\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO_ROOT, env=env, capture_output=True, text=True
    )
    assert result.returncode == 0, result.stderr
