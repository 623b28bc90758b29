"""Tracker policies: Hot-Cold, trilateration and the static control, one compiled core."""

from hotcold.policies.config import POLICIES, VARIANTS, PolicyConfig, pack_policy
from hotcold.policies.controller import Controller, Decision

__all__ = ["POLICIES", "VARIANTS", "Controller", "Decision", "PolicyConfig", "pack_policy"]
