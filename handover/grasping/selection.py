"""Grasp selection against the imagined hand (the paper's section III.B).

Objective, per candidate grasp:  f = cos(v_g, v_h) - w |p_g - p_h| / L,  minimised.
v_g is the gripper's approach (its z axis), v_h the hand's direction (wrist to middle
fingertip), p_g the grasp centre (TCP), p_h the hand's centre, L the object's largest
extent (so both terms are unitless and comparable; w = 1 by default).

The paper prints |cos| in the first term, which would favour a gripper at 90 degrees to
the hand; its text asks for the two vectors to be "close to 180 degrees", i.e. the cosine
towards -1. We implement the text (no absolute value).

Hard constraints: no gripper-hand contact and at least `min_clearance_m` (2 cm) between
the gripper (body and both fingertips at the grasp width) and every imagined hand vertex;
then whatever the caller checks in `feasible` (collision-free IK at the handover pose, a
reachable pick from the table), tried in objective order.
"""

from __future__ import annotations

import dataclasses
import itertools
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from handover.grasping import grasp_kernel
from handover.grasping.antipodal import GripperGeometry, same_hold
from handover.types import Failure, GraspCandidate, GraspObjectiveTerms, GraspSelection, ImaginedHand


@dataclass(frozen=True)
class SelectionConfig:
    min_clearance_m: float = 0.02
    distance_weight: float = 1.0
    max_feasibility_checks: int = 30
    # After the selected grasp, this many more feasible ones (in the same order, within
    # the checks' budget) go with the selection as fallbacks for the planner.
    fallback_grasps: int = 2

    def __post_init__(self):
        if self.max_feasibility_checks < 1 or self.fallback_grasps < 0:
            raise ValueError(f"SelectionConfig: max_feasibility_checks must be >= 1 and fallback_grasps >= 0, got "
                             f"{self.max_feasibility_checks} and {self.fallback_grasps}")
    # "objective": the paper's (the default). The benchmark's ablations: "quality" ignores
    # the hand (best grasp quality, no clearance constraint); "random" takes the grasps in
    # a seeded random order (clearance and reach still checked).
    strategy: str = "objective"
    seed: int = 0


def gripper_boxes_G(gripper: GripperGeometry, widths_m: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """(centres (K, 3), half-extents (3,)) of the 2FG7's body and its two fingertips in
    the TCP frame G, for K grasp widths (only the fingertips' centres depend on them)."""
    widths_m = np.asarray(widths_m, float)
    hz, t = gripper.pad_half_z_m, gripper.finger_thickness_m
    body_len = gripper.tcp_offset_m - hz
    body = np.tile([0.0, 0.0, -hz - body_len / 2], (len(widths_m), 1))
    boxes = [(body, np.array([gripper.body_half_x_m, gripper.body_half_y_m, body_len / 2]))]
    for sign in (1.0, -1.0):
        centres = np.zeros((len(widths_m), 3))
        centres[:, 0] = sign * (widths_m / 2 + t / 2)
        boxes.append((centres, np.array([t / 2, gripper.pad_half_y_m, hz])))
    return boxes


def gripper_hand_clearance(candidates: list[GraspCandidate], hand_vertices_O: np.ndarray, gripper: GripperGeometry) -> np.ndarray:
    """Smallest distance (m, negative = overlap) from any hand vertex to the gripper's
    boxes (body and both fingertips at the grasp width)."""
    if not candidates:
        return np.zeros(0)
    X = np.ascontiguousarray(np.stack([g.X_OG for g in candidates]), dtype=float)
    boxes = gripper_boxes_G(gripper, np.array([g.width_m for g in candidates]))
    centres = np.ascontiguousarray(np.stack([c for c, _ in boxes], axis=1))  # (K, 3 boxes, 3)
    halves = np.stack([h for _, h in boxes])
    return grasp_kernel.min_box_distance(X, centres, halves, np.ascontiguousarray(hand_vertices_O, dtype=float))


def objective_terms(
    candidates: list[GraspCandidate], hand: ImaginedHand, object_size_m: float, config: SelectionConfig
) -> dict[str, np.ndarray]:
    """The objective's terms of each grasp, as arrays: ``cos_approach_hand``,
    ``centre_distance_m`` and ``objective`` (K,)."""
    v_h = np.asarray(hand.frame_O.direction, float)
    v_h = v_h / np.linalg.norm(v_h)
    p_h = np.asarray(hand.frame_O.center_m, float)
    X = np.stack([g.X_OG for g in candidates]) if candidates else np.zeros((0, 4, 4))
    v_g = X[:, :3, 2]
    cos = (v_g @ v_h) / np.linalg.norm(v_g, axis=1)
    dist = np.linalg.norm(X[:, :3, 3] - p_h, axis=1)
    return {"cos_approach_hand": cos, "centre_distance_m": dist,
            "objective": cos - config.distance_weight * dist / object_size_m}


FeasibilityCheck = Callable[[GraspCandidate], tuple[bool, str, dict]]


def select_grasp(
    candidates: list[GraspCandidate],
    hand: ImaginedHand,
    gripper: GripperGeometry,
    object_size_m: float,
    config: SelectionConfig = SelectionConfig(),
    feasible: FeasibilityCheck | None = None,
    rejected_before: dict | None = None,
) -> GraspSelection:
    """The best grasp by the objective that keeps clear of the hand and passes `feasible`.

    `feasible(grasp) -> (ok, reason, extras)` runs the expensive checks (IK at the
    handover, the pick from the table) in objective order; extras may carry
    `q_handover_rad` and `q_pick_rad`. After the first feasible grasp, the checks go on
    (within ``max_feasibility_checks``) for ``fallback_grasps`` more that hold the object
    another way (``antipodal.same_hold``): the selection's ``fallbacks``.
    """
    t0 = time.perf_counter()
    rejected = dict(rejected_before or {})
    if not candidates:
        why = ", ".join(f"{r} ({n})" for r, n in sorted(rejected.items(), key=lambda kv: -kv[1])[:3]) or "no candidates"
        return GraspSelection(False, reason=f"no feasible grasp: no grasp fits the object (width): {why}", rejected=rejected,
                              failure=Failure.NO_GRASP_HOLDS)
    terms = objective_terms(candidates, hand, object_size_m, config)
    clearance = np.full(len(candidates), np.nan)  # judged lazily, below

    def terms_of(i: int) -> GraspObjectiveTerms:
        return GraspObjectiveTerms(cos_approach_hand=float(terms["cos_approach_hand"][i]),
                                   centre_distance_m=float(terms["centre_distance_m"][i]),
                                   objective=float(terms["objective"][i]), clearance_to_hand_m=float(clearance[i]))

    if config.strategy == "objective":
        order = np.argsort(terms["objective"])
    elif config.strategy == "quality":
        order = np.argsort([-g.quality for g in candidates])
    elif config.strategy == "random":
        order = np.random.default_rng(config.seed).permutation(len(candidates))
    else:
        raise ValueError(f"SelectionConfig.strategy must be 'objective', 'quality' or 'random', got {config.strategy!r}")
    min_clearance = -np.inf if config.strategy == "quality" else config.min_clearance_m
    close = [0]

    def clear_in_order():
        """The grasps clear of the hand, in order: their clearance is judged a block at a
        time and only as far as the selection looks (each costs a pass over the hand's
        vertices, and the first block nearly always holds the grasp chosen)."""
        for start in range(0, len(order), 64):
            block = order[start : start + 64]
            clearance[block] = gripper_hand_clearance([candidates[i] for i in block], hand.vertices_O_m, gripper)
            for i in block:
                if clearance[i] >= min_clearance:
                    yield i
                else:
                    close[0] += 1

    def note_close():  # the grasps judged too close (not those never judged)
        if close[0]:
            rejected[f"closer than {config.min_clearance_m * 100:.0f} cm to the hand"] = close[0]

    clear = clear_in_order()
    first = next(clear, None)
    t_objective = time.perf_counter() - t0
    if first is None:  # every grasp judged, none clear
        note_close()
        best = float(np.max(clearance))
        return GraspSelection(
            False, num_candidates=len(candidates), rejected=rejected, failure=Failure.GRASP_NEAR_HAND,
            reason=f"no feasible grasp: none clears the hand by {config.min_clearance_m * 100:.0f} cm "
            f"(best clearance {best * 100:.1f} cm)",
            timings_s={"objective_s": t_objective},
        )
    if feasible is None:
        note_close()
        return GraspSelection(True, candidates[first], terms_of(first), len(candidates), rejected=rejected,
                              timings_s={"objective_s": t_objective})
    t1 = time.perf_counter()
    reasons: dict[str, int] = {}
    unstable = False  # a grasp failed for not holding, not for reach
    near_hand = 0  # grasps that failed for coming too near the hand (``feasible`` says so)
    checked = 0
    found: list[GraspSelection] = []
    for i in itertools.islice(itertools.chain([first], clear), config.max_feasibility_checks):
        # A fallback holds the object another way: the candidates repeat holds (and their
        # twins with the fingers swapped, which the planner would turn back into the same
        # arm motion), and a plan that failed for one fails for its copy.
        if found and any(same_hold(candidates[i].X_OG, f.grasp.X_OG) for f in found):
            continue
        checked += 1
        ok, why, extras = feasible(candidates[i])
        if ok:
            found.append(GraspSelection(True, candidates[i], terms_of(i), len(candidates),
                                        q_handover_rad=extras.get("q_handover_rad"), q_pick_rad=extras.get("q_pick_rad")))
            if len(found) > config.fallback_grasps:
                break
            continue
        if not found:
            reasons[why] = reasons.get(why, 0) + 1
            unstable |= (extras or {}).get("failure") == Failure.NO_GRASP_HOLDS
            near_hand += (extras or {}).get("failure") == Failure.GRASP_NEAR_HAND
    note_close()
    if found:
        return dataclasses.replace(
            found[0], rejected=rejected, fallbacks=tuple(found[1:]),
            timings_s={"objective_s": t_objective, "feasibility_s": time.perf_counter() - t1},
        )
    rejected.update(reasons)
    why = ", ".join(f"{r} ({n})" for r, n in reasons.items())
    # The class: holding where any grasp tried would not hold the object, else safe where
    # every grasp tried failed for coming too near the hand, else reach.
    failure = Failure.NO_GRASP_HOLDS if unstable else Failure.GRASP_NEAR_HAND if near_hand == checked else Failure.GRASP_OUT_OF_REACH
    kind = {Failure.NO_GRASP_HOLDS: "reach", Failure.GRASP_NEAR_HAND: "safe", Failure.GRASP_OUT_OF_REACH: "reach"}[failure]
    return GraspSelection(
        False, num_candidates=len(candidates), rejected=rejected, failure=failure,
        reason=f"no feasible grasp: the {checked} best grasps clear of the hand fail ({kind}): {why}",
        timings_s={"objective_s": t_objective, "feasibility_s": time.perf_counter() - t1},
    )
