"""Which test files start first under ``make test``.

``make test`` hands out whole files to its workers (``--dist loadfile``) in collection order
(``--no-loadscope-reorder``: xdist's own order, by test count, left the slow files with few
tests to the end, one running alone after the rest had finished). The files that take longest
on CI (``make test`` prints the slowest tests) start first, longest first; every other file
follows as collected."""

from __future__ import annotations

# wall time per file in the slowest 60 tests of a loaded run of the whole suite (2026-12-18)
SLOW_FILES_FIRST = (
    "test_planner_flights.py", "test_campaign.py", "test_state_store.py", "test_amgcs_cli.py",
    "test_amgcs_fly.py", "test_campaign_kinds.py", "test_planner.py", "test_amgcs_lossy.py",
    "test_environments.py", "test_planner_view.py", "test_floods.py", "test_bad_files.py",
    "test_golden_trace.py", "test_state_store_kill.py", "test_swarm.py", "test_passive_gcs.py",
    "test_soak.py", "test_hostile_input.py", "test_lossy_links.py", "test_web_viewer.py",
)


def file_rank(name: str) -> int:
    """Sort key of a test file's name: its place in :data:`SLOW_FILES_FIRST`, else after them."""
    try:
        return SLOW_FILES_FIRST.index(name)
    except ValueError:
        return len(SLOW_FILES_FIRST)
