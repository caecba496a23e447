"""Finding and checking libbtr.so."""

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

import btr
from conftest import REPO


def _python(code, **env):
    """Runs `code` in a fresh interpreter with `env` replacing the library variables."""
    environment = {k: v for k, v in os.environ.items() if k not in ("BTR_LIBRARY", "LD_LIBRARY_PATH")}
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


def test_without_btr_library_the_loader_path_is_searched():
    library = os.environ.get("BTR_LIBRARY")
    if not library:
        pytest.skip("BTR_LIBRARY is not set")
    directory = str(Path(library).resolve().parent)
    result = _python("import btr; print(btr.version())", LD_LIBRARY_PATH=directory)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == btr.version()


def test_without_any_library_the_error_names_btr_library():
    probe = _python("import ctypes, ctypes.util\n"
                    "try:\n    ctypes.CDLL(ctypes.util.find_library('btr') or 'libbtr.so.0')\n"
                    "except OSError:\n    raise SystemExit(1)\n")
    if probe.returncode == 0:
        pytest.skip("libbtr is installed on this machine's loader path")
    result = _python("import btr\nbtr.Model([])\n")
    assert result.returncode != 0
    assert "btr.LibraryError" in result.stderr and "BTR_LIBRARY" in result.stderr
