"""The receiver's forearm found in the depth behind the wrist: its axis, not the hand's
direction reversed, which a bent wrist turns tens of degrees off it."""

import math

import numpy as np

from handover.perception import perceive_hand
from handover.perception.forearm import fit_forearm


def _angle_deg(a, b):
    return math.degrees(math.acos(np.clip(np.dot(a, b) / np.linalg.norm(a) / np.linalg.norm(b), -1.0, 1.0)))


def _visible_cylinder(start, axis, length, radius, towards, n, rng):
    """Points on the half of a cylinder's surface that faces ``towards`` (a camera)."""
    axis = axis / np.linalg.norm(axis)
    e1 = np.cross(axis, [0.0, 0.0, 1.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    s = rng.uniform(0.0, length, n)
    phi = rng.uniform(0.0, 2 * np.pi, n)
    radial = np.outer(np.cos(phi), e1) + np.outer(np.sin(phi), e2)
    points = start + np.outer(s, axis) + radius * radial
    return points[radial @ towards > 0.0]


def test_the_axis_is_found_with_the_wrist_bent_and_clutter_about():
    rng = np.random.default_rng(0)
    wrist = np.array([0.6, 0.1, 0.25])
    hand_direction = np.array([1.0, 0.0, 0.0])
    # Bent 40° off the hand's line (flexion and deviation together).
    axis = np.array([-math.cos(math.radians(40)), math.sin(math.radians(40)) * 0.6, -math.sin(math.radians(40)) * 0.8])
    arm = _visible_cylinder(wrist + 0.04 * axis, axis, 0.22, 0.035, np.array([0.0, 0.0, 1.0]), 6000, rng)
    clutter = rng.uniform([0.2, -0.4, 0.0], [0.4, -0.1, 0.5], (3000, 3))  # a robot link off to the side
    found = fit_forearm(np.vstack([arm, clutter]), wrist, hand_direction)
    assert found is not None and _angle_deg(found.axis_W, axis) < 3.0


def test_nothing_behind_the_wrist_is_no_forearm():
    wrist = np.array([0.6, 0.1, 0.25])
    clutter = np.random.default_rng(1).uniform([0.8, -0.4, 0.0], [1.0, 0.4, 0.5], (3000, 3))  # in front of the hand
    assert fit_forearm(clutter, wrist, np.array([1.0, 0.0, 0.0])) is None
    assert fit_forearm(np.zeros((0, 3)), wrist, np.array([1.0, 0.0, 0.0])) is None


def test_perceived_forearms_follow_the_rendered_sleeves(rendered_hands):
    seen, assumed = [], []
    for rh, views in rendered_hands:
        obs = perceive_hand(views)
        assert obs.found and obs.forearm_axis_W is not None, obs.reason
        seen.append(_angle_deg(obs.forearm_axis_W, rh.forearm_axis_W))
        assumed.append(_angle_deg(-obs.frame.direction, rh.forearm_axis_W))
    # (Where most of the forearm runs out of the cameras' view, past the table's far edge,
    # the few centimetres seen say little about its direction: one of these is 26° off.)
    assert np.median(seen) < 8.0 and max(seen) < 30.0, seen
    assert np.mean(seen) < 0.6 * np.mean(assumed), (seen, assumed)


def test_without_a_forearm_in_view_none_is_reported(rendered_hands):
    from handover.bench.perceive import render_views

    rh, _ = rendered_hands[0]
    obs = perceive_hand(render_views(rh, forearm=False))
    assert obs.found and obs.forearm_axis_W is None
    assert "no forearm seen" in obs.reason
