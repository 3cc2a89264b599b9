"""LeafSystem adapter over handover.control.receiver: the simulated person's hand.

It is part of the simulated world (as the person is), so it senses touch from the
scene's geometry. As the object comes within ``open_reach_m`` the hand opens to let it
in; once the object is held still, touching the hand or within ``reach_m`` of its
surface, the grip starts (a person closes on what has arrived in the hand: not on an
object still sliding in past the fingers, and without waiting to be poked). Then the
hand also moves to meet it: the arm closes the gap between the hand's surface and the
object over ``meet_s``, as a person's hand meets an object held out to it. An object
held still a little way off (within ``open_reach_m``) for ``reach_out_after_s`` is reached
for the same way: a person does not wait for the robot to push it into their fingers.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector, LeafSystem

from handover.control.receiver import (
    OBJECT_STILL_M_S,
    ReceiverGrip,
    arm_offset,
    digit_of_joint,
    finger_targets,
    gap_to_object,
    hold_gains,
    hold_offset,
    hold_wrench,
    is_holding,
    meet_offset,
    settle_on_contact,
    still_nearby_since,
    within_reach,
)

# The controller's discrete state: times (s; -1 until they happen), the holding flag, the
# fingers' frozen targets (NaN while free), the arm's move to meet the object (3), and its
# target once the hand holds the object and has met it (3; NaN until then) with the time
# it was set; then since when the object has been held still a little way off the hand;
# then the grip's (``hold``): since when a grip has lasted, whether it holds, and the
# object's pose in the palm when it engaged (12).
TOUCHED_AT, HOLDING, HELD_SINCE, OPENED_AT, FROZEN = 0, 1, 2, 3, 4


def _time(x: np.ndarray, index: int) -> float | None:
    return float(x[index]) if x[index] >= 0 else None


class SimulatedReceiverController(LeafSystem):
    """Ports: in `query_object`, `hand_state`; out `desired_state` (to the hand's PD
    actuators: the fingers, then the arm's three translations), `holding` ([1.0] while
    the object is held against the palm and fingers, or in the grip) and `hold_force`
    (the grip's forces on the object and the palm, for the plant's applied spatial
    forces; empty until the grip holds, see ``hold``).

    ``take_W`` (3, m): once the hand has held the object for ``take_after_s``, the arm
    moves the hand by this much over ``take_duration_s`` (lifting it and drawing it
    towards the person), which is how the robot feels the object being taken."""

    def __init__(self, grip: ReceiverGrip, hand_geometries, palm_geometries, object_geometries, period_s: float = 0.01,
                 take_W=(0.0, 0.0, 0.0), take_after_s: float = 0.3, take_duration_s: float = 0.6, arm_joints: int = 3,
                 proximity=None, reach_m: float = 0.015, meet_s: float = 0.3, palm_normal_W=(0.0, 0.0, 1.0),
                 open_reach_m: float = 0.10, finger_position_indices=None, palm_points_P=None, palm_meet_reach_m: float = 0.08,
                 geometry_segments: dict | None = None, reach_out_after_s: float = 0.5, hold=None):
        """``arm_joints``: the arm's translations (x, y, z, as the station builds them).
        ``proximity``: (palm body index, hand surface points in the palm frame (P, 3),
        object body index, object surface points in its frame (N, 3)); with it, the
        ``body_poses`` and ``body_spatial_velocities`` inputs (the plant's) are declared,
        and the object held still within ``reach_m`` of the hand starts the grip; coming
        within ``open_reach_m`` it opens the hand (``grip.q_open``).
        ``finger_position_indices``: where each finger joint (``receiver_joints`` order, as
        the targets are) sits in ``hand_state``'s positions (the plant orders them by the
        tree, so the arm's translations come first); default the first n.
        ``palm_points_P`` (palm frame): the palm's own surface; with it the hand meets the
        object palm first when the palm is within ``palm_meet_reach_m`` of it (a power grip
        closes the fingers against the palm: fingers alone push a handle out once the
        gripper lets go).
        ``geometry_segments``: hand geometry -> the hand joint (1..15) whose segment it is
        on, 0 for the palm (the hold needs to know the digit, the wrap the segment).
        ``reach_out_after_s``: an object held still beyond ``reach_m`` but within
        ``open_reach_m`` for this long is reached for (the hand meets it, then closes).
        ``hold``: (``HoldModel``, the object's mass (kg), its centre of mass in its frame
        (3), its smallest principal moment of inertia (kg m^2), the plant's time step (s));
        with it (and ``proximity``) a grip that has lasted ``engage_after_s`` holds the
        object (``HoldModel``), through the ``hold_force`` output (the plant's applied
        spatial forces); None: the fingers' contacts alone hold it."""
        super().__init__()
        self._proximity = proximity
        self._reach_m = reach_m
        if proximity is not None:
            from pydrake.multibody.math import SpatialVelocity

            self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
            self._velocities = self.DeclareAbstractInputPort("body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        self._grip = grip
        self._hand = set(hand_geometries)
        self._palm = set(palm_geometries)
        self._object = set(object_geometries)
        self._segment_of = dict(geometry_segments or {})
        n = len(grip.q_receive)
        self._n = n
        self._m = arm_joints
        self._take = np.asarray(take_W, float)
        self._take_after_s, self._take_duration_s = take_after_s, take_duration_s
        self._query = self.DeclareAbstractInputPort("query_object", AbstractValue.Make(QueryObject()))
        self._hand_state = self.DeclareVectorInputPort("hand_state", 2 * (n + arm_joints))
        self._frozen = slice(FROZEN, FROZEN + n)
        self._meet = slice(FROZEN + n, FROZEN + n + 3)
        self._hold = slice(FROZEN + n + 3, FROZEN + n + 6)
        self._hold_since = FROZEN + n + 6
        self._still_since = FROZEN + n + 7
        # The hold (``HoldModel``): since when the grip has lasted, whether it holds (1),
        # has given (-1) or not yet (0), and the object's pose in the palm when it engaged
        # (R row by row, then p).
        self._engage_since, self._engaged = FROZEN + n + 8, FROZEN + n + 9
        self._X_PO = slice(FROZEN + n + 10, FROZEN + n + 22)
        self._state = self.DeclareDiscreteState(np.concatenate([[-1.0, 0.0, -1.0, -1.0], np.full(n, np.nan), np.zeros(3),
                                                                np.full(3, np.nan), [-1.0, -1.0, -1.0, 0.0],
                                                                np.zeros(12)]))
        self._grip_hold = hold if proximity is not None else None
        if self._grip_hold is not None:
            model, mass, com, inertia, time_step = self._grip_hold
            self._hold_gains = hold_gains(mass, inertia, time_step, model)
            self._com_O = np.asarray(com, float)
        self._reach_out_after_s = reach_out_after_s
        self._open_reach_m = open_reach_m
        self._look_m = max(reach_m, open_reach_m)  # the widest reach the grip's rules look out to
        self._palm_P = None if palm_points_P is None else np.asarray(palm_points_P, float)
        self._palm_meet_reach_m = palm_meet_reach_m
        self._fingers = np.arange(n) if finger_position_indices is None else np.asarray(finger_position_indices, int)
        self._arm = np.setdiff1d(np.arange(n + arm_joints), self._fingers)  # the translations, x y z
        self._meet_s = meet_s
        self._palm_normal_W = np.asarray(palm_normal_W, float)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareVectorOutputPort("desired_state", 2 * (n + arm_joints), self._calc_desired,
                                     {self.time_ticket(), self.xd_ticket()})
        self.DeclareVectorOutputPort("holding", 1, self._calc_holding, {self.xd_ticket()})
        self.DeclareAbstractOutputPort("hold_force", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                       self._calc_hold_force)

    def _update(self, context, discrete_state):
        x = context.get_discrete_state_vector().CopyToVector()
        t = context.get_time()
        touching, segments, palm = False, set(), False
        for pair in self._query.Eval(context).ComputePointPairPenetration():
            a, b = pair.id_A, pair.id_B
            hand_id = a if a in self._hand and b in self._object else b if b in self._hand and a in self._object else None
            if hand_id is None:
                continue
            touching = True
            segment = self._segment_of.get(hand_id)
            if segment:
                segments.add(segment)
            palm |= hand_id in self._palm
        waiting = x[TOUCHED_AT] < 0
        still = waiting and self._object_still(context)
        # The object against the hand, searched once a tick out to the widest reach the
        # rules below use; the nearer reaches follow from it (``within_reach``).
        opening = x[OPENED_AT] < 0 and waiting and not touching
        near = self._gap_to_object(context, False, self._look_m) if still or opening else None
        if x[OPENED_AT] < 0 and waiting and (touching or within_reach(near, self._open_reach_m) is not None):
            x[OPENED_AT] = t  # the object comes into the hand: make way for it
        # A person closes on what has arrived in the hand, not on an object still sliding in
        # past the fingers: the object held still, touching or within reach; held still a
        # little way off (the robot stopped short of the fingers), they reach for it once it
        # has stayed there ``reach_out_after_s``.
        gap = within_reach(near, self._reach_m) if still else None
        far_gap = within_reach(near, self._open_reach_m) if still and gap is None and not touching else None
        since = still_nearby_since(far_gap is not None, _time(x, self._still_since), t)
        x[self._still_since] = -1.0 if since is None else since
        if since is not None and t - since >= self._reach_out_after_s:
            gap = far_gap
        if still and (gap is not None or touching):
            x[TOUCHED_AT] = t
            palm_gap = None if self._palm_P is None else self._gap_to_object(
                context, False, self._palm_meet_reach_m, hand_points_P=self._palm_P)
            x[self._meet] = meet_offset(palm_gap if palm_gap is not None else gap, self._palm_normal_W)
        digits = {digit_of_joint(s) for s in segments}
        x[HOLDING] = 1.0 if is_holding(palm, digits) else 0.0
        if self._grip_hold is not None:
            self._update_hold(context, x, t)
            if x[self._engaged] > 0:
                x[HOLDING] = 1.0  # the grip holds it, whichever capsules touch this tick
        if x[HOLDING] > 0 and x[HELD_SINCE] < 0:
            x[HELD_SINCE] = t  # from now on the person takes the object
        if x[HOLDING] > 0 and x[self._hold_since] < 0 and t >= x[TOUCHED_AT] + self._meet_s:
            # Held, and the hand has met the object: the arm stops pushing on it.
            x[self._hold] = hold_offset(self._hand_state.Eval(context)[self._arm], x[self._meet])
            x[self._hold_since] = t
        if x[TOUCHED_AT] >= 0:  # gripping: fingers that meet the object stop there and press
            q_now = self._hand_state.Eval(context)[self._fingers]
            targets = self._grip.target(t, _time(x, TOUCHED_AT), _time(x, OPENED_AT))
            _, x[self._frozen] = settle_on_contact(targets, q_now, segments, x[self._frozen])
        discrete_state.get_mutable_vector().SetFromVector(x)

    def _update_hold(self, context, x: np.ndarray, t: float) -> None:
        model = self._grip_hold[0]
        if x[self._engaged] == 0:  # not yet: a grip that lasts, once the hand closes, engages it
            if x[HOLDING] > 0 and x[TOUCHED_AT] >= 0:
                x[self._engage_since] = t if x[self._engage_since] < 0 else x[self._engage_since]
                if t - x[self._engage_since] >= model.engage_after_s:
                    X_WP, X_WO = self._palm_and_object_poses(context)
                    X_PO = np.linalg.inv(X_WP) @ X_WO
                    x[self._X_PO] = np.concatenate([X_PO[:3, :3].ravel(), X_PO[:3, 3]])
                    x[self._engaged] = 1.0
            else:
                x[self._engage_since] = -1.0
        elif x[self._engaged] > 0 and self._hold_wrench(context, x, *self._palm_and_object_poses(context))[2]:
            # Pulled out of the grip: it gives.
            x[self._engaged] = -1.0

    def _palm_and_object_poses(self, context) -> tuple[np.ndarray, np.ndarray]:
        palm, _, obj, _ = self._proximity
        poses = self._poses.Eval(context)
        return poses[palm].GetAsMatrix4(), poses[obj].GetAsMatrix4()

    def _hold_wrench(self, context, x: np.ndarray, X_WP: np.ndarray, X_WO: np.ndarray):
        palm, _, obj, _ = self._proximity
        v = self._velocities.Eval(context)
        X_PO = np.eye(4)
        X_PO[:3, :3] = x[self._X_PO][:9].reshape(3, 3)
        X_PO[:3, 3] = x[self._X_PO][9:]
        return hold_wrench(X_WP, v[palm].get_coeffs(), X_WO, v[obj].get_coeffs(), self._com_O, X_PO, self._hold_gains,
                           self._grip_hold[0])

    def _calc_hold_force(self, context, output) -> None:
        x = context.get_discrete_state_vector().value()
        if self._grip_hold is None or x[self._engaged] <= 0:
            output.set_value([])
            return
        X_WP, X_WO = self._palm_and_object_poses(context)
        force, torque, _ = self._hold_wrench(context, x, X_WP, X_WO)
        palm, _, obj, _ = self._proximity
        p_Wcm = X_WO[:3, :3] @ self._com_O + X_WO[:3, 3]
        on_object, on_palm = ExternallyAppliedSpatialForce(), ExternallyAppliedSpatialForce()
        on_object.body_index, on_object.p_BoBq_B = BodyIndex(obj), self._com_O
        on_object.F_Bq_W = SpatialForce(torque, force)
        on_palm.body_index, on_palm.p_BoBq_B = BodyIndex(palm), X_WP[:3, :3].T @ (p_Wcm - X_WP[:3, 3])
        on_palm.F_Bq_W = SpatialForce(-torque, -force)
        output.set_value([on_object, on_palm])

    def touched_at_s(self, context) -> float | None:
        """When the grip started (the object touched, or reached for); None until then."""
        return _time(context.get_discrete_state_vector().value(), TOUCHED_AT)

    def meeting_move_W(self, context) -> np.ndarray:
        """How far the arm moves the hand to meet the object (world, m; zero until the grip starts)."""
        return context.get_discrete_state_vector().value()[self._meet].copy()

    def _object_still(self, context) -> bool:
        if self._proximity is None:
            return True
        obj = self._proximity[2]
        return bool(np.linalg.norm(self._velocities.Eval(context)[obj].translational()) <= OBJECT_STILL_M_S)

    def _gap_to_object(self, context, require_still: bool = True, reach_m: float | None = None,
                       hand_points_P: np.ndarray | None = None) -> np.ndarray | None:
        """``gap_to_object`` (within ``reach_m``, default the grip's) for the hand (or
        ``hand_points_P`` of it) and the object as they are now (None while the object is
        still being brought in, with ``require_still``)."""
        if self._proximity is None or (require_still and not self._object_still(context)):
            return None
        palm, hand_P, obj, obj_O = self._proximity
        hand_P = hand_P if hand_points_P is None else hand_points_P
        poses = self._poses.Eval(context)
        X_WP, X_WO = poses[palm].GetAsMatrix4(), poses[obj].GetAsMatrix4()
        return gap_to_object(hand_P @ X_WP[:3, :3].T + X_WP[:3, 3], obj_O @ X_WO[:3, :3].T + X_WO[:3, 3],
                             self._reach_m if reach_m is None else reach_m)

    def _calc_desired(self, context, output: BasicVector):
        x = context.get_discrete_state_vector().CopyToVector()
        t = context.get_time()
        q = finger_targets(self._grip, t, _time(x, TOUCHED_AT), _time(x, OPENED_AT), x[self._frozen])
        arm = arm_offset(t, _time(x, TOUCHED_AT), x[self._meet], self._meet_s, _time(x, HELD_SINCE), self._take,
                         self._take_after_s, self._take_duration_s, hold_W=x[self._hold],
                         hold_since_s=_time(x, self._hold_since))
        output.SetFromVector(np.concatenate([q, arm, np.zeros(self._n + self._m)]))

    def _calc_holding(self, context, output: BasicVector):
        output.SetFromVector([context.get_discrete_state_vector().GetAtIndex(HOLDING)])
