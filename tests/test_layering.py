"""The core must import without Qt (and without pyzmq where it is pure), enforced two ways:
import-linter contracts from pyproject.toml, and a subprocess that blocks those modules."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[1]

BLOCKER = """
import importlib, importlib.abc, pkgutil, sys
BLOCKED = {blocked!r}
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError(f"blocked for this test: {{name}}")
        return None
sys.meta_path.insert(0, Block())
failed = []
names = []
for pkg in {packages!r}:
    mod = importlib.import_module(pkg)
    names.append(pkg)
    if hasattr(mod, "__path__"):
        names += [i.name for i in pkgutil.walk_packages(mod.__path__, pkg + ".")]
for name in names:
    try:
        importlib.import_module(name)
    except ImportError as exc:
        failed.append(f"{{name}}: {{exc}}")
print(len(names))
if failed:
    print("\\n".join(failed))
    sys.exit(1)
"""


def _import_all(packages: list[str], blocked: list[str]) -> subprocess.CompletedProcess:
    code = BLOCKER.format(blocked=set(blocked), packages=packages)
    return subprocess.run(
        [sys.executable, "-c", code], cwd=REPO_ROOT, capture_output=True, text=True, timeout=120
    )


def test_station_haptics_drone_link_import_without_qt() -> None:
    result = _import_all(["station", "haptics", "drone_link"], ["PySide6", "pyqtgraph", "ui"])
    assert result.returncode == 0, result.stdout + result.stderr
    assert int(result.stdout.split()[0]) >= 3


def test_haptics_imports_without_the_link_or_the_station() -> None:
    """The device package has its own types (``HandleState``): no drone_link, no station."""
    result = _import_all(["haptics"], ["PySide6", "pyqtgraph", "ui", "drone_link", "station"])
    assert result.returncode == 0, result.stdout + result.stderr


def test_core_imports_without_zmq_or_qt() -> None:
    core = ["drone_link.frames", "drone_link.messages"]
    result = _import_all(core, ["PySide6", "pyqtgraph", "zmq", "ui"])
    assert result.returncode == 0, result.stdout + result.stderr


def test_blocker_detects_a_forbidden_import() -> None:
    """The check itself can fail: a blocked dependency of an imported module is reported."""
    result = _import_all(["drone_link.messages"], ["numpy"])
    assert result.returncode != 0


def test_import_linter_contracts_hold() -> None:
    lint_imports = Path(sys.executable).with_name("lint-imports")
    result = subprocess.run(
        [str(lint_imports)], cwd=REPO_ROOT, capture_output=True, text=True, timeout=300
    )
    assert result.returncode == 0, result.stdout + result.stderr


def test_ruff_lint_and_format_are_clean() -> None:
    ruff = Path(sys.executable).with_name("ruff")
    for args in (["check", "."], ["format", "--check", "."]):
        result = subprocess.run(
            [str(ruff), *args], cwd=REPO_ROOT, capture_output=True, text=True, timeout=120
        )
        assert result.returncode == 0, result.stdout + result.stderr


def test_mypy_is_clean() -> None:
    """The packages in ``[tool.mypy] files`` type-check (pyproject.toml holds the settings);
    the cache is mypy's default ``.mypy_cache`` in the checkout, so a rerun takes about 1 s."""
    result = subprocess.run(
        [sys.executable, "-m", "mypy"], cwd=REPO_ROOT, capture_output=True, text=True, timeout=600
    )
    assert result.returncode == 0, result.stdout + result.stderr
