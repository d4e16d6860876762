"""Shared helpers for the tests."""

from __future__ import annotations

import pytest
from hypothesis import settings

from ipms_mj import config as config_mod

# Property tests draw the same examples on every run (no flaky tests, no
# example database carried between runs).
settings.register_profile("deterministic", derandomize=True, database=None, print_blob=True)
settings.load_profile("deterministic")


def make_config(*assignments: str, preset: config_mod.Config | None = None) -> config_mod.Config:
    """A Config from ``section.key=value`` strings on the defaults (or `preset`)."""
    return config_mod.from_dict(config_mod.parse_set(list(assignments)), preset)


@pytest.fixture
def short_config() -> config_mod.Config:
    """2 s at 500 Hz with noise: quick runs for properties that hold at every step."""
    return make_config("trial.duration_s=2", "trial.control_rate_hz=500")


LAB_FINGERS = ("A_index_N", "A_middle_N", "B_index_N", "B_middle_N")
"""The finger columns of the lab file of issue 20 (`write_lab_csv`)."""


def write_lab_csv(path, t, force, *, labels=None, time="time_s", trial="trial"):
    """A lab's CSV as issue 20 found it: ``;``-separated, one row per sample.

    Columns: ``subject_pair`` (text), `trial` (`labels`, default 1, 2, ...),
    `time` (`t`, s), the four fingers `LAB_FINGERS` (`force`, (ntrial, nstep, 4),
    N) and ``display_N``, their sum. Numbers as repr: they read back exactly.
    """
    labels = range(1, len(force) + 1) if labels is None else labels
    lines = [";".join(["subject_pair", trial, time, *LAB_FINGERS, "display_N"])]
    for label, trial_force in zip(labels, force, strict=True):
        lines += [";".join(["P01", str(label), repr(tj), *map(repr, row), repr(sum(row))])
                  for tj, row in zip(t.tolist(), trial_force.tolist(), strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path
