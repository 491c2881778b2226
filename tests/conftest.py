"""Test tiers: the quick default suite (``make test``) and the ``slow`` tier (``make test-slow``).

The ``slow`` marker is set here, in one list, on the tests that take longest with a warm numba cache
(measured with ``pytest --durations``, README "Tests"): long regression studies, the reference/fast
equivalence sweep over the paper's scenarios, and the tests that start pools of worker processes or
Dask clusters. They are kept, and CI runs them (``.ci/run``); the default suite leaves them out with
``-m "not slow"``. A plain ``pytest`` runs both tiers.

A listed test that no longer exists in a collected file is an error, so that a renamed test cannot
silently move back into the quick tier.
"""

from __future__ import annotations

import pytest

SLOW: tuple[str, ...] = (
    # pools of spawned workers and Dask clusters (each starts several interpreters)
    "tests/test_sweep.py::test_dead_worker_costs_only_its_rollout",
    "tests/test_sweep.py::test_dask_lost_worker_is_resubmitted",
    "tests/test_sweep.py::test_dask_cluster_gives_the_same_bytes",
    "tests/test_sweep.py::test_dask_scheduler_reruns_are_counted",
    "tests/test_sweep.py::test_two_workers_give_the_same_bytes",
    "tests/test_batch.py::test_two_workers_give_the_same_bytes_as_one",
    "tests/test_batch.py::test_batches_in_shared_workers_use_one_pool_and_give_the_same_bytes",
    "tests/test_batch.py::test_a_parallel_fast_batch_prepares_the_kernels_once_before_its_workers",
    "tests/test_output_paths.py::test_sweep_replaces_only_its_own_table",
    "tests/test_study_commands.py::test_sweep_prints_a_row_per_cell_and_draws_each_key",
    # long studies: the paper's scenarios flown in full and the soaring variant's regression
    "tests/regression/test_regression.py::test_paper_scenario_regression",
    "tests/study/test_soaring_regression.py::test_the_variant_circles_and_climbs_in_the_young_thermal",
    "tests/fast/test_cue_learner.py::test_the_trained_cue_learner_circles_and_climbs_in_the_young_thermal",
    "tests/fast/test_thermalling_baselines.py::test_ekf_thermal_climbs_in_the_young_thermal_and_the_oracle_soars_the_long_flight",
    # the equivalence sweep: reference against fast engine over every paper scenario
    "tests/fast/test_equivalence.py::test_the_first_10_s_of_every_paper_scenario",
    # a polar flown three times over
    "tests/test_output_paths.py::test_polar_refuses_to_overwrite_its_own_files_but_numbers_the_default",
)
"""Node ids without parameters: every parametrised case of a listed test is slow."""


def pytest_configure(config: pytest.Config) -> None:
    config.addinivalue_line(
        "markers", "slow: long studies, equivalence sweeps and multi-process tests (make test-slow)"
    )


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    modules = {}
    for item in items:
        node = item.nodeid.split("[", 1)[0]
        modules.setdefault(node.split("::", 1)[0], getattr(item, "module", None))
        if node in SLOW:
            item.add_marker(pytest.mark.slow)
    stale = []
    for node in SLOW:
        path, _, name = node.partition("::")
        module = modules.get(path)
        if module is not None and not callable(getattr(module, name, None)):
            stale.append(node)
    if stale:
        raise pytest.UsageError(f"tests/conftest.py SLOW lists tests that do not exist: {', '.join(stale)}")
