"""The paper's hand frame (Sec. III-C, "Handover pose matching").

c: the geometric centre, the mean of the hand's vertices. d: unit vector from the wrist to
the tip of the middle finger (the x axis). p: the palm normal, out of the palm (the z
axis), made orthogonal to d: p ← unit(p − (p·d) d). R = [d, p×d, p] (columns), a proper
rotation.

The palm normal comes from the cross product (wrist→index MCP) × (wrist→pinky MCP): both
vectors are fixed to the palm (the MCP joints move only with the wrist), so p does not
wobble with finger flexion. For any right hand that product points out of the palm
(palm towards you, fingers up: index on your right, pinky on your left, and
right × left-ish = towards you); handedness is invariant under rotation, so the sign is a
property of the side only — +1 for the right hand, −1 for the left — and the same rule
serves the official MANO model.
"""

from __future__ import annotations

import numpy as np

from handover.types import Hand, HandFrame

# Orthonormalising p against d divides by |p − (p·d)d| = sin∠(d, p); below sin 3° the
# result is dominated by noise, so the frame is called degenerate and a fallback is used.
DEGENERATE_SIN = np.sin(np.radians(3.0))
_MIN_LENGTH = 1e-9

_WRIST, _INDEX_MCP, _MIDDLE_MCP, _PINKY_MCP, _MIDDLE_TIP = 0, 1, 4, 7, 18
PALM_KEYPOINTS = (0, 1, 4, 7, 10)  # the wrist and the four finger MCPs: fixed to the palm


def palm_centre_from_keypoints(keypoints) -> np.ndarray:
    """The palm's own centre, the mean of the wrist and the four knuckles: it does not move
    with the fingers (the hand frame's vertex-mean centre moves out as they open)."""
    return np.asarray(keypoints, dtype=float)[list(PALM_KEYPOINTS)].mean(axis=0)


# Where a receiver takes an object: out from the palm along its normal (the benchmark's
# reach check, after R2HandoverSim, counts an object that arrives within 10 cm of it).
RECEIVING_POINT_OFFSET_M = 0.12


def receiving_point(keypoints, palm_normal) -> np.ndarray:
    """``RECEIVING_POINT_OFFSET_M`` out from the palm's own centre along ``palm_normal``."""
    n = np.asarray(palm_normal, dtype=float)
    return palm_centre_from_keypoints(keypoints) + RECEIVING_POINT_OFFSET_M * n / np.linalg.norm(n)


def palm_normal_from_keypoints(keypoints, side: Hand | str) -> np.ndarray:
    """Unnormalised palm normal (wrist→index MCP) × (wrist→pinky MCP), signed by side."""
    kp = np.asarray(keypoints, dtype=float)
    n = np.cross(kp[_INDEX_MCP] - kp[_WRIST], kp[_PINKY_MCP] - kp[_WRIST])
    return n if Hand(side) == Hand.RIGHT else -n


def compute_hand_frame(vertices, keypoints, side: Hand | str) -> HandFrame:
    """Hand frame of one posed hand: vertices (V, 3), keypoints (21, 3) in MANO/smplx order."""
    v = np.asarray(vertices, dtype=float)
    kp = np.asarray(keypoints, dtype=float)
    if kp.shape != (21, 3):
        raise ValueError(f"keypoints must be (21, 3), got {kp.shape}")
    center = v.mean(axis=0)
    d = kp[_MIDDLE_TIP] - kp[_WRIST]
    p = palm_normal_from_keypoints(kp, side)
    # If the middle finger curls back onto the palm normal, the palm's own long axis
    # (wrist → middle MCP, fixed to the palm) is the most meaningful substitute for d.
    return frame_from_vectors(center, d, p, fallback_direction=kp[_MIDDLE_MCP] - kp[_WRIST])


def frame_from_vectors(center, direction, palm_normal, fallback_direction=None) -> HandFrame:
    """Orthonormalise (d, p) into R = [d, p×d, p]; never NaN.

    Degenerate cases (reported with ``degenerate=True`` and a ``note``): zero-length d or p,
    or d ∥ p (angle under 3°). Fallbacks: d → ``fallback_direction`` if given and usable,
    else a unit vector ⟂ p; p → the component of the world axis least aligned with d
    that is ⟂ d (preferring +z, the usual "palm up")."""
    c = np.asarray(center, dtype=float).reshape(3)
    d_raw = np.asarray(direction, dtype=float).reshape(3)
    p_raw = np.asarray(palm_normal, dtype=float).reshape(3)
    notes: list[str] = []
    d_len, p_len = np.linalg.norm(d_raw), np.linalg.norm(p_raw)
    p = p_raw / p_len if p_len > _MIN_LENGTH else None
    if p is None:
        notes.append("palm normal has zero length")

    d = d_raw / d_len if d_len > _MIN_LENGTH else None
    if d is None:
        notes.append("direction (wrist to middle fingertip) has zero length")
    elif p is not None and np.linalg.norm(p - p.dot(d) * d) < DEGENERATE_SIN:
        notes.append(f"direction and palm normal are parallel (angle {np.degrees(np.arccos(np.clip(abs(p.dot(d)), 0, 1))):.1f} deg)")
        d = None  # keep p (the palm is better defined than a curled finger) and replace d

    if d is None:
        d = _usable_fallback(fallback_direction, p)
        if d is not None:
            notes.append("used the fallback direction")
        elif p is not None:
            d = _perpendicular(p)
            notes.append("used an arbitrary direction perpendicular to the palm normal")
        else:
            d = np.array([1.0, 0.0, 0.0])
            notes.append("used world x as direction")
    if p is None:
        p = _perpendicular(d, prefer=np.array([0.0, 0.0, 1.0]))
        notes.append("used a world axis perpendicular to the direction as palm normal")

    p_perp = p - p.dot(d) * d
    p = p_perp / np.linalg.norm(p_perp)  # non-zero: every path above ensures p ∦ d
    y = np.cross(p, d)
    R = np.stack((d, y, p), axis=1)
    return HandFrame(center_m=c, direction=d, palm_normal=p, R=R, degenerate=bool(notes), note="; ".join(notes))


def _usable_fallback(fallback, p) -> np.ndarray | None:
    if fallback is None:
        return None
    f = np.asarray(fallback, dtype=float).reshape(3)
    n = np.linalg.norm(f)
    if n <= _MIN_LENGTH:
        return None
    f = f / n
    if p is not None and np.linalg.norm(p - p.dot(f) * f) < DEGENERATE_SIN:
        return None
    return f


def _perpendicular(v: np.ndarray, prefer: np.ndarray | None = None) -> np.ndarray:
    """A unit vector ⟂ v: ``prefer`` made orthogonal if it is not (nearly) parallel to v,
    else the world axis least aligned with v, made orthogonal."""
    candidates = [] if prefer is None else [prefer]
    candidates.append(np.eye(3)[np.argmin(np.abs(v))])
    for a in candidates:
        w = a - a.dot(v) * v
        n = np.linalg.norm(w)
        if n > 0.1:
            return w / n
    raise AssertionError("unreachable: the least aligned axis is at least 35° off v")
