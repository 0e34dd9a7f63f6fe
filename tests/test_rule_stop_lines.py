"""Rule planner, stop lines: which red and yellow lines the ego stops for, and how the decision is remembered."""
from agent.planners.rule.config import RulePlannerConfig
from agent.planners.rule.stop_lines import StopLineDecisions

from tests.synthetic_scenes import EGO_L, path, scene

CFG = RulePlannerConfig()


def decide(decisions, x_line, state, speed, t=0.0):
    """The stops on a straight path with one line at x_line (front bumper at EGO_L / 2); s0 = 50 (the path starts
    50 m behind the ego)."""
    p = path(0.0, stops=[(x_line, state)])
    return decisions.stops(p, 50.0, scene(speed=speed, t=t), speed)


def test_red_line_is_a_stop_unless_too_close_to_brake():
    assert [u for u, _ in decide(StopLineDecisions(CFG), 40.0, "red", 10.0)] == [40.0]
    # 14 m/s needs 14^2 / (2 red_decel) = 21.8 m: a line 5 m ahead is passed
    assert decide(StopLineDecisions(CFG), 0.5 * EGO_L + 5.0, "red", 14.0) == []


def test_green_line_and_lines_behind_are_no_stop():
    assert decide(StopLineDecisions(CFG), 40.0, "green", 10.0) == []
    assert decide(StopLineDecisions(CFG), 0.0, "red", 0.0) == []  # the front bumper is 2.5 m past it


def test_yellow_decision_is_kept_while_it_can_still_be_braked_for():
    d = StopLineDecisions(CFG)
    assert decide(d, 40.0, "yellow", 10.0)  # 10^2 / (2 yellow_decel) = 16.7 m < 37.5 m: stop
    # 16 m ahead at 10 m/s: a fresh decision would go (16.7 m needed), the kept one stops (8.3 m at emergency_decel)
    assert decide(d, 0.5 * EGO_L + 16.0, "yellow", 10.0, t=0.5)
    assert decide(StopLineDecisions(CFG), 0.5 * EGO_L + 16.0, "yellow", 10.0, t=0.5) == []
    # once braking would take more than emergency_decel, it goes
    assert decide(d, 0.5 * EGO_L + 5.0, "yellow", 10.0, t=1.0) == []


def test_a_red_line_once_stopped_for_stays_a_stop():
    d = StopLineDecisions(CFG)
    assert decide(d, 40.0, "red", 10.0)
    # 10 m ahead at 10 m/s: a fresh decision goes (braking at red_decel takes 11.1 m), the kept one stops
    # (8.3 m at emergency_decel)
    assert decide(d, 0.5 * EGO_L + 10.0, "red", 10.0, t=0.5)
    assert decide(StopLineDecisions(CFG), 0.5 * EGO_L + 10.0, "red", 10.0, t=0.5) == []


def test_green_clears_and_old_decisions_are_forgotten():
    d = StopLineDecisions(CFG)
    decide(d, 40.0, "yellow", 10.0)
    assert d.memory
    decide(d, 40.0, "green", 10.0, t=0.5)
    assert not d.memory
    decide(d, 40.0, "yellow", 10.0, t=1.0)
    d.forget_old(1.0 + CFG.stop_decision_memory)
    assert d.memory
    d.forget_old(1.0 + CFG.stop_decision_memory + 0.1)
    assert not d.memory



def test_a_yellow_that_turns_red_before_the_ego_gets_there_is_a_stop():
    """27.5 m from the line at 14 m/s: too close to stop at yellow_decel, so a go, unless the scene's signal turns
    red before the ego gets there (1.96 s)."""
    import dataclasses

    from agent.types import TrafficLight

    p = path(0.0, stops=[(30.0, "yellow")])

    def yellow(switch_in):
        light = TrafficLight("tl", 0, "yellow", 27.5, switch_in=switch_in, next_state="red")
        return dataclasses.replace(scene(speed=14.0), traffic_light=light)

    assert StopLineDecisions(CFG).stops(p, 50.0, yellow(3.0), 14.0) == []
    assert [u for u, _ in StopLineDecisions(CFG).stops(p, 50.0, yellow(0.5), 14.0)] == [30.0]
    assert StopLineDecisions(CFG).stops(p, 50.0, scene(speed=14.0), 14.0) == []  # no timing known: as before
