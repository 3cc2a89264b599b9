"""Torch's intra-op thread count held fixed while a computation runs.

A float reduction split over a different number of threads sums in a different order;
an iterative optimisation (the imagined hand's refinement, the hand fit) carries the
last bits of that difference into a different answer. Fixing the count makes a seeded
run give the same result on a laptop, on two cores and inside a benchmark worker."""

from __future__ import annotations

from contextlib import contextmanager

import torch


@contextmanager
def torch_threads(count: int):
    """Run the block with ``count`` (at least 1) intra-op threads; restore them after."""
    before = torch.get_num_threads()
    torch.set_num_threads(max(1, int(count)))
    try:
        yield
    finally:
        torch.set_num_threads(before)
