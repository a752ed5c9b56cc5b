"""The numerical core must not pull in rclpy (see moveit_core's lesson in the style notes)."""

import subprocess
import sys


def test_importing_the_core_does_not_import_rclpy():
    code = (
        "import sys, pkgutil, importlib\n"
        "import flexjoint_core\n"
        "mods = [m.name for m in pkgutil.iter_modules(flexjoint_core.__path__)]\n"
        "for m in mods: importlib.import_module('flexjoint_core.' + m)\n"
        "ros = ('rclpy', 'rosidl_runtime_py', 'flexjoint_msgs')\n"
        "bad = sorted(k for k in sys.modules if k.split('.')[0] in ros)\n"
        "print(len(mods), bad)\n"
        "sys.exit(1 if bad or not mods else 0)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stdout + out.stderr
