"""Closed-form inverse kinematics of the UR5e: all (up to 8) joint solutions of a flange pose.

The UR arms have three parallel middle axes and a spherical-less wrist whose offsets make
the problem solvable in closed form; this follows the construction of K. P. Hawkins,
"Analytic Inverse Kinematics for the Universal Robots UR-5/UR-10 Arms" (Georgia Tech,
2013) on Universal Robots' published DH table (``modelgen.ur5e``), in the standard DH
convention T_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i). Each answer is checked
by forward kinematics, so a pose out of reach or a singular wrist gives fewer solutions,
never a wrong one.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from handover.modelgen.ur5e import DH_A_M, DH_ALPHA_RAD, DH_D_M, X_BASE_LINK_DH, dh_forward_kinematics

_A, _D, _ALPHA = np.asarray(DH_A_M, float), np.asarray(DH_D_M, float), np.asarray(DH_ALPHA_RAD, float)


def forward_kinematics(q: np.ndarray) -> np.ndarray:
    """T_06: the DH flange frame in the DH base frame at joints q (6,)."""
    return X_BASE_LINK_DH.T @ dh_forward_kinematics(q)  # base_link's DH chain, less the turn to base_link


def tcp_position_W(q: np.ndarray) -> np.ndarray:
    """The 2FG7's TCP in the world at joints q (6,): the UR5e's base_link sits at the world
    origin, as the station and ``ArmModel`` weld it, and the TCP is ``TCP_OFFSET_M`` out
    along the flange's z."""
    return tcp_pose_W(q)[:3, 3]


def tcp_pose_W(q: np.ndarray) -> np.ndarray:
    """The 2FG7's TCP pose in the world (4x4) at joints q (6,), oriented as the flange."""
    from handover.modelgen.gripper_2fg7 import TCP_OFFSET_M

    X = dh_forward_kinematics(np.asarray(q, float))
    X[:3, 3] += X[:3, 2] * TCP_OFFSET_M
    return X


def joint_offset_for_tcp_shift(q: np.ndarray, shift_W: np.ndarray, step_rad: float = 1e-6, damping: float = 1e-3) -> np.ndarray:
    """The joint offset (6,) that moves the TCP by ``shift_W`` (3, m, small) from joints q
    and keeps its orientation: the TCP's Jacobian by finite differences of the forward
    kinematics, inverted by damped least squares (bounded near a singular wrist), with one
    Newton correction (a 3 cm shift then lands within a few tenths of a millimetre)."""
    q = np.asarray(q, float)
    X0 = tcp_pose_W(q)

    def twist(X):  # the TCP's displacement from X0: translation, then rotation (axis times angle)
        dR = X[:3, :3] @ X0[:3, :3].T
        return np.concatenate([X[:3, 3] - X0[:3, 3], 0.5 * np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]])])

    J = np.empty((6, 6))
    for i in range(6):
        dq = np.zeros(6)
        dq[i] = step_rad
        J[:, i] = twist(tcp_pose_W(q + dq)) / step_rad
    inverse = J.T @ np.linalg.inv(J @ J.T + damping**2 * np.eye(6))
    target = np.concatenate([np.asarray(shift_W, float), np.zeros(3)])
    dq = inverse @ target
    return dq + inverse @ (target - twist(tcp_pose_W(q + dq)))


@njit(cache=True)
def _dh_nb(i, q, A, D, ALPHA):
    """``modelgen.ur5e.dh_link_transform``, compiled (a test holds the two equal)."""
    ct, st = math.cos(q), math.sin(q)
    ca, sa = math.cos(ALPHA[i]), math.sin(ALPHA[i])
    T = np.zeros((4, 4))
    T[0, 0], T[0, 1], T[0, 2], T[0, 3] = ct, -st * ca, st * sa, A[i] * ct
    T[1, 0], T[1, 1], T[1, 2], T[1, 3] = st, ct * ca, -ct * sa, A[i] * st
    T[2, 1], T[2, 2], T[2, 3] = sa, ca, D[i]
    T[3, 3] = 1.0
    return T


@njit(cache=True)
def _rigid_inverse(T):
    out = np.eye(4)
    for i in range(3):
        for j in range(3):
            out[i, j] = T[j, i]
        out[i, 3] = -(T[0, i] * T[0, 3] + T[1, i] * T[1, 3] + T[2, i] * T[2, 3])
    return out


@njit(cache=True)
def _solve(T06, A, D, ALPHA, wanted, tolerance_m):
    """The 8 branches' solutions (8, 6) and which exist (8,): see inverse_kinematics."""
    sols = np.zeros((8, 6))
    found = np.zeros(8, np.bool_)
    d4, d6, a2, a3 = D[3], D[5], A[1], A[2]
    p05x = T06[0, 3] - d6 * T06[0, 2]
    p05y = T06[1, 3] - d6 * T06[1, 2]
    r = math.hypot(p05x, p05y)
    if r < abs(d4):  # the wrist centre inside the shoulder's offset cylinder
        return sols, found
    psi, phi = math.atan2(p05y, p05x), math.acos(d4 / r)
    T60 = _rigid_inverse(T06)
    for shoulder in range(2):
        if not (wanted[4 * shoulder] or wanted[4 * shoulder + 1] or wanted[4 * shoulder + 2] or wanted[4 * shoulder + 3]):
            continue
        q1 = psi + phi + math.pi / 2 if shoulder == 0 else psi - phi + math.pi / 2
        s1, c1 = math.sin(q1), math.cos(q1)
        c5 = (T06[0, 3] * s1 - T06[1, 3] * c1 - d4) / d6
        if abs(c5) > 1.0 + 1e-9:
            continue
        for wrist in range(2):
            b0 = 4 * shoulder + 2 * wrist
            if not (wanted[b0] or wanted[b0 + 1]):
                continue
            q5 = math.acos(min(1.0, max(-1.0, c5)))
            if wrist == 1:
                q5 = -q5
            s5 = math.sin(q5)
            if abs(s5) < 1e-9:  # wrist singular: q6 is free; take 0
                q6 = 0.0
            else:
                q6 = math.atan2((-T60[1, 0] * s1 + T60[1, 1] * c1) / s5, (T60[0, 0] * s1 - T60[0, 1] * c1) / s5)
            T14 = _rigid_inverse(_dh_nb(0, q1, A, D, ALPHA)) @ T06 @ _rigid_inverse(_dh_nb(4, q5, A, D, ALPHA) @ _dh_nb(5, q6, A, D, ALPHA))
            # Joints 2 and 3 move the wrist in frame 1's x-y plane: a planar two-link arm.
            px, py = T14[0, 3], T14[1, 3]
            c3 = (px * px + py * py - a2 * a2 - a3 * a3) / (2.0 * a2 * a3)
            if abs(c3) > 1.0 + 1e-9:
                continue
            for elbow in range(2):
                b = b0 + elbow
                if not wanted[b]:
                    continue
                q3 = math.acos(min(1.0, max(-1.0, c3)))
                if elbow == 1:
                    q3 = -q3
                q2 = math.atan2(py, px) - math.atan2(a3 * math.sin(q3), a2 + a3 * math.cos(q3))
                T34 = _rigid_inverse(_dh_nb(1, q2, A, D, ALPHA) @ _dh_nb(2, q3, A, D, ALPHA)) @ T14
                q4 = math.atan2(T34[1, 0], T34[0, 0])
                q = np.array([q1, q2, q3, q4, q5, q6])
                for j in range(6):
                    q[j] = (q[j] + math.pi) % (2 * math.pi) - math.pi
                # Checked by forward kinematics: a wrong answer is never returned.
                T = np.eye(4)
                for j in range(6):
                    T = T @ _dh_nb(j, q[j], A, D, ALPHA)
                err_p = math.sqrt((T[0, 3] - T06[0, 3]) ** 2 + (T[1, 3] - T06[1, 3]) ** 2 + (T[2, 3] - T06[2, 3]) ** 2)
                err_r = np.abs(T[:3, :3] - T06[:3, :3]).max()
                if err_p < tolerance_m and err_r < 1e-6:
                    sols[b] = q
                    found[b] = True
    return sols, found


def inverse_kinematics(T06: np.ndarray, tolerance_m: float = 1e-6, branches=None) -> dict[int, np.ndarray]:
    """Every joint solution (each angle in [-pi, pi)) with forward_kinematics(q) == T06,
    by its branch: 4 * shoulder + 2 * wrist + elbow, each 0 or 1 (the sign chosen for
    q1's offset, q5 and q3). Configurations on one branch move into each other without
    passing a singularity; those on two branches do not. ``branches``: only these (the
    others are not computed). Compiled (numba): the grasp selection asks it of every
    grasp it checks."""
    wanted = np.zeros(8, bool)
    wanted[list(range(8) if branches is None else branches)] = True
    sols, found = _solve(np.ascontiguousarray(T06, dtype=float), _A, _D, _ALPHA, wanted, float(tolerance_m))
    return {int(b): sols[b].copy() for b in np.flatnonzero(found)}
