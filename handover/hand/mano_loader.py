"""Optional: the official MANO model (``MANO_RIGHT.pkl`` / ``MANO_LEFT.pkl``) behind the
same ``HandModel`` interface, for users who hold a MANO licence (https://mano.is.tue.mpg.de;
the files cannot ship with this project).

The files are Python-2 pickles whose arrays are partly ``chumpy`` objects. chumpy is not
needed: a custom Unpickler maps every chumpy class to ``_ChumpyShim``, which keeps the
pickled state and exposes the array as ``.r`` (chumpy's name for "the value"), and maps
old ``scipy.sparse.csc``-style paths to today's scipy classes.

MANO's forward (Romero et al. 2017, "Embodied Hands"), which ``HandModel.forward`` runs
when given this data:
    v_shaped = v_template + shapedirs · β
    J        = J_regressor · v_shaped         (precomputed: J_t + (J_regressor · shapedirs) β)
    v_posed  = v_shaped + posedirs · vec(R_j − I for the 15 non-root joints)
    vertices = LBS(v_posed, J, θ, weights) + t
Keys used: v_template (778,3), shapedirs (778,3,10), posedirs (778,3,135), J_regressor
(16,778, scipy sparse or dense), weights (778,16), kintree_table (2,16), f (1538,3);
optional hands_components (45,45) and hands_mean (45,) for MANO's PCA pose space.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np

from handover.types import Hand

# smplx's MANO fingertip vertex ids (vertex_ids.py, "mano"): thumb, index, middle, ring, pinky.
MANO_FINGERTIP_IDS = np.array([744, 320, 443, 554, 671], dtype=np.int64)
REQUIRED_KEYS = ("v_template", "shapedirs", "posedirs", "J_regressor", "weights", "kintree_table", "f")


class ManoFileError(ValueError):
    """The MANO file is missing, unreadable or lacks what the model needs."""


class _ChumpyShim:
    """Stands in for any chumpy class: stores the pickled state, serves the array."""

    def __new__(cls, *args, **kwargs):
        return object.__new__(cls)

    def __init__(self, *args, **kwargs):
        pass

    def __setstate__(self, state):
        self.__dict__["_state"] = state if isinstance(state, dict) else {"x": state}

    @property
    def r(self) -> np.ndarray:
        state = self.__dict__.get("_state", {})
        for key in ("x", "r", "a"):
            if key in state:
                value = state[key]
                return value.r if isinstance(value, _ChumpyShim) else np.asarray(value)
        raise ManoFileError(f"a chumpy object in the file holds no array (state keys: {sorted(state)})")

    def __array__(self, dtype=None, copy=None):
        a = self.r
        return a.astype(dtype) if dtype is not None else a


class _ManoUnpickler(pickle.Unpickler):
    def find_class(self, module, name):
        if module == "chumpy" or module.startswith("chumpy."):
            return _ChumpyShim
        if module.startswith("scipy.sparse"):
            import scipy.sparse

            if hasattr(scipy.sparse, name):
                return getattr(scipy.sparse, name)
        return super().find_class(module, name)


def read_mano_pickle(path) -> dict:
    """The raw dictionary of a MANO pickle, chumpy arrays turned into numpy arrays."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(
            f"MANO model file not found: {path}. MANO is licensed and not shipped with this "
            "project; download MANO_RIGHT.pkl / MANO_LEFT.pkl from https://mano.is.tue.mpg.de "
            "and pass its path, or use the open HandModel('right'|'left')."
        )
    try:
        with path.open("rb") as fh:
            raw = _ManoUnpickler(fh, encoding="latin1").load()
    except Exception as exc:  # corrupt or not a pickle at all
        raise ManoFileError(f"could not read MANO file {path}: {type(exc).__name__}: {exc}") from exc
    if not isinstance(raw, dict):
        raise ManoFileError(f"MANO file {path} holds a {type(raw).__name__}, expected a dict")
    return {k: (v.r if isinstance(v, _ChumpyShim) else v) for k, v in raw.items()}


def _dense(a) -> np.ndarray:
    return np.asarray(a.toarray() if hasattr(a, "toarray") else a, dtype=np.float64)


def load_mano_data(path, side: Hand | str | None = None, fingertip_ids=None, num_betas: int = 10):
    """Parse a MANO file into ``model.LBSData`` and its side.

    ``side`` defaults to the file name (``..LEFT..`` / ``..RIGHT..``). ``fingertip_ids``
    defaults to smplx's MANO ids when the mesh has 778 vertices."""
    from handover.hand.model import LBSData

    path = Path(path)
    raw = read_mano_pickle(path)
    missing = [k for k in REQUIRED_KEYS if k not in raw]
    if missing:
        raise ManoFileError(f"MANO file {path} lacks the key(s) {', '.join(missing)} (has: {', '.join(sorted(raw))})")

    v_template = _dense(raw["v_template"])
    num_v = v_template.shape[0]
    if v_template.ndim != 2 or v_template.shape[1] != 3:
        raise ManoFileError(f"MANO file {path}: v_template must be (V, 3), got {v_template.shape}")
    weights = _dense(raw["weights"])
    num_j = weights.shape[1] if weights.ndim == 2 else -1
    shapedirs = _dense(raw["shapedirs"])[..., :num_betas]
    posedirs = _dense(raw["posedirs"])
    j_regressor = _dense(raw["J_regressor"])
    kintree = np.asarray(_dense(raw["kintree_table"]), dtype=np.int64)
    faces = np.asarray(_dense(raw["f"]), dtype=np.int64)
    expected = {
        "shapedirs": (shapedirs.shape, (num_v, 3, shapedirs.shape[-1])),
        "posedirs": (posedirs.shape, (num_v, 3, 9 * (num_j - 1))),
        "J_regressor": (j_regressor.shape, (num_j, num_v)),
        "weights": (weights.shape, (num_v, num_j)),
        "kintree_table": (kintree.shape, (2, num_j)),
    }
    for key, (got, want) in expected.items():
        if tuple(got) != tuple(want):
            raise ManoFileError(f"MANO file {path}: {key} has shape {tuple(got)}, expected {want}")
    if faces.ndim != 2 or faces.shape[1] != 3 or faces.max() >= num_v:
        raise ManoFileError(f"MANO file {path}: f must be (F, 3) vertex indices, got {faces.shape}")

    # kintree_table[0] lists parents (root's is a large sentinel), [1] the joint ids.
    parents = [-1] * num_j
    id_to_index = {int(j): i for i, j in enumerate(kintree[1])}
    for i in range(num_j):
        if i == 0:
            continue
        parent_id = int(kintree[0, i])
        if parent_id not in id_to_index:
            raise ManoFileError(f"MANO file {path}: kintree_table names an unknown parent {parent_id} for joint {i}")
        parents[id_to_index[int(kintree[1, i])]] = id_to_index[parent_id]

    if fingertip_ids is None:
        if num_v <= MANO_FINGERTIP_IDS.max():
            raise ManoFileError(f"MANO file {path} has {num_v} vertices; pass fingertip_ids explicitly")
        fingertip_ids = MANO_FINGERTIP_IDS
    fingertip_ids = np.asarray(fingertip_ids, dtype=np.int64)

    if side is None:
        name = path.name.upper()
        if "LEFT" in name:
            side = Hand.LEFT
        elif "RIGHT" in name:
            side = Hand.RIGHT
        else:
            raise ManoFileError(f"cannot tell the side from the file name {path.name}; pass side='left'|'right'")
    data = LBSData(
        v_template=v_template,
        shapedirs=shapedirs,
        j_template=j_regressor @ v_template,
        j_shapedirs=np.einsum("jv,vks->jks", j_regressor, shapedirs),
        weights=weights,
        parents=tuple(parents),
        faces=faces,
        fingertip_ids=fingertip_ids,
        posedirs=posedirs if np.any(posedirs) else None,
    )
    return data, Hand(side)


def mano_pca_to_axis_angle(path_or_raw, pca_coeffs, add_mean: bool = True) -> np.ndarray:
    """MANO's PCA finger pose → the 15 finger joints' axis-angle (15, 3):
    ``hands_mean + coeffs · hands_components[:n]`` (smplx's ``flat_hand_mean=False``
    corresponds to ``add_mean=True``)."""
    raw = path_or_raw if isinstance(path_or_raw, dict) else read_mano_pickle(path_or_raw)
    for key in ("hands_components", "hands_mean"):
        if key not in raw:
            raise ManoFileError(f"MANO data lacks {key}, needed for the PCA pose space")
    comps = _dense(raw["hands_components"])
    coeffs = np.asarray(pca_coeffs, dtype=np.float64)
    pose = coeffs @ comps[: len(coeffs)]
    if add_mean:
        pose = pose + _dense(raw["hands_mean"])
    return pose.reshape(-1, 3)
