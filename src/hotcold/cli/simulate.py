"""`hotcold simulate` (placeholder until the simulator lands)."""

from __future__ import annotations


def simulate() -> None:
    """Run the batch simulator and print the KPIs per run."""
    raise SystemExit("not yet")
