"""``ipms-mj fit-trial``: planted zeta, wn, eta and shares recovered from one simulated trial."""

from __future__ import annotations

import json

import numpy as np
import pytest

from ipms_mj import cli
from ipms_mj.cli.fit import format_trial
from ipms_mj.config import Config
from ipms_mj.fit.replicate import TrialFit, to_bounds

PLANTED = {"task.zeta": 0.6, "task.omega_n_rad_s": 6.0, "consensus.eta": 4.0}
SHARES = [0.40, 0.15, 0.12, 0.33]
# 24 s at 50 Hz (1201 samples) keeps one fit to a few seconds; the slow consensus mode
# (time constant ~ eta = 4 s) settles well within the trial. Low noise (q = 0.001,
# R = 0.01): with the paper's noise one trial hardly identifies eta (its SE exceeds its
# value, docs/fit.md), and a linearised SE cannot be checked where the fit is that
# nonlinear; here it can.
MODEL = ["noise.process_var=0.001", "noise.measurement_var=0.01",
         "trial.duration_s=24", "trial.control_rate_hz=50", "analysis.steady_s=[16,24]"]
PLANT = [*MODEL, "task.desired_form=zeta_wn", "task.zeta=0.6", "task.omega_n_rad_s=6",
         "consensus.eta=4", f"shares.fixed={SHARES}"]


@pytest.fixture(scope="module")
def trials_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("planted")
    assert cli.main(["batch", "--trials", "2", "--seed", "4", "--out", str(out),
                     "--set", *PLANT]) == 0
    return out / "trials.zarr"


def run(capsys, *argv) -> tuple[int, str, str]:
    code = cli.main(["fit-trial", *map(str, argv)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_planted_trial_recovered_within_four_se(trials_file, tmp_path, capsys):
    out = tmp_path / "fit.json"
    code, text, err = run(capsys, trials_file, "--trial", 1, "--set", *MODEL, "--json", out,
                          "--png", tmp_path / "fit.png", "--config", tmp_path / "fit.toml",
                          "--repeats", 4)
    assert code == 0, err
    result = json.loads(out.read_text())
    params = result["params"]
    planted = {**PLANTED, **{f"shares.fixed[{i}]": s for i, s in enumerate(SHARES)}}
    for key, value in planted.items():
        fit = params[key]
        # 4 SE. Checked by simulation (docs/notes/2026-12-15-fit-checks.md: 12 trials of
        # this setting x 7 parameters), the SEs are up to 1.32 times too small (z-score RMS
        # per parameter <= 1.32, 1.12 overall); 4 reported SE are then >= 3 true SDs: 0.3 %
        # two-sided.
        assert abs(fit["value"] - value) < 4 * fit["se"], (key, fit, value)
        # The residuals are correlated over seconds: the white-noise SE is far too small.
        assert fit["se_white"] < fit["se"], (key, fit)
    shares = [params[f"shares.fixed[{i}]"]["value"] for i in range(4)]
    assert sum(shares) == pytest.approx(1.0, abs=1e-12)
    t1 = result["table1"]
    assert t1["repeats"] == 4 and t1["per_repeat"] == 5 and len(t1["fingers"]) == 4
    assert "paper 0.43 +- 0.02" in text and (tmp_path / "fit.png").stat().st_size > 10_000
    # The fitted config runs: it is the fit with noise on and the shares fixed.
    assert cli.main(["batch", "--trials", "1", "--out", str(tmp_path / "again"),
                     "--config", str(tmp_path / "fit.toml")]) == 0
    capsys.readouterr()
    assert np.isclose(float(shares[0]), json.loads(
        (tmp_path / "again" / "run.json").read_text())["config"]["shares"]["fixed"][0])


@pytest.mark.parametrize(("argv", "message"), [
    (["--trial", "7"], "--trial: must be one of the trials"),
    (["--trial", "0", "--window", "5", "40"], "--window"),
    (["--trial", "0", "--repeats", "1"], "--repeats: must be an integer >= 2"),
])
def test_bad_arguments_one_line_exit_2(trials_file, capsys, argv, message):
    code, _, err = run(capsys, trials_file, *argv, "--set", *MODEL)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err


def test_constant_trial_one_line_exit_2(tmp_path, capsys):
    path = tmp_path / "flat.npz"
    t = np.arange(1201) / 50.0
    np.savez(path, t=t, force=np.full((1, 1201, 4), 5.0))
    code, _, err = run(capsys, path, "--trial", 0, "--set", *MODEL)
    assert code == 2 and "constant" in err and len(err.strip().splitlines()) == 1, err


def test_a_share_at_a_bound_gets_no_se_and_is_not_identified():
    # A fit pushed shares.fixed[0] to 6.6e-19 (planted 0.152) and called it identified
    # with SE 5.1e-19: the softmax reaches 0 only at a logit of -inf.
    shares = to_bounds(np.array([6.6e-19, 0.3, 0.2, 0.5 - 6.6e-19]))
    assert shares[0] == 0.0 and shares.sum() == pytest.approx(1.0, abs=1e-15)
    assert to_bounds(np.array([1 - 1e-9, 1e-9]))[0] == 1.0  # the other bound
    names = ("task.zeta", "task.omega_n_rad_s", "consensus.eta",
             *(f"shares.fixed[{i}]" for i in range(4)))
    values = np.array([0.6, 6.0, 4.0, *shares])
    fit = TrialFit(names=names, values=values, se=np.full(7, 5.1e-19),
                   se_white=np.full(7, 1e-19), cov=np.eye(7), noise_ratio=1.0,
                   residual_rms_n=0.1, t=np.zeros(2), data=np.zeros((2, 4)),
                   mean=np.zeros((2, 4)), sims=np.zeros((1, 2, 4)), table1={}, config=Config(),
                   nfev=1)
    out = fit.to_dict()
    assert out["params"]["shares.fixed[0]"] == {"value": 0.0, "se": None, "se_white": None,
                                                "identified": False, "at_bound": True}
    assert out["params"]["shares.fixed[1]"]["identified"] is True  # SE far below 0.3
    assert not out["params"]["shares.fixed[1]"]["at_bound"]
    table = format_trial({**out, "trial": 0, "source": "x", "window_s": [0, 1],
                          "table1": {"per_repeat": 5, "repeats": 2, "team": {"mean": 0, "se": 0},
                                     "fingers": []},
                          "published_table1": {"team": {"mean": 0, "se": 0}, "fingers": []}},
                         names[3:])
    assert "shares.fixed[0]                 0        n/a          n/a  NO: at the bound 0 " \
        "(no SE)" in table, table
