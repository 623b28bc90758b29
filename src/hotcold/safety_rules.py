"""Safety rules as plug-ins: what a rule declares and the registry that holds them.

A safety rule is the stage between a follower's command and the drive
(``hotcold.safety``): it watches the two ultrasonic ranges while the robot drives forward
and, when an obstacle comes closer than ``min_range_m``, replaces the command by a
manoeuvre: back up ``back_m``, then rotate by ``turn_both_deg`` (both sensors see the
obstacle) or by ``turn_side_deg`` away from the side that sees it. Angles are
counter-clockwise positive (a positive turn is to the left), as everywhere in the project.

A rule is a :class:`SafetyRule`: its name, what it is, and its values. The built-in rules
(``none``, ``ultrasonic``, ``ultrasonic_prototype``) are registered here exactly as a user's
is, with :func:`register_safety_rule`; the configuration (``RobotConfig.safety``), the
engine and the runtime read the registry and name no rule. Every rule runs the one compiled
state machine of ``hotcold.safety`` with its own values, so a new rule compiles nothing. A
rule with a logic of its own (other than thresholds, a distance and two angles) would need
its own compiled decision bound into that state machine, as ``hotcold.policies.codegen``
binds a follower's step; that is not offered.

This module imports nothing heavy: the command line reads it to build its help.
"""

from __future__ import annotations

import difflib
import math
import threading
from dataclasses import dataclass

from hotcold.errors import ConfigError

__all__ = [
    "SafetyRule",
    "get_safety_rule",
    "register_safety_rule",
    "registered_safety_rules",
    "safety_rule_names",
]


@dataclass(frozen=True)
class SafetyRule:
    """A safety rule (module docstring). ``senses``: whether it reads the ultrasonic
    sensors at all (``none`` does not, and never replaces a command)."""

    name: str
    description: str
    senses: bool = True
    min_range_m: float = 0.25  # a sensor reading less than this sees an obstacle
    back_m: float = 0.0  # distance backed up before the rotation
    turn_both_deg: float = 0.0  # rotation when both sensors see an obstacle
    turn_side_deg: float = 0.0  # rotation away from an obstacle seen by one sensor

    def __post_init__(self) -> None:
        name = self.name
        if not isinstance(name, str) or not name.isidentifier() or name != name.lower():
            raise ConfigError(
                f"safety rule name {name!r}: use a lower-case Python identifier "
                "(letters, digits, _)"
            )
        if not isinstance(self.description, str) or not self.description.strip():
            raise ConfigError(f"safety rule {name!r}: description must be a non-empty text")
        if not isinstance(self.senses, bool):
            raise ConfigError(f"safety rule {name!r}: senses must be True or False")
        for field, lo, hi in (
            ("min_range_m", 0.0, 10.0),
            ("back_m", 0.0, 10.0),
            ("turn_both_deg", -360.0, 360.0),
            ("turn_side_deg", -360.0, 360.0),
        ):
            v = getattr(self, field)
            if (
                isinstance(v, bool)
                or not isinstance(v, (int, float))
                or not (math.isfinite(v) and lo <= v <= hi)
            ):
                raise ConfigError(
                    f"safety rule {name!r}: {field} must be a number in [{lo:g}, {hi:g}], got {v!r}"
                )


_REGISTRY: dict[str, SafetyRule] = {}
_LOCK = threading.RLock()


def register_safety_rule(rule: SafetyRule, *, replace: bool = False) -> SafetyRule:
    """Make ``rule`` known by its name; returns it. A name already registered by another
    rule is refused unless ``replace`` (the same rule again is a no-op)."""
    if not isinstance(rule, SafetyRule):
        raise ConfigError(f"register_safety_rule: expected a SafetyRule, got {rule!r}")
    with _LOCK:
        old = _REGISTRY.get(rule.name)
        if old is not None and old != rule and not replace:
            raise ConfigError(
                f"safety rule {rule.name!r} is already registered; pass replace=True to replace it"
            )
        _REGISTRY[rule.name] = rule
    return rule


def safety_rule_names() -> list[str]:
    """The registered rules' names, in the order they were registered (``none`` first)."""
    return list(_REGISTRY)


def get_safety_rule(name: object) -> SafetyRule:
    """The rule registered as ``name``; an unknown name is refused with the known ones."""
    if isinstance(name, str) and name in _REGISTRY:
        return _REGISTRY[name]
    known = list(_REGISTRY)
    close = difflib.get_close_matches(str(name), known, n=1)
    hint = f"; did you mean {close[0]!r}?" if close else ""
    raise ConfigError(f"unknown safety rule {name!r}{hint} (known: {', '.join(known)})")


def registered_safety_rules() -> dict[str, SafetyRule]:
    """Every registered rule, by name."""
    return dict(_REGISTRY)


# -- the built-in rules ------------------------------------------------------------------

register_safety_rule(
    SafetyRule(
        "none",
        "no safety rule: every command is driven (the open field of the paper's simulations, "
        "section 5.1, where nothing can be hit)",
        senses=False,
    )
)
register_safety_rule(
    SafetyRule(
        "ultrasonic",
        "section 5.2.1 of the paper: both sensors below 25 cm: back 10 cm, turn 45°; only "
        "the right one: back 10 cm, turn 10° left; only the left one: back, turn 10° right",
        min_range_m=0.25,
        back_m=0.10,
        turn_both_deg=45.0,
        turn_side_deg=10.0,
    )
)
register_safety_rule(
    SafetyRule(
        "ultrasonic_prototype",
        "the authors' published robot program (PROTOTYPE.md): no backing up; both sensors "
        "below 25 cm: turn 180°; one side: turn 10° away from it",
        min_range_m=0.25,
        back_m=0.0,
        turn_both_deg=180.0,
        turn_side_deg=10.0,
    )
)
