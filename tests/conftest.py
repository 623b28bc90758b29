"""Markers for the heavy tests, so that ``make test-fast`` can leave them out.

``make test`` runs everything; ``make test-fast`` runs
``pytest -m "not (subprocess or dask or browser or fuzz or reproduce or slow)"``.
The markers are registered in pyproject.toml.

``make test`` runs the suite on two pytest-xdist workers (``--dist loadgroup``), a module at
a time: each module's tests run in one worker, in order, so its fixtures are made once.
The tests that serve or discover on loopback (the IoT modules) and those that start a Dask
cluster share one group, so they never run beside each other (two DNS-SD responders or two
clusters on one machine are a test's own business, not the suite's).

Each heavy test is named once in ``HEAVY`` below, by the rule of the key:

- ``"test_x.py"``: every test of the module;
- ``"test_x.py::test_name"``: every parametrisation of that test function;
- ``"test_x.py::test_name[id]"``: one parametrisation.

A key that names a test function its module lacks (a test renamed or removed) is an error
at collection, so that the list cannot silently go stale. A new test
that starts a process, a Dask cluster or a browser belongs here (or in its module, as
``pytestmark = pytest.mark.<marker>``).
"""

from __future__ import annotations

import signal
import warnings

import pytest

SUBPROCESS = "subprocess"  # starts a Python interpreter, the CLI or a server process
DASK = "dask"  # starts a Dask cluster (scheduler and worker processes)
BROWSER = "browser"  # drives a real browser
FUZZ = "fuzz"  # schemathesis fuzzing, or hypothesis with hundreds of examples
REPRODUCE = "reproduce"  # runs the reproduce job (all figures and claims)
SLOW = "slow"  # in-process but takes seconds of compute or waiting (timed warm, 2 cores)

HEAVY: dict[str, tuple[str, ...]] = {
    # --- whole modules
    "test_cli_errors.py": (SUBPROCESS,),  # every test runs `python -m hotcold ...`
    "test_cli_signals.py": (SUBPROCESS,),  # signals sent to `python -m hotcold ...`
    "test_iot_crash.py": (SUBPROCESS,),  # kills node processes
    "test_iot_dashboard.py": (BROWSER,),
    "test_iot_fuzz.py": (FUZZ,),
    "test_numba_start.py": (SUBPROCESS,),
    "test_runtime_cli.py": (SUBPROCESS,),  # every test runs `hotcold follow` as a process
    "test_experiments_reproduce.py": (REPRODUCE,),
    "test_compare.py": (SLOW,),  # its module fixture runs the comparison study
    "test_experiments_claims.py": (SLOW,),  # each test evaluates claims on simulated runs
    "test_iot_global.py": (SLOW,),  # nodes, Biospaces and discovery on loopback, with timers
    "test_trilateration_study.py": (SLOW,),
    # --- single tests
    "test_cli_errors.py::test_ctrl_c_stops_reproduce": (REPRODUCE,),
    "test_cli_errors.py::test_ctrl_c_stops_a_sweep_and_a_rerun_resumes_it[1]": (DASK,),
    "test_cli_signals.py::test_sigterm_stops_a_sweep_as_ctrl_c_does_and_a_rerun_resumes[1]": (
        DASK,
    ),
    "test_cli_signals.py::test_no_dashboard_port_warning_when_another_cluster_holds_8787": (DASK,),
    "test_compare.py::test_command_line_rejects_quick_with_seeds_and_help_stays_light": (
        SUBPROCESS,
    ),
    # run_sweep with its default: two local Dask workers
    "test_docs_run.py::test_the_docs_python_examples_run[reproduce.md#1]": (DASK,),
    "test_docs_run.py::test_the_numbered_examples_run[02_sweep_and_figure.py]": (DASK,),
    # a (short) CMA-ES training on the engine, then its held-out evaluation
    "test_docs_run.py::test_the_numbered_examples_run[06_learn_a_follower.py]": (SLOW,),
    # the `run` fixture: reproduce(quick=True)
    "test_experiments_phi_study.py::test_section_and_figures_exist": (REPRODUCE,),
    "test_experiments_phi_study.py::test_csv_has_the_right_series": (REPRODUCE,),
    "test_experiments_phi_study.py::test_dynamic_optimum_is_what_the_data_says": (REPRODUCE,),
    "test_experiments_phi_study.py::"
    "test_the_marked_set_is_the_phi_indistinguishable_from_the_best": (REPRODUCE,),
    "test_experiments_sweep.py::test_dask_one_worker_via_scheduler_and_two_workers_agree": (DASK,),
    "test_experiments_sweep.py::test_killed_sweep_resumes_to_the_identical_table": (SUBPROCESS,),
    "test_iot_global.py::test_killing_a_biospace_leaves_the_other_serving_its_own_biobots": (
        SUBPROCESS,
    ),
    "test_iot_global_parts.py::test_the_commands_refuse_bad_input_with_one_line": (SUBPROCESS,),
    "test_iot_global_parts.py::test_hotcold_demo_serves_the_system_and_stops_cleanly_on_ctrl_c": (
        SUBPROCESS,
    ),
    "test_jit_cache.py::test_numba_is_pointed_at_the_keyed_folder": (SUBPROCESS,),
    "test_jit_cache.py::test_child_processes_use_the_parents_folder": (SUBPROCESS,),
    "test_provenance.py::test_a_resumed_sweep_says_it_computed_nothing": (SUBPROCESS,),
    "test_provenance.py::test_analysis_json_and_files_carry_provenance": (SUBPROCESS,),
    "test_public_api.py::test_module_imports_alone": (SUBPROCESS,),
    "test_public_api.py::test_the_command_line_help_loads_no_simulator": (SUBPROCESS,),
    # hypothesis properties with hundreds of examples each
    "test_avoidance.py::test_the_robot_never_crosses_or_overlaps_a_wall": (FUZZ,),
    "test_world.py::test_ray_distance_matches_the_line_form": (FUZZ,),
    "test_world.py::test_sector_distance_matches_the_candidate_enumeration": (FUZZ,),
    "test_world.py::test_free_distance_matches_the_convex_search": (FUZZ,),
    "test_world.py::test_walls_crossed_matches_the_orientation_test": (FUZZ,),
    # over 1 s each with a warm compile cache (measured on the 2 shared cores, loaded)
    "test_adaptive.py::test_adaptive_follows_its_table_in_a_simulation": (SLOW,),
    "test_adaptive.py::test_hysteresis_prevents_thrashing": (SLOW,),
    "test_adaptive.py::test_sigma_estimate_is_unbiased_within_ten_percent": (SLOW,),
    "test_analysis_cli.py::test_convergence_json": (SLOW,),
    "test_analysis_cli.py::test_exhaustive_json": (SLOW,),
    "test_analysis_cli.py::test_exhaustive_reports_walks_that_never_halt": (SLOW,),
    "test_analysis_cli.py::test_geometric_json": (SLOW,),
    "test_analysis_cli.py::test_human_table": (SLOW,),
    "test_analysis_cli.py::test_numerical_json": (SLOW,),
    "test_analysis_convergence.py::test_thresholds_separate_the_inequalities_on_random_points": (
        SLOW,
    ),
    "test_analysis_exhaustive.py::test_detection_against_plain_walk": (SLOW,),
    "test_analysis_exhaustive.py::test_full_default_run_reproduces_paper": (SLOW,),
    "test_analysis_exhaustive.py::test_whole_range_favours_90_over_135": (SLOW,),
    "test_analysis_numerical.py::test_paper_numbers_phi_139": (SLOW,),
    "test_analysis_numerical.py::test_reduced_run_matches_brute_force_means_and_invalid_cells": (
        SLOW,
    ),
    "test_analysis_numerical.py::test_whole_range": (SLOW,),
    "test_docs_run.py::test_the_docs_python_examples_run[README.md#1]": (SLOW,),
    "test_docs_run.py::test_the_numbered_examples_run": (SLOW,),
    "test_experiments_sweep.py::test_split_does_not_change_results": (SLOW,),
    "test_iot_global_parts.py::"
    "test_dns_sd_on_loopback_finds_its_own_realm_only_and_hears_the_goodbye": (SLOW,),
    "test_iot_node.py::test_every_endpoint_wants_a_token_and_says_nothing": (SLOW,),
    "test_iot_discovery_trust.py::"
    "test_fake_nodes_announced_in_the_realm_are_refused_and_never_get_a_token": (SLOW,),
    "test_iot_revocation.py::test_an_expired_token_ends_its_streams_and_is_refused": (SLOW,),
    # each compiles a function of its own from an empty cache
    "test_compilation.py::test_on_a_terminal_the_line_is_redrawn_and_cleared": (SLOW,),
    "test_compilation.py::"
    "test_each_compilation_is_shown_once_with_its_time_and_nothing_when_cached": (SLOW,),
    "test_iot_node.py::test_ingest_is_served_while_packets_stream_in": (SLOW,),
    "test_iot_relay.py::test_relay_chain_survives_a_cut_link": (SLOW,),
    "test_particle.py::test_systematic_resampling_matches_a_plain_reference": (SLOW,),
    "test_policies.py::test_trilateration_follows_closely_without_fading": (SLOW,),
    "test_testbed.py::test_json_fields_and_files": (SLOW,),
    "test_public_api.py::"
    "test_the_simulator_and_the_experiments_import_neither_the_runtime_nor_the_iot_layer": (
        SUBPROCESS,
    ),
}


def pytest_configure(config: pytest.Config) -> None:
    # A test run started in the background by a non-interactive shell (`make test &`, a job
    # runner's script) has SIGINT ignored, and an ignored signal stays ignored in every process
    # it starts: Python then installs no Ctrl-C handler in the commands the tests interrupt,
    # and those tests would wait out their timeouts. A handled signal is reset to the default
    # in a started process, so the run (and each pytest-xdist worker) takes Python's own
    # handler back.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


@pytest.fixture(autouse=True)
def _sigint_left_as_found(request: pytest.FixtureRequest):
    """Each test finds SIGINT as the run set it: handled, and not blocked. The commands that
    tests interrupt inherit both (an ignored or a blocked signal stays so in a started
    process), so a test, or a library it drives, that leaves SIGINT ignored or blocked would
    make every later Ctrl-C test in the same process wait out its timeout. It is put back,
    and the test that changed it is named in a warning."""
    handler = signal.getsignal(signal.SIGINT)
    yield
    changed = []
    if signal.getsignal(signal.SIGINT) is not handler and handler is not None:
        changed.append(f"handler {signal.getsignal(signal.SIGINT)!r}")
        signal.signal(signal.SIGINT, handler)
    if signal.SIGINT in signal.pthread_sigmask(signal.SIG_BLOCK, []):
        changed.append("blocked")
        signal.pthread_sigmask(signal.SIG_UNBLOCK, [signal.SIGINT])
    if changed:
        warnings.warn(
            f"{request.node.nodeid} left SIGINT changed ({', '.join(changed)}): restored",
            stacklevel=1,
        )


def _keys(item: pytest.Item) -> list[str]:
    module = item.path.name
    keys = [module]
    original = getattr(item, "originalname", item.name)
    keys.append(f"{module}::{original}")
    if item.name != original:
        keys.append(f"{module}::{item.name}")
    return keys


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    modules = {}
    for item in items:
        if isinstance(item, pytest.Function):
            modules[item.path.name] = item.module
        for key in _keys(item):
            for name in HEAVY.get(key, ()):
                item.add_marker(getattr(pytest.mark, name))
    # a key naming a function its (collected) module lacks: the test was renamed or removed
    stale = []
    for key in HEAVY:
        module, _, function = key.partition("::")
        function = function.split("[")[0]
        if function and module in modules and not hasattr(modules[module], function):
            stale.append(key)
    if stale:
        raise pytest.UsageError(f"tests/conftest.py HEAVY names no test function: {stale}")
    for item in items:
        item.add_marker(pytest.mark.xdist_group(_group(item)))


NETWORK_GROUP = "loopback-services"  # servers, DNS-SD and Dask clusters: one at a time


def _group(item: pytest.Item) -> str:
    """The pytest-xdist group of a test: its module's, or the loopback services' one."""
    if item.path.name.startswith("test_iot_") or item.get_closest_marker(DASK) is not None:
        return NETWORK_GROUP
    return item.path.name
