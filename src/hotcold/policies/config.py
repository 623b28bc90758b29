"""Typed, validated follower options and their packing into the compiled records.

The options every follower shares and the registry are in ``hotcold.policies.follower``;
each follower's own options are declared in its module (``HotColdConfig`` in
``hotcold.policies.hotcold``, ``TrilaterationConfig``, ``ParticleConfig``,
``GradientConfig``, ``AdaptiveConfig``, ``StaticConfig``, or a user's).
``PolicyConfig(name=…, **options)`` builds the named follower's options.
"""

from __future__ import annotations

from hotcold.policies.follower import PolicyConfig, pack_policy

__all__ = ["PolicyConfig", "pack_policy"]
