"""The DDS environment rules: a user's settings are never overwritten; our own jobs stay on this host.

Tested as functions on plain mappings (no DDS traffic), plus one live check that a node-side
process keeps the user's domain and picks LOCALHOST only because the range was unset.
"""
import os
import subprocess
import sys

import pytest

from ganav_ros.dds import (
    DDS_VARIABLES,
    DEFAULT_RMW,
    DEMO_DOMAIN_ID,
    large_frames_profile,
    pinned_environment,
    profile_environment,
    user_environment,
)

USER = {"ROS_DOMAIN_ID": "12", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", "ROS_STATIC_PEERS": "192.0.2.7",
        "RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp", "FASTRTPS_DEFAULT_PROFILES_FILE": "/opt/robot/dds.xml"}


def test_a_users_settings_are_never_overwritten():
    for default_profile in (False, True):
        add, settings = user_environment(USER, default_profile=default_profile)
        assert add == {}
        assert (settings.domain_id, settings.discovery_range, settings.static_peers, settings.rmw,
                settings.profiles_file) == ("12", "SUBNET", "192.0.2.7", "rmw_cyclonedds_cpp", "/opt/robot/dds.xml")
        assert settings.chosen == ()
    line = user_environment(USER)[1].describe()
    assert "domain 12" in line and "SUBNET" in line and "192.0.2.7" in line and "rmw_cyclonedds_cpp" in line
    assert "chosen here" not in line


def test_only_an_unset_range_becomes_localhost_and_the_domain_is_never_chosen():
    add, settings = user_environment({})
    assert add == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}  # nothing else: no domain, no RMW
    assert settings.domain_id == "0" and settings.discovery_range == "LOCALHOST"
    line = settings.describe()
    assert "LOCALHOST (chosen here: it was unset)" in line and "SUBNET to reach other computers" in line
    assert "ROS's default" in line  # domain 0 and the RMW are ROS's own defaults, said as such
    assert "profile none" in line
    # An empty value is unset for ROS too.
    assert user_environment({"ROS_AUTOMATIC_DISCOVERY_RANGE": ""})[0] == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    for var in DDS_VARIABLES:  # each variable alone is kept as given
        given = {var: USER[var]}
        add, _ = user_environment(given, default_profile=True)
        assert var not in add


def test_launchers_add_the_shipped_profile_only_where_none_is_set():
    add, settings = user_environment({"ROS_DOMAIN_ID": "3"}, default_profile=True)
    assert add["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(large_frames_profile())
    assert "ROS_DOMAIN_ID" not in add and settings.domain_id == "3"
    assert large_frames_profile().is_file()
    # Its UDP is loopback-only: a user who reaches other computers keeps Fast DDS's defaults.
    for reach in ("SUBNET", "SYSTEM_DEFAULT"):
        add, settings = user_environment({"ROS_AUTOMATIC_DISCOVERY_RANGE": reach}, default_profile=True)
        assert add == {} and settings.profiles_file == ""
        assert "raw frames over 512 kB may be lost" in settings.describe()


def test_our_own_jobs_always_pin_discovery_to_this_host():
    add, settings = pinned_environment(USER)
    assert add == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}  # even over SUBNET: the demo is self-contained
    assert settings.domain_id == "12" and settings.profiles_file == "/opt/robot/dds.xml"
    add, settings = pinned_environment({}, domain_id=None)
    assert add["ROS_DOMAIN_ID"] == str(DEMO_DOMAIN_ID) and settings.discovery_range == "LOCALHOST"
    assert add["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(large_frames_profile())
    add, _ = pinned_environment(USER, domain_id=42)
    assert add["ROS_DOMAIN_ID"] == "42"


def test_a_pinned_job_may_name_its_own_default_domain_and_rmw():
    add, settings = pinned_environment({}, default_domain=73, default_rmw=DEFAULT_RMW)
    assert add["ROS_DOMAIN_ID"] == "73" and add["RMW_IMPLEMENTATION"] == DEFAULT_RMW
    assert settings.rmw == DEFAULT_RMW and "RMW_IMPLEMENTATION" in settings.chosen
    # What is set stays: the domain and the RMW are defaults only, discovery is LOCALHOST regardless.
    add, settings = pinned_environment(USER, default_domain=73, default_rmw=DEFAULT_RMW)
    assert add == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"} and settings.rmw == "rmw_cyclonedds_cpp"
    assert pinned_environment({}, 42, default_domain=73)[0]["ROS_DOMAIN_ID"] == "42"
    assert "RMW_IMPLEMENTATION" not in pinned_environment({})[0]  # the demo leaves the RMW to ROS


def test_the_test_run_itself_is_pinned_to_this_host_before_rclpy():
    # test/conftest.py: pin_to_localhost in the test run's domain, Fast DDS where no RMW was given.
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert os.environ["ROS_DOMAIN_ID"] and os.environ["RMW_IMPLEMENTATION"]
    assert pinned_environment(os.environ, default_domain=73, default_rmw=DEFAULT_RMW,
                              default_profile=large_frames_profile().is_file())[0] == {
        "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}


def test_a_comparison_runs_with_the_shipped_profile_or_with_none():
    with_it = profile_environment(USER, with_profile=True)
    assert with_it["FASTRTPS_DEFAULT_PROFILES_FILE"] == str(large_frames_profile())  # replaces the user's
    without = profile_environment(USER, with_profile=False)
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in without  # absent, not empty
    assert without == {k: v for k, v in USER.items() if k != "FASTRTPS_DEFAULT_PROFILES_FILE"}
    assert USER["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/opt/robot/dds.xml"  # a copy: the given mapping is unchanged


def test_the_makefile_and_ci_pin_localhost_and_a_domain():
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with open(os.path.join(root, "Makefile")) as f:
        makefile = f.read()
    with open(os.path.join(root, ".ci", "run")) as f:
        ci = f.read()
    for text in (makefile, ci):
        assert "ROS_AUTOMATIC_DISCOVERY_RANGE" in text and "LOCALHOST" in text and "ROS_DOMAIN_ID" in text
        assert "SUBNET" not in text


def test_a_node_process_keeps_the_users_domain_and_says_what_it_chose():
    pytest.importorskip("rclpy")
    env = {k: v for k, v in os.environ.items() if k not in DDS_VARIABLES}
    env["ROS_DOMAIN_ID"] = "97"  # ours, explicit; the range is left unset on purpose: LOCALHOST is chosen
    out = subprocess.run([sys.executable, "-m", "ganav_ros.check"], env=env, capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stderr
    assert "discovery range LOCALHOST (chosen here: it was unset)" in out.stdout
    assert "on ROS_DOMAIN_ID 97" in out.stdout


def test_the_clearpath_topics_file_names_known_parameters_only():
    import yaml

    from ganav_core.config import load_config, ros_parameters
    from ganav_ros.node_configs import CostmapNodeConfig, PlannerNodeConfig, SegmentationNodeConfig
    from ganav_ros.params import flatten

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    with open(os.path.join(root, "params", "clearpath.yaml")) as f:
        document = yaml.safe_load(f)
    for name, cls in (("segmentation_node", SegmentationNodeConfig), ("costmap_node", CostmapNodeConfig),
                      ("planner_node", PlannerNodeConfig)):
        values = ros_parameters(document, name)
        assert values and set(values) <= set(flatten(cls)), name
        assert all(not topic.startswith("/") for topic in values.values())  # they follow the namespace
        load_config(cls, values, where=name)
