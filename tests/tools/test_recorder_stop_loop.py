"""The recorder stopped by SIGINT / SIGTERM while messages flow leaves a complete, readable bag every time
(scripts/recorder_stop_loop.py; the full loop is 200 stops, here 6)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.multiprocess
def test_recorder_stop_signals_leave_complete_bags_no_drop():
    proc = subprocess.run([sys.executable, str(ROOT / "scripts" / "recorder_stop_loop.py"), "--stops", "6"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "6 of 6 stops left a complete, readable bag" in proc.stdout
