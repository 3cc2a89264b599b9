"""The intent stage's value types; they live in handover.types with the other types that
cross stage boundaries, and are re-exported here."""

from handover.types import HandSource, IntentResult, Utterance

__all__ = ["HandSource", "IntentResult", "Utterance"]
