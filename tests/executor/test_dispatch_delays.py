"""The seeded delay model: its spec, refused with one line per kind of mistake, and draws
that depend on the seed and the (robot, step index) alone."""

from __future__ import annotations

import math

import pytest
from tilebots.executor.dispatch.delays import (
    Delays,
    DelaySpecError,
    Lognormal,
    Slow,
    Stops,
    parse_delays,
)


def test_a_spec_of_every_part_parses_in_order_and_spells_back():
    spec = parse_delays("lognormal:0.5, stops:10,slow:1:2")
    assert spec.parts == (Lognormal(0.5), Stops(10), Slow(1, 2.0))
    assert str(spec) == "lognormal:0.5,stops:10,slow:1:2"
    assert parse_delays("none").parts == () == parse_delays("").parts


@pytest.mark.parametrize(
    ("text", "says"),
    [
        ("lognormal", "expected lognormal:SIGMA"),
        ("lognormal:x", "SIGMA must be a number, found 'x'"),
        ("lognormal:nan", "SIGMA must be a number"),
        ("lognormal:-1", "SIGMA must be in [0, 5]"),
        ("stops:0", "K must be a whole number >= 1, found '0'"),
        ("stops:2.5", "K must be a whole number"),
        ("slow:-1:2", "ROBOT must be a whole number >= 0"),
        ("slow:0:0", "FACTOR must be in (0, 1000]"),
        ("slow:0", "expected lognormal:SIGMA"),
        ("jitter:3", "expected lognormal:SIGMA"),
        ("lognormal:0.5,,stops:2", "'': expected"),
    ],
)
def test_a_malformed_spec_is_one_line_naming_the_part(text, says):
    with pytest.raises(DelaySpecError) as caught:
        parse_delays(text)
    message = str(caught.value)
    assert message.startswith("--delays: ") and says in message and "\n" not in message


def test_a_slow_robot_the_run_does_not_have_is_refused():
    says = r"slow:3: no robot 3 \(the run has 2 robots: 0 to 1\)"
    with pytest.raises(DelaySpecError, match=says):
        Delays(parse_delays("slow:3:2"), seed=0, robots=2)


def test_no_delays_give_the_planned_ticks_and_slow_multiplies_them():
    none = Delays(parse_delays("none"), seed=5, robots=2, tick_seconds=0.5)
    assert [none.seconds(r, i, ticks) for r, i, ticks in ((0, 0, 1), (1, 7, 3))] == [0.5, 1.5]
    slow = Delays(parse_delays("slow:1:2,slow:1:1.5"), seed=5, robots=2)
    assert (slow.seconds(0, 3), slow.seconds(1, 3, 2)) == (1.0, 6.0)


def test_lognormal_draws_do_not_depend_on_the_order_they_are_asked_in():
    spec = parse_delays("lognormal:0.5")
    forward, backward = Delays(spec, 7, 3), Delays(spec, 7, 3)
    keys = [(r, i) for r in range(3) for i in range(20)]
    ahead = {key: forward.seconds(*key) for key in keys}
    behind = {key: backward.seconds(*key) for key in reversed(keys)}
    assert ahead == behind
    assert len(set(ahead.values())) == len(keys)  # a draw per action, not per robot
    other = Delays(spec, 8, 3)
    assert [other.seconds(*key) for key in keys] != [ahead[key] for key in keys]
    median = sorted(ahead.values())[len(keys) // 2]
    assert 0.6 < median < 1.6 and all(v > 0 and math.isfinite(v) for v in ahead.values())


def test_stops_pause_one_robot_in_five_before_each_window_for_k_ticks():
    delays = Delays(parse_delays("stops:3"), seed=2, robots=5)
    for window in range(10):
        stopped = delays.stopped(3, window)
        assert len(stopped) == 1
        for robot in range(5):
            pauses = [delays.pause(robot, 3 * window + k) for k in range(3)]
            assert pauses == ([3.0, 0.0, 0.0] if robot in stopped else [0.0, 0.0, 0.0])
    windows = {delays.stopped(3, w) for w in range(40)}
    assert len(windows) == 5  # every robot is stopped some time
    assert Delays(parse_delays("stops:3"), seed=2, robots=2).stopped(3, 0) <= {0, 1}
