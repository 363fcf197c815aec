"""The rules at every instant, replayed from hand-written action logs: each rule broken once
is found, and a log that keeps them all passes."""

from __future__ import annotations

import json

import pytest
from tilebots.executor.check.instants import check_action_log

ROW = [(0, 0), (0, 1), (0, 2)]


def log(*entries) -> str:
    keys = ("robot", "action", "cell", "sent", "done", "sent_at", "done_at")
    return "".join(json.dumps(dict(zip(keys, entry, strict=True))) + "\n" for entry in entries)


def test_a_robot_that_enters_as_another_leaves_is_found_and_one_after_it_is_not():
    together = log((0, "move", [0, 1], 1, 3, 0, 1), (1, "move", [0, 2], 2, 4, 0, 1))
    assert check_action_log(together, [(0, 0), (0, 1)], ROW) == [
        "action 1: robot 0 enters (0, 1), held by another"
    ]
    after = log((1, "move", [0, 2], 1, 2, 0, 1), (0, "move", [0, 1], 3, 4, 1, 2))
    assert check_action_log(after, [(0, 0), (0, 1)], ROW) == []


@pytest.mark.parametrize(
    ("entries", "starts", "says"),
    [
        ([(0, "pick", [0, 1], 1, 2, 0, 1)], [(0, 0)], "picking (0, 1) cuts the structure"),
        ([(0, "pick", [0, 1], 1, 2, 0, 1)], [(0, 0), (0, 1)], "robot 0 cannot pick (0, 1)"),
        ([(0, "place", [1, 0], 1, 2, 0, 1)], [(0, 0)], "robot 0 cannot place on (1, 0)"),
        ([(0, "move", [1, 0], 1, 2, 0, 1)], [(0, 0)], "steps onto (1, 0), no resting tile"),
        ([(0, "move", [0, 2], 1, 2, 0, 1)], [(0, 0)], "robot 0 on (0, 0) not next to (0, 2)"),
        # A robot steps onto the tile another is picking up.
        ([(1, "pick", [0, 2], 1, 3, 0, 2), (0, "move", [0, 2], 2, 4, 1, 2)], [(0, 1), (1, 2)],
         "action 2: robot 0 steps onto (0, 2), no resting tile"),
    ],
)  # fmt: skip
def test_each_rule_broken_is_found(entries, starts, says):
    tiles = [*ROW, (1, 1), (1, 2)]
    assert says in check_action_log(log(*entries), starts, tiles)[0]


def test_the_end_is_checked_against_the_goal_and_no_robot_carries():
    carried = log((0, "pick", [0, 2], 1, 2, 0, 1))
    assert check_action_log(carried, [(0, 1)], ROW, goal=ROW) == [
        "the tiles do not end as the goal",
        "a robot ends carrying a tile",
    ]
    moved = log((0, "pick", [0, 2], 1, 2, 0, 1), (0, "place", [1, 1], 3, 4, 1, 2))
    assert check_action_log(moved, [(0, 1)], ROW, goal=[(0, 0), (0, 1), (1, 1)]) == []
