"""Hand perception core (numpy / torch / OpenCV, no Drake systems): skin-and-depth
segmentation, a two-sided fit of the hand model for both sides, the paper's hand frame."""

from handover.perception.hand_fitting import FitConfig, FitResult, fit_hand
from handover.perception.hand_perception import HandPerceptionConfig, perceive_hand
from handover.perception.hand_segmentation import (
    SKIN_RGBA,
    RgbdView,
    SegmentationConfig,
    segment_hand,
    skin_mask,
)

__all__ = [
    "SKIN_RGBA",
    "FitConfig",
    "FitResult",
    "HandPerceptionConfig",
    "RgbdView",
    "SegmentationConfig",
    "fit_hand",
    "perceive_hand",
    "segment_hand",
    "skin_mask",
]
