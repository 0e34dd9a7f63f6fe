import numpy as np
import shapely

from agent.roadmap import Lane, RoadMap
from agent.scene import RouteTracker
from agent.sim_types import EgoReading


def lane(lane_id, edge, index, shape, speed=13.89, internal=False, successors=()):
    return Lane(lane_id, edge, index, np.array(shape, float), 3.2, speed, internal, True, tuple(successors))


def t_junction_map() -> RoadMap:
    """a -> (junction) -> b straight, a -> (junction) -> c left; only a_0 -> b_0 is signalised; d is a dead end."""
    lanes = [
        lane("a_0", "a", 0, [(0, 0), (100, 0)], successors=[":j_0_0"]),
        lane("a_1", "a", 1, [(0, 3.2), (100, 3.2)], successors=[":j_1_0"]),
        lane(":j_0_0", ":j_0", 0, [(100, 0), (110, 0)], internal=True, speed=10.0, successors=["b_0"]),
        lane(":j_1_0", ":j_1", 0, [(100, 3.2), (105, 8.0), (106, 20)], internal=True, successors=["c_0"]),
        lane("b_0", "b", 0, [(110, 0), (300, 0)], speed=8.33),
        lane("c_0", "c", 0, [(106, 20), (106, 200)]),
    ]
    return RoadMap({ln.id: ln for ln in lanes}, [np.array([(100, -2), (110, -2), (110, 10), (100, 10)])],
                   {("a_0", "b_0"): ("tls", 4)})


def test_lane_sequence_follows_the_route_through_the_junction():
    rm = t_junction_map()
    seq = rm.lane_sequence("a_0", ["a", "b"], 0, 250.0)
    assert seq.lane_ids == ("a_0", ":j_0_0", "b_0") and not seq.dead_end
    assert np.allclose(seq.lane_start_s, [0.0, 100.0, 110.0])
    assert rm.stop_lines_on(seq) == [(100.0, "tls", 4)]


def test_a_lane_that_cannot_continue_the_route_is_a_dead_end():
    rm = t_junction_map()
    seq = rm.lane_sequence("a_0", ["a", "c"], 0, 250.0)
    assert seq.lane_ids == ("a_0",) and seq.dead_end
    assert rm.next_lane_on_route("a_1", "c") == ":j_1_0"


def test_drivable_area_and_lane_lookups():
    rm = t_junction_map()
    assert rm.drivable_area.contains(shapely.Point(105, 5))  # inside the junction
    assert rm.normal_lanes_at(50, 0.5) == ["a_0"]
    assert rm.normal_lanes_at(50, 30) == []
    assert abs(rm.lane_heading_at("c_0", 106, 50) - np.pi / 2) < 1e-9
    assert rm.signal_links["a_0"] == [("b_0", "tls", 4)]
    a, b = rm.stop_line_segment("a_0")
    assert np.allclose([a, b], [(100, 1.6), (100, -1.6)])


def test_walking_areas_and_crossings_are_never_followed():
    """A road lane without a sidewalk also leads into the junction's walking areas, which lead round in a cycle of
    crossings: the route continuation must be found through the drivable internal lane, and must end."""
    lanes = [
        lane("a_0", "a", 0, [(0, 0), (100, 0)], successors=[":j_w0_0", ":j_0_0"]),
        lane(":j_0_0", ":j_0", 0, [(100, 0), (110, 0)], internal=True, successors=["b_0"]),
        lane("b_0", "b", 0, [(110, 0), (300, 0)]),
    ]
    cycle = [(":j_w0_0", [":j_c0_0", "a_0"]), (":j_c0_0", [":j_w1_0"]), (":j_w1_0", [":j_c1_0", "b_0"]),
             (":j_c1_0", [":j_w0_0"])]
    for lane_id, succ in cycle:
        lanes.append(Lane(lane_id, lane_id[:-2], 0, np.array([(100, -3), (110, -3)], float), 2.0, 2.8, True, False,
                          tuple(succ)))
    rm = RoadMap({ln.id: ln for ln in lanes}, [], {})
    assert rm.next_lane_on_route("a_0", "b") == ":j_0_0"
    assert rm.lane_sequence("a_0", ["a", "b"], 0, 250.0).lane_ids == ("a_0", ":j_0_0", "b_0")


def _tracker_on_a0(route, x, roadmap=None):
    tracker = RouteTracker(roadmap or t_junction_map(), route, [100.0, 190.0])
    tracker.update(EgoReading(x, 0.0, 0.0, 10.0, "a_0", x, "a", 4.5, 1.8))
    return tracker


def test_at_the_end_of_a_lane_that_leaves_the_route_the_anchor_moves_to_the_lane_that_goes_on():
    tracker = _tracker_on_a0(["a", "c"], 99.5)
    assert tracker.leave_dead_end(99.5, 0.0, 80.0)
    assert tracker.anchor_lane == "a_1"
    assert tracker.lane_sequence(80.0).lane_ids == ("a_1", ":j_1_0", "c_0")
    assert abs(tracker.anchor_pos - 99.5) < 1e-6


def test_the_anchor_stays_before_the_end_of_the_lane_and_where_the_lane_goes_on():
    before_the_end = _tracker_on_a0(["a", "c"], 50.0)
    assert not before_the_end.leave_dead_end(50.0, 0.0, 80.0)
    assert before_the_end.anchor_lane == "a_0" and before_the_end.lane_sequence(80.0).dead_end
    goes_on = _tracker_on_a0(["a", "b"], 99.5)
    assert not goes_on.leave_dead_end(99.5, 0.0, 80.0)
    assert goes_on.anchor_lane == "a_0"


def test_the_anchor_does_not_move_to_a_lane_it_cannot_reach_over_the_road():
    lanes = [  # a_1 runs 10 m beside a_0 with no road between them; only a_1 goes on to c
        lane("a_0", "a", 0, [(0, 0), (100, 0)]),
        lane("a_1", "a", 1, [(0, 10), (100, 10)], successors=[":j_1_0"]),
        lane(":j_1_0", ":j_1", 0, [(100, 10), (110, 10)], internal=True, successors=["c_0"]),
        lane("c_0", "c", 0, [(110, 10), (300, 10)]),
    ]
    tracker = _tracker_on_a0(["a", "c"], 99.5, RoadMap({ln.id: ln for ln in lanes}, [], {}))
    assert not tracker.leave_dead_end(99.5, 0.0, 80.0)
    assert tracker.anchor_lane == "a_0"
