"""Finding and checking libbtr.so: the override $BTR_LIBRARY, the copy bundled by
pip install, the loader path."""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import btr
from conftest import REPO


def _python(code, **env):
    """Runs `code` in a fresh interpreter with `env` replacing the library variables."""
    environment = {k: v for k, v in os.environ.items() if k not in ("BTR_LIBRARY", "LD_LIBRARY_PATH", "PYTHONPATH")}
    environment.update(env)
    return subprocess.run([sys.executable, "-c", code], env=environment, capture_output=True, text=True)


def test_version_is_the_crate_version():
    cargo = (REPO / "Cargo.toml").read_text()
    crate = re.search(r'^version = "(.+)"', cargo, re.MULTILINE).group(1)
    assert btr.version() == crate
    assert btr.__version__ == crate


def test_import_works_without_the_library_and_the_first_call_says_what_to_set():
    result = _python(
        "import btr\n"
        "try:\n"
        "    btr.version()\n"
        "except btr.LibraryError as e:\n"
        "    print(e)\n",
        BTR_LIBRARY="/nonexistent/libbtr.so",
    )
    assert result.returncode == 0, result.stderr
    assert "BTR_LIBRARY='/nonexistent/libbtr.so' could not be loaded" in result.stdout


def _package_without_library(tmp_path):
    """A copy of the installed package's Python files, without the bundled library."""
    copy = tmp_path / "btr"
    copy.mkdir()
    for source in Path(btr.__file__).parent.glob("*.py"):
        shutil.copy(source, copy)
    return tmp_path


def _installed_prefix():
    prefix = os.environ.get("BTR_PREFIX")
    if not prefix:
        pytest.skip("BTR_PREFIX (a prefix of scripts/install.sh) is not set")
    return Path(prefix)


REPLAY_A_DEMO_SET = (
    "import btr\n"
    f"model = btr.Model.from_file({str(REPO / 'examples' / 'corridor' / 'demos.json')!r})\n"
    "with btr.Replay(model) as replay:\n"
    "    replay.step([float('nan')] * model.sensor_count)\n"
    "    assert replay.step_count == 1\n"
    "print(btr._lib()._name)\n"
)


def test_without_btr_library_the_bundled_library_replays():
    bundled = btr._native.bundled_libraries()
    if not bundled:
        pytest.skip("this btr package carries no library (not installed with pip)")
    result = _python(REPLAY_A_DEMO_SET)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == bundled[0]


def test_btr_library_overrides_the_bundled_library():
    library = str(_installed_prefix() / "lib" / "libbtr.so")
    result = _python(REPLAY_A_DEMO_SET, BTR_LIBRARY=library)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == library


def test_without_a_bundled_library_the_loader_path_is_searched(tmp_path):
    directory = str(_installed_prefix() / "lib")
    result = _python(REPLAY_A_DEMO_SET, LD_LIBRARY_PATH=directory, PYTHONPATH=str(_package_without_library(tmp_path)))
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip().startswith("libbtr.so"), result.stdout


def test_without_any_library_the_error_names_btr_library(tmp_path):
    probe = _python("import ctypes, ctypes.util\n"
                    "try:\n    ctypes.CDLL(ctypes.util.find_library('btr') or 'libbtr.so.0')\n"
                    "except OSError:\n    raise SystemExit(1)\n")
    if probe.returncode == 0:
        pytest.skip("libbtr is installed on this machine's loader path")
    result = _python("import btr\nbtr.Model([])\n", PYTHONPATH=str(_package_without_library(tmp_path)))
    assert result.returncode != 0
    assert "btr.LibraryError" in result.stderr and "BTR_LIBRARY" in result.stderr
    assert "carries no library" in result.stderr
