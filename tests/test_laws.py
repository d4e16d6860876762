"""Laws on the protocol: a toy law defined here alone, `independent` (the null model), bad kinds."""

from __future__ import annotations

import dataclasses

import numba
import numpy as np
import pytest
from conftest import make_config

from controllers import laws
from controllers.law import StepLog, TeamController
from controllers.protocol import Built, Law, Signal
from ipms_mj import cli, runner
from ipms_mj.analysis import ucm
from ipms_mj.config import law_params
from ipms_mj.runner import Plant

SHORT = ("trial.duration_s=0.2", "trial.control_rate_hz=200")
KP = 3.0  # the toy law's gain, 1/s^2
TARGET_N = 2.0  # the toy law's per-finger target, N


@dataclasses.dataclass(frozen=True)
class ToySettings:
    """None."""


@numba.njit
def toy_step(k, measured, beam, const, state, u, out):  # noqa: ARG001, PLR0913, PLR0917
    """u_i = kp (target - m_i); records the error and counts the steps in its state."""
    for i in range(measured.shape[0]):
        out[i] = const[1] - measured[i]
        u[i] = const[0] * out[i]
    state[0] += 1.0


def python_step(k, measured, beam, const, state, u, out):  # noqa: ARG001, PLR0913, PLR0917
    """`toy_step` in plain Python (a prototype, run through object mode)."""
    out[:] = const[1] - measured
    u[:] = const[0] * out
    state[0] += 1.0


def _build(params, settings, offer):  # noqa: ARG001
    signals = (Signal("error", "N", "target minus measured force, N"),)
    return Built(np.array([KP, TARGET_N]), 1, lambda shares: np.zeros((len(shares), 1)), signals)


TOY = Law("toy", ToySettings, (Signal("error", "N", "target minus measured force, N"),),
          _build, toy_step, "a proportional law on the measured force (test only)")
PROTOTYPE = dataclasses.replace(TOY, name="toy-python", step=python_step)


@pytest.mark.parametrize("law", [TOY, PROTOTYPE], ids=["compiled", "python"])
@pytest.mark.parametrize("plant", [Plant.IDEAL, Plant.APPARATUS])
def test_a_law_defined_in_a_test_file_runs_on_both_plants(law, plant):
    laws.register(law)
    try:
        cfg = make_config(*SHORT, f"law.kind={law.name}")
        trials = runner.run(cfg, ntrial=2, seed=1, plant=plant, chunk_size=1, threads=1)
    finally:
        del laws.LAWS[law.name]
    assert not trials.failed.any(), trials.failures
    error, measured = trials.extra["error"], trials.signals["measured"]
    np.testing.assert_array_equal(error, TARGET_N - measured)
    np.testing.assert_array_equal(trials.signals["u"], KP * error)
    assert np.isnan(trials.signals["estimate"]).all()  # a common signal this law lacks
    force = trials.signals["force"]
    assert force[:, -1].mean() > 0.1  # the commands pushed the fingers towards the target


def test_a_law_defined_in_a_test_file_runs_through_batch_into_a_store(tmp_path, capsys):
    xarray = pytest.importorskip("xarray")
    laws.register(TOY)
    try:  # was: a KeyError in the store's CF attributes for the law's own signal
        assert cli.main(["batch", "--trials", "2", "--out", str(tmp_path / "b"), "--set",
                         *SHORT, "law.kind=toy", "analysis.steady_s=[0.1,0.2]",
                         "analysis.transient_s=[0.05,0.1]"]) == 0
    finally:
        del laws.LAWS[TOY.name]
    capsys.readouterr()
    ds = xarray.open_zarr(tmp_path / "b" / "trials.zarr")
    assert ds["error"].attrs["long_name"] == "target minus measured force, N"
    assert ds["error"].dims == ("trial", "time", "finger")


NTRIAL = 2000
"""Trials of the null-model test: dV's sampling SD is sqrt(8 / (3 (M - 1))) = 0.037 (below)."""


def test_independent_fingers_with_equal_shares_show_no_synergy():
    """dV and the persons' force correlation vanish within 4 sampling SDs.

    The fingers' forces at the last sample are independent with equal
    variance s^2 (own noise, own filter, own LQR, equal shares), so the sample
    V_ORT / s^2 ~ chi2(M-1)/(M-1) (one direction) and V_UCM / (3 s^2) ~
    chi2(3(M-1))/(3(M-1)), independent; dV = 4 (a - b) / (3a + b) with a =
    V_UCM / 3, b = V_ORT is, to first order, the difference of their relative
    errors: SD sqrt(2/(M-1) + 2/(3(M-1))). The correlation of F_A = y_1 + y_2
    and F_B = y_3 + y_4 has SD 1/sqrt(M) under independence. The paper's law
    on the same trials is far from 0 (the test can fail).
    """
    sd_dv, sd_r = np.sqrt(8.0 / (3.0 * (NTRIAL - 1))), 1.0 / np.sqrt(NTRIAL)
    sub = ucm.subspaces(4)
    results = {}
    for kind in ("independent", "consensus"):
        cfg = make_config("trial.duration_s=0.5", "trial.control_rate_hz=100",
                          "shares.fixed=[0.25,0.25,0.25,0.25]", f"law.kind={kind}")
        force = runner.run(cfg, ntrial=NTRIAL, seed=2).signals["force"][:, -1]
        dv = ucm.ucm_from_covariance(np.cov(force, rowvar=False), sub).dv
        r = np.corrcoef(force[:, :2].sum(axis=1), force[:, 2:].sum(axis=1))[0, 1]
        results[kind] = (dv, r)
    dv, r = results["independent"]
    assert abs(dv) < 4 * sd_dv and abs(r) < 4 * sd_r, results
    assert abs(results["consensus"][0]) > 4 * sd_dv, results


def test_independent_runs_on_the_apparatus():
    cfg = make_config(*SHORT, "law.kind=independent")
    trials = runner.run(cfg, ntrial=2, seed=1, plant=Plant.APPARATUS, threads=1)
    assert not trials.failed.any(), trials.failures
    assert np.isfinite(trials.signals["estimate"]).all()
    assert np.isnan(trials.signals["u_perp"]).all()  # no inter-agent command


def test_a_bad_law_kind_is_one_line_and_exit_2(capsys):
    assert cli.main(["simulate", "--set", "law.kind=nope"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert lines == ["ipms-mj simulate: error: law.kind: must be one of consensus, independent, "
                     "central, got 'nope'"]


def test_the_compiled_consensus_step_equals_the_numpy_oracle():
    """`TeamController` (the readable reference) on the plant's measurements gives its numbers.

    Same arithmetic in the same order (the kernels' trial functions), so equal bits.
    """
    cfg = make_config(*SHORT)
    trials = runner.run(cfg, ntrial=3, seed=4)
    team = TeamController(law_params(cfg), trials.shares)
    nstep = cfg.trial.nstep
    log = StepLog.empty(nstep, 3, cfg.nagent)
    for k in range(nstep):
        team.step(k, np.ascontiguousarray(trials.measured[:, k]), log)
    np.testing.assert_array_equal(log.estimate[:, 0].swapaxes(0, 1), trials.estimate)
    np.testing.assert_array_equal(log.estimate[:, 1].swapaxes(0, 1), trials.extra["estimate_rate"])
    np.testing.assert_array_equal(log.u.swapaxes(0, 1), trials.u)
    np.testing.assert_array_equal(log.u_perp.swapaxes(0, 1), trials.u_perp)
