"""The paper's experimental testbed (section 5.2.2): the hall, its three scenarios under
normal and elevated interference, as configurations of the one engine (``hotcold.sim``)."""

from hotcold.testbed.runner import ScenarioRun, iteration_metrics, run_scenario, statistics
from hotcold.testbed.scenarios import (
    NOISE_LEVELS,
    SCENARIO2_DESTINATIONS,
    SCENARIOS,
    Scenario,
    scenario,
    scenario_config,
)

__all__ = [
    "NOISE_LEVELS",
    "SCENARIO2_DESTINATIONS",
    "SCENARIOS",
    "Scenario",
    "ScenarioRun",
    "iteration_metrics",
    "run_scenario",
    "scenario",
    "statistics",
    "scenario_config",
]
