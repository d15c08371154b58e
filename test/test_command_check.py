"""The velocity-command rules without DDS: the robot profile's command type, the subscriber type check,
going idle (a few zeros, then silence) and cancelling a goal."""
import pytest

from ganav_core.errors import ConfigError
from ganav_core.planner import Navigator, NavigatorState, load_planner_config
from ganav_core.planner.navigator import IDLE, MOVING, IdleCommands
from ganav_core.robots import CommandSpec, load_command_spec, load_robot, robot_file
from ganav_ros.nav_conversions import TWIST_STAMPED_TYPE, TWIST_TYPE, command_type_name, command_type_warnings


@pytest.mark.parametrize("robot", ["jackal", "husky"])
def test_clearpath_jazzy_bases_take_twist_stamped_in_base_link(robot):
    spec = load_command_spec(robot)
    assert spec == CommandSpec("TwistStamped", "base_link")
    assert spec.stamped and spec.message_type == TWIST_STAMPED_TYPE


def test_command_section_defaults_and_bad_values(tmp_path):
    plain = tmp_path / "plain.yaml"
    plain.write_text(robot_file("jackal").read_text().split("\ncommand:")[0])  # the file without its section
    assert load_robot(plain).name == "jackal"
    assert load_command_spec(plain) == CommandSpec("Twist", "base_link") and not load_command_spec(plain).stamped
    bad = tmp_path / "bad.yaml"
    bad.write_text("robot: {name: x}\ncommand:\n  type: Twiststamped\n")
    with pytest.raises(ConfigError, match=r"bad.yaml: command.*type.*'Twiststamped'.*'Twist', 'TwistStamped'"):
        load_command_spec(bad)
    bad.write_text("robot: {name: x}\ncommand:\n  frame_id: ''\n")
    with pytest.raises(ConfigError, match="frame_id"):
        load_command_spec(bad)


def test_a_subscriber_of_the_other_type_gets_one_line_naming_both_types():
    assert command_type_name(True) == "geometry_msgs/msg/TwistStamped"
    assert command_type_name(False) == "geometry_msgs/msg/Twist"
    subscribers = [("/j100/twist_mux", TWIST_STAMPED_TYPE), ("/rviz", TWIST_TYPE)]
    assert command_type_warnings("/j100/cmd_vel", TWIST_TYPE, subscribers) == [
        "/j100/cmd_vel: subscriber /j100/twist_mux takes geometry_msgs/msg/TwistStamped but this node "
        "publishes geometry_msgs/msg/Twist; set stamped_cmd_vel: true"]
    assert command_type_warnings("/cmd_vel", TWIST_STAMPED_TYPE, subscribers) == [
        "/cmd_vel: subscriber /rviz takes geometry_msgs/msg/Twist but this node publishes "
        "geometry_msgs/msg/TwistStamped; set stamped_cmd_vel: false"]


def test_matching_or_no_subscribers_give_no_warning_and_other_types_no_stamped_hint():
    assert command_type_warnings("/cmd_vel", TWIST_TYPE, []) == []
    assert command_type_warnings("/cmd_vel", TWIST_TYPE, [("/base", TWIST_TYPE)] * 2) == []
    (line,) = command_type_warnings("/cmd_vel", TWIST_TYPE, [("/odd", "std_msgs/msg/String")])
    assert "/odd takes std_msgs/msg/String but this node publishes geometry_msgs/msg/Twist" in line
    assert "stamped_cmd_vel" not in line


def run_gate(gate, ticks):
    """ticks: (idle, delivered) per control tick -> whether each publishes."""
    return [gate.publish(idle, delivered) for idle, delivered in ticks]


def test_idle_sends_the_given_number_of_zeros_then_nothing_until_a_goal():
    gate = IdleCommands(3)
    assert not gate.silent
    assert run_gate(gate, [(True, True)] * 6) == [True, True, True, False, False, False]  # start-up
    assert gate.silent
    assert run_gate(gate, [(False, True)] * 4) == [True] * 4  # a goal: every tick, whatever it commands
    assert not gate.silent
    assert run_gate(gate, [(True, True)] * 5) == [True, True, True, False, False]  # reached / cancelled
    assert run_gate(gate, [(False, True), (True, True), (False, True)] + [(True, True)] * 4) == [
        True, True, True, True, True, True, False]  # a short goal in between resets the count


def test_zeros_nobody_receives_do_not_count():
    gate = IdleCommands(2)
    assert run_gate(gate, [(True, False)] * 10) == [True] * 10  # no subscriber yet: keeps offering
    assert run_gate(gate, [(True, True)] * 4) == [True, True, False, False]
    with pytest.raises(ValueError):
        IdleCommands(0)


def navigator():
    return Navigator(load_robot("jackal"), load_planner_config("jackal"), input_timeout=0.5)


def test_cancel_drops_the_goal_goes_idle_and_ignores_a_resend_of_it():
    nav = navigator()
    assert nav.control(0.0).state == NavigatorState.WAITING and NavigatorState.WAITING in IDLE
    assert not nav.cancel_goal()  # nothing to cancel
    assert nav.set_goal(3.0, 4.0, 0.0)
    assert not nav.control(0.0).idle  # a goal without inputs: active, zero velocity
    assert nav.cancel_goal()
    cmd = nav.control(0.1)
    assert (cmd.v, cmd.w, cmd.state) == (0.0, 0.0, NavigatorState.CANCELLED) and cmd.idle
    assert nav.goal is None and nav.plan is None and nav.goal_distance() is None
    assert not nav.set_goal(3.0, 4.0, 0.2)  # the cancelled goal re-sent (a bag repeating it)
    assert nav.control(0.2).state == NavigatorState.CANCELLED
    assert nav.set_goal(3.0, 4.01, 0.3)  # another goal drives again
    assert nav.goal == (3.0, 4.01) and not nav.control(0.3).idle
    assert nav.cancel_goal() and nav.set_goal(3.0, 4.0, 0.4)  # the goal before that is new again


def test_idle_states_are_not_moving_states():
    assert set(IDLE) == {NavigatorState.WAITING, NavigatorState.GOAL_REACHED, NavigatorState.CANCELLED}
    assert not set(IDLE) & set(MOVING)
