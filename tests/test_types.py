"""Types are checked as part of the tests: mypy (pinned in requirements/python.txt, configured in mypy.ini)
over the packages in CHECKED, each from its source folder, and clean.

To add a package (e.g. flexjoint_ros once it exists and is clean), append its name to CHECKED.
"""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "ros2_ws" / "src"
CHECKED = ("flexjoint_core",)


@pytest.mark.parametrize("package", CHECKED)
def test_mypy_is_clean(package):
    folder = SRC / package
    assert (folder / package / "__init__.py").is_file(), f"{package}: no package at {folder}"
    cmd = [
        sys.executable, "-m", "mypy", "--config-file", str(ROOT / "mypy.ini"), "--no-incremental",
        "--cache-dir", "/dev/null", "-p", package,
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=folder)
    assert out.returncode == 0, out.stdout[-6000:] + out.stderr[-2000:]
    assert "Success: no issues found" in out.stdout
