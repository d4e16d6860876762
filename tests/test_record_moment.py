"""Recordings show the moment about the fulcrum against its target (0) and the beam's tilt."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_array_equal
from test_cli_record import SHORT, entity_paths, scalar_series

from ipms_mj import cli
from ipms_mj import trials as trials_mod
from ipms_mj.record import TrialPaths


def test_a_moving_apparatus_run_records_its_moment_its_target_and_the_tilt(tmp_path):
    out = tmp_path / "app"
    assert cli.main(["simulate", "--plant", "apparatus", "--out", str(out), *SHORT,
                     "apparatus.condition='moving'"]) == 0
    trials = trials_mod.load(out / "trials.npz")
    paths = TrialPaths.of("", 0, trials.agent_names)
    rrd = out / cli.RECORDING_NAME
    assert set(paths.series(beam_angle=True, moment=True)) <= entity_paths(rrd)
    assert_array_equal(scalar_series(rrd, paths.moment("moment")), trials.moment[0])
    assert_array_equal(scalar_series(rrd, paths.moment("target")), np.zeros(2))
    assert_array_equal(scalar_series(rrd, paths.beam_angle), trials.beam_angle[0])
    assert np.abs(trials.beam_angle[0]).max() > 0  # the beam is free: it tilts


def test_with_beam_feedback_the_recorded_target_is_the_feedbacks(tmp_path):
    out = tmp_path / "fb"
    assert cli.main(["simulate", "--plant", "apparatus", "--out", str(out), *SHORT,
                     "apparatus.condition='moving'", "task.jacobian='force_moment'"]) == 0
    trials = trials_mod.load(out / "trials.npz")
    paths = TrialPaths.of("", 0, trials.agent_names)
    got = scalar_series(out / cli.RECORDING_NAME, paths.moment("target"))
    assert_array_equal(got, trials.moment_target[0])
    assert np.ptp(got) > 0  # the PD on the measured beam moves it
