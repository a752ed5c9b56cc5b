"""Types are checked as part of the tests: mypy (pinned in requirements/python.txt, configured in mypy.ini,
whose mypy_path resolves our packages to their sources) over the packages in CHECKED, clean.

To add a package, put its source folder on mypy.ini's mypy_path and its name in CHECKED. Not yet checked:
flexjoint_bench (17 findings, mostly numpy overloads in bench_harness) and flexjoint_live.
"""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHECKED = ("flexjoint_core", "flexjoint_ros", "flexjoint_plant", "flexjoint_controller", "flexjoint_analysis",
           "flexjoint_bag")


@pytest.mark.parametrize("package", CHECKED)
def test_mypy_is_clean(package):
    assert (ROOT / "ros2_ws" / "src" / package / package / "__init__.py").is_file(), f"{package}: no sources"
    cmd = [sys.executable, "-m", "mypy", "--config-file", str(ROOT / "mypy.ini"), "--no-incremental"]
    cmd += ["--cache-dir", "/dev/null", "-p", package]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert out.returncode == 0, out.stdout[-6000:] + out.stderr[-2000:]
    assert "Success: no issues found" in out.stdout
