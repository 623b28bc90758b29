"""Tracker policies: Hot-Cold, trilateration, the static control, the particle filter and the
RSS-gradient follower (and adaptive Hot-Cold), one compiled core."""

from hotcold.policies.config import PolicyConfig, pack_policy
from hotcold.policies.controller import BatchDecision, Controller, ControllerBatch, Decision, Pose

__all__ = [
    "BatchDecision",
    "Controller",
    "ControllerBatch",
    "Decision",
    "PolicyConfig",
    "Pose",
    "pack_policy",
]
