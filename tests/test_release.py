"""Theory tier: the release rule of held nodes (Section 3.3.2 made explicit, rtns.config.schema.Release).

A held node is freed, for good, at the first step whose state gives an x-force (tension + gravity, never the
constraint force) strictly greater than threshold + μ·(downward load on its rails).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.optimize

import rtns
from chains import G, config, node, numerics, segment

HELD_MASS, EA, REST, PULL_SPEED = 2.0, 1.0e3, 1.0, 1.0  # the pull grows at k·v = 1000 N/s
PULLER_MASS = 1.0e9  # kg: tension changes its speed by < 1e-8 m/s over the run
DT = 1e-5


def pulled_held_node(threshold, friction, t_end=0.03):
    """Node 0 held at the origin; node 1, very heavy, starts at rest length and moves away along +x: the
    forward pull on node 0 is T = EA·(v·t)/l0, its downward load m·g (gravity on)."""
    nodes = [node(HELD_MASS, 0.0, 0.0, held=True), node(PULLER_MASS, REST, 0.0, vx=PULL_SPEED)]
    release = dict(threshold_N=threshold, rail_friction_coefficient=friction)
    return config(nodes, [segment(EA, REST)], release=release, num=numerics(t_end, dt=DT, output_interval=DT))


def predicted_release(threshold, friction):
    """First time the rule's inequality holds, from the exact motion of the puller: it moves at constant
    speed and falls freely, x = l0 + v·t, y = −g·t²/2 (its fall tilts the pull by ~1e-4 rad at most)."""

    def margin(t):
        dx, dy = REST + PULL_SPEED * t, -0.5 * G * t**2
        length = math.hypot(dx, dy)
        tension = EA * (length / REST - 1.0)
        fx, fy = tension * dx / length, tension * dy / length - HELD_MASS * G
        return fx - (threshold + friction * max(0.0, -fy))

    if margin(0.0) > 0:
        return 0.0
    return scipy.optimize.brentq(margin, 0.0, 0.1, xtol=1e-15)


@pytest.mark.parametrize(("threshold", "friction"), [(0.0, 0.0), (2.0, 0.3), (5.0, 1.0), (0.0, 0.5)])
def test_held_node_is_released_when_the_pull_exceeds_threshold_plus_rail_friction(threshold, friction):
    ds = rtns.simulate(pulled_held_node(threshold, friction)).dataset
    t_star = predicted_release(threshold, friction)  # e.g. 2 + 0.3·19.6 N at 1000 N/s: 7.88 ms
    released = float(ds.release_time[0])
    # The rule is checked at the start of every step on that step's state: the release time is the first
    # step time t_k ≥ t*, so it lies in [t*, t* + dt). (0, 0): the bare "> 0" rule; the pull is exactly 0 at
    # t = 0 (rest length), so the node goes at the first step.
    assert t_star <= released < t_star + DT * (1 + 1e-9), (t_star, released)
    assert released > 0.0
    # held: not a single bit of motion before the release; free afterwards (pulled forward)
    t = ds.time.values
    before = t <= released - 0.5 * DT
    assert np.all(ds.node_x.values[before, 0] == 0.0) and np.all(ds.node_y.values[before, 0] == 0.0)
    assert ds.node_x.values[-1, 0] > 1e-6
    assert np.isnan(float(ds.release_time[1]))  # the puller was never held


def test_balanced_held_node_is_not_released_by_a_zero_force():
    """A held node between two fixed nodes, pulled equally both ways (gravity on, rule "> 0"): its x-force is
    exactly zero, so it must stay held; the same node with its right neighbour 1 nm farther away (x-force
    +1e-5 N) goes at t = 0."""

    def balanced(shift):
        nodes = [node(0.0, -REST * 1.01, 0.0, fixed=True), node(HELD_MASS, 0.0, 0.0, held=True),
                 node(0.0, REST * 1.01 + shift, 0.0, fixed=True)]
        release = dict(threshold_N=0.0, rail_friction_coefficient=0.0)
        cfg = config(nodes, [segment(EA, REST), segment(EA, REST)], release=release, num=numerics(0.01, dt=1e-4))
        return rtns.simulate(cfg).dataset

    ds = balanced(0.0)
    assert np.isnan(float(ds.release_time[1]))
    assert np.all(ds.node_x.values[:, 1] == 0.0) and np.all(ds.node_y.values[:, 1] == 0.0)
    ds = balanced(1e-9)
    assert float(ds.release_time[1]) == 0.0
    assert ds.node_y.values[-1, 1] < -1e-4  # free: it falls
