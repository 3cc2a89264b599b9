"""Shared test set-up: no network, headless rendering, deterministic threads."""

import os
import socket

import pytest

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("TRANSFORMERS_OFFLINE", "1")


@pytest.fixture(autouse=True)
def _no_network(monkeypatch):
    """Any connection to a non-loopback address fails the test: everything runs offline."""
    real_connect = socket.socket.connect

    def guarded(self, address):
        host = address[0] if isinstance(address, tuple) else address
        if isinstance(host, str) and not (host.startswith("127.") or host in ("localhost", "::1") or host.startswith("/")):
            raise AssertionError(f"test tried to reach the network: {address}")
        return real_connect(self, address)

    monkeypatch.setattr(socket.socket, "connect", guarded)


@pytest.fixture(scope="module")
def hammer_handover():
    """A hammer on the table, a receiving right hand (seed 3), the prior's imagined hand
    and the selection for them: (object, imagined hand, receiving hand, selection)."""
    import numpy as np

    from handover.hand import sample_receiving_hand
    from handover.imagery.prior import prior_imagined_hand
    from handover.objects import load_object
    from handover.planning.handover_grasp import select_handover_grasp

    obj = load_object("hammer")
    imagined = prior_imagined_hand(obj, "right")
    real = sample_receiving_hand(3, side="right", beta=np.zeros(10))
    X_WO_table = np.array([[1, 0, 0, 0.45], [0, 1, 0, -0.15], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    selection = select_handover_grasp(obj, imagined, real.frame, "inward", X_WO_table, real_hand_vertices_W=real.vertices_W_m).selection
    assert selection.feasible, selection.reason
    return obj, imagined, real, selection
