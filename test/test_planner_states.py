"""The planner's states, the trial outcomes and the diagnostics levels: their wire values and how they relate."""
import json

from ganav_core.monitor import DiagnosticLevel
from ganav_core.nav_bench import TrialOutcome
from ganav_core.planner import ControllerStatus, NavigatorState, PlanStatus


def test_states_keep_their_wire_strings():
    # The planner node's diagnostics carry these strings; tools and the demo read them back.
    assert [s.value for s in NavigatorState] == [
        "waiting_for_goal", "no_costmap", "no_odometry", "stale_costmap", "stale_odometry", "no_path", "cancelled",
        "error", "recovering", "recovery_failed", "goal_reached", "blocked", "driving", "rotating"]
    assert [s.value for s in PlanStatus] == ["ok", "no_path", "goal_blocked", "start_outside", "start_blocked"]
    assert [s.value for s in ControllerStatus] == ["driving", "rotating", "goal_reached", "blocked"]
    assert [s.value for s in TrialOutcome] == ["reached", "stopped_short", "collision", "water", "no_path",
                                               "recovery_failed", "stuck", "timeout"]


def test_members_are_their_strings_in_text_and_json():
    state = NavigatorState.STALE_COSTMAP
    assert state == "stale_costmap" and str(state) == "stale_costmap" and f"{state}: old" == "stale_costmap: old"
    assert json.dumps({TrialOutcome.REACHED: TrialOutcome.NO_PATH}) == '{"reached": "no_path"}'
    assert NavigatorState("goal_reached") is NavigatorState.GOAL_REACHED


def test_shared_values_are_one_spelling():
    assert NavigatorState.NO_PATH == PlanStatus.NO_PATH == TrialOutcome.NO_PATH
    # The navigator reports every controller status as the state of the same name.
    for status in ControllerStatus:
        assert NavigatorState(status).name == status.name


def test_diagnostic_levels_are_the_message_bytes():
    assert [(level.name, int(level)) for level in DiagnosticLevel] == [("OK", 0), ("WARN", 1), ("ERROR", 2),
                                                                       ("STALE", 3)]
    assert bytes([DiagnosticLevel.STALE]) == b"\x03"
    assert DiagnosticLevel.OK < DiagnosticLevel.WARN < DiagnosticLevel.ERROR
