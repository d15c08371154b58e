"""ganav_core never imports rclpy, a ROS message package or ganav_ros."""
import ast
import subprocess
import sys
from pathlib import Path

import ganav_core

ROS_MODULES = {"rclpy", "rosidl_runtime_py", "rosgraph_msgs", "builtin_interfaces", "std_msgs", "sensor_msgs",
               "nav_msgs", "geometry_msgs", "diagnostic_msgs", "visualization_msgs", "ganav_ros"}
CORE = Path(ganav_core.__file__).parent


def _imported_roots(path):
    tree = ast.parse(path.read_text(), filename=str(path))
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name.split(".")[0], node.lineno
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            yield node.module.split(".")[0], node.lineno
        elif isinstance(node, ast.Call) and getattr(node.func, "attr", getattr(node.func, "id", "")) in (
                "import_module", "__import__") and node.args and isinstance(node.args[0], ast.Constant):
            yield str(node.args[0].value).split(".")[0], node.lineno


def test_no_core_module_imports_ros():
    offences = [f"{p.relative_to(CORE.parent)}:{line} imports {root}"
                for p in sorted(CORE.rglob("*.py")) for root, line in _imported_roots(p) if root in ROS_MODULES]
    assert offences == []


def test_importing_every_core_module_loads_no_ros_module():
    code = (
        "import importlib, pkgutil, sys, ganav_core\n"
        "for m in pkgutil.walk_packages(ganav_core.__path__, 'ganav_core.'):\n"
        "    if not m.name.endswith('__main__'): importlib.import_module(m.name)\n"
        f"bad = sorted(n for n in sys.modules if n.split('.')[0] in {sorted(ROS_MODULES)!r})\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
