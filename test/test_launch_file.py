"""launch/ganav.launch.py (for colcon installs) compiles and names only parameter files that exist."""
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_launch_file_is_valid_python_and_its_parameter_files_exist():
    source = (ROOT / "launch" / "ganav.launch.py").read_text()
    tree = ast.parse(source)  # syntax
    assert "generate_launch_description" in {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    nodes = ast.literal_eval(next(n.value for n in tree.body if isinstance(n, ast.Assign)
                                  and getattr(n.targets[0], "id", "") == "NODES"))
    for name in (*nodes, "sim_node"):
        assert (ROOT / "ganav_ros" / f"{name}.py").is_file(), name
    for name in nodes:  # each node's parameter file, named as the launch file builds it
        path = ROOT / "params" / (name.replace("_node", "") + ".yaml")
        assert path.is_file(), path
        assert name in path.read_text()  # ROS parameter-file form, keyed by the node name
