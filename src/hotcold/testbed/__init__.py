"""The paper's experimental testbed (section 5.2.2): the hall, its three scenarios under
normal and elevated interference, as configurations of the one engine (``hotcold.sim``).

The scenarios import nothing heavy (the command line reads them to build its help); the
runner, which needs numpy and the engine, is imported on first use."""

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
    "iteration_table",
    "run_scenario",
    "scenario",
    "statistics",
    "scenario_config",
]

_RUNNER = ("ScenarioRun", "iteration_metrics", "iteration_table", "run_scenario", "statistics")


def __getattr__(name: str):
    if name in _RUNNER:
        from hotcold.testbed import runner

        return getattr(runner, name)
    raise AttributeError(f"module 'hotcold.testbed' has no attribute {name!r}")
