"""``ipms-mj fit``: planted study parameters recovered within their SEs; bad requests refused."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip("ipms_mj.theory")

from ipms_mj import analysis, cli, runner  # noqa: E402
from ipms_mj import config as config_mod  # noqa: E402
from ipms_mj.fit import params as params_mod  # noqa: E402
from ipms_mj.fit import study  # noqa: E402

# The study's 182 trials of 23 s, with its windows (steady 16-23 s, step 0-2 s), at 25 Hz
# instead of 1 kHz: the model is the same loop at a coarser control rate (data and model
# alike), and a fit costs ~5 s instead of ~30 s. No filter: 15 Hz is above 25 Hz's Nyquist.
RATE = {"trial": {"duration_s": 23.0, "control_rate_hz": 25.0}}
KEYS = params_mod.DEFAULT
# Away from the paper's (zeta 0.72, wn 9.06, eta 7.41, q 0.095, R 2.24), in both directions.
PLANTED = [
    {"task.zeta": 0.9, "task.omega_n_rad_s": 7.0, "consensus.eta": 5.0,
     "noise.process_var": 0.2, "noise.measurement_var": 1.0},
    {"task.zeta": 0.55, "task.omega_n_rad_s": 11.0, "consensus.eta": 9.0,
     "noise.process_var": 0.05, "noise.measurement_var": 3.0},
    {"task.zeta": 1.1, "task.omega_n_rad_s": 5.0, "consensus.eta": 3.0,
     "noise.process_var": 0.4, "noise.measurement_var": 0.6},
]


def planted_config(values: dict) -> config_mod.Config:
    over = {"task": {"desired_form": "zeta_wn"}}
    for key, value in values.items():
        section, field = key.split(".")
        over.setdefault(section, {})[field] = value
    return config_mod.from_dict(over, config_mod.from_dict(RATE))


def fit_planted(values: dict, seed: int) -> dict:
    trials = runner.run(planted_config(values), ntrial=182, seed=seed)
    problem, start = study.setup(trials.t, trials.force, config_mod.from_dict(RATE),
                                 params_mod.parse(None, 4), target_force_n=5.0,
                                 step_s=(0.0, 2.0), steady_s=(16.0, 23.0), filter_hz=0.0)
    return study.fit_study(problem, start).to_dict()


@pytest.fixture(scope="module")
def fits() -> dict:
    """Fits of the planted sets by (set, seed), cached across the tests."""
    return {}


def cached(fits: dict, index: int, seed: int) -> dict:
    if (index, seed) not in fits:
        fits[index, seed] = fit_planted(PLANTED[index], seed)
    return fits[index, seed]


def z_scores(result: dict, values: dict) -> np.ndarray:
    return np.array([(result["params"][k]["value"] - v) / result["params"][k]["se"]
                     for k, v in values.items()])


@pytest.mark.parametrize("index", [0, pytest.param(1, marks=pytest.mark.slow),
                                   pytest.param(2, marks=pytest.mark.slow)])
def test_planted_parameters_within_three_se(fits, index):
    result = cached(fits, index, seed=1)
    z = z_scores(result, PLANTED[index])
    # 3 SE: 0.27 % two-sided per parameter if the SEs are right (seeded, so fixed).
    assert np.all(np.abs(z) < 3), dict(zip(KEYS, z.round(2), strict=True))
    # None beyond "weak" (the third set's R has relative SE 0.22, above identified's 0.2).
    assert all(p["grade"] != "not identified" for p in result["params"].values()), \
        result["params"]
    assert result["n_trials"] == 182 and len(result["statistics"]) == result["n_statistics"]


@pytest.mark.slow
def test_coverage_of_the_95_percent_interval(fits):
    z = np.concatenate([z_scores(cached(fits, 0, seed), PLANTED[0]) for seed in range(1, 7)])
    misses = int(np.sum(np.abs(z) >= 1.96))
    # 6 studies x 5 parameters = 30 intervals (each fit ~6 s: fewer than the 60 of
    # docs/fit.md, where 57 held). With 95 % coverage, 6 or more misses has probability
    # 0.3 %; SEs 1.5 times too small (coverage 81 %) give 6 or more with probability 65 %.
    assert misses <= 5, z.round(2)


@pytest.fixture(scope="module")
def small_study(tmp_path_factory):
    out = tmp_path_factory.mktemp("small")
    assert cli.main(["batch", "--trials", "4", "--out", str(out), "--set",
                     "trial.duration_s=23", "trial.control_rate_hz=25",
                     "analysis.filter_hz=0"]) == 0
    return out / "trials.zarr"


def run(capsys, *argv) -> tuple[int, str, str]:
    code = cli.main(["fit", *map(str, argv)])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


@pytest.mark.parametrize(("argv", "message"), [
    ([], "5 parameters need at least 6 trials"),
    (["--params", "task.zeta", "--window-steady", "16", "40"], "--window-steady"),
    (["--params", "task.zeta", "--window-step", "30", "31"], "--window-step"),
    (["--params", "task.zeta,task.zeta"], "--params: must name distinct keys"),
    (["--params", "task.q_task"], "--params: 'task.q_task' is not a fittable key"),
    (["--params", "shares.covariance", "--set", "shares.fixed=[0.25,0.25,0.25,0.25]"],
     "shares.covariance is not identifiable"),
    (["--params", "noise.process_var", "--set", "noise.enabled=false"],
     "noise variances are not identifiable"),
])
def test_bad_requests_one_line_exit_2(small_study, capsys, argv, message):
    code, _, err = run(capsys, small_study, "--no-filter", *argv)
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err


def test_constant_signal_one_line_exit_2(tmp_path, capsys):
    path = tmp_path / "flat.npz"
    np.savez(path, t=np.arange(576) / 25.0, force=np.full((8, 576, 4), 5.0))
    code, _, err = run(capsys, path, "--no-filter", "--params", "task.zeta")
    assert code == 2 and "does not vary across trials" in err, err
    assert len(err.strip().splitlines()) == 1, err


def test_cli_writes_json_and_a_config_batch_runs(tmp_path, capsys):
    data = tmp_path / "study"
    values = PLANTED[0]
    sets = [f"{k}={v}" for k, v in values.items()]
    assert cli.main(["batch", "--trials", "40", "--seed", "5", "--out", str(data), "--set",
                     "trial.duration_s=23", "trial.control_rate_hz=25",
                     "analysis.filter_hz=0", "task.desired_form=zeta_wn", *sets]) == 0
    code, text, err = run(capsys, data / "trials.zarr", "--no-filter", "--params",
                          "task.zeta,task.omega_n_rad_s", "--json", tmp_path / "fit.json",
                          "--config", tmp_path / "fit.toml")
    assert code == 0, err
    result = json.loads((tmp_path / "fit.json").read_text())
    assert set(result) >= {"params", "statistics", "n_trials"} and result["n_trials"] == 40
    for key in ("task.zeta", "task.omega_n_rad_s"):
        assert set(result["params"][key]) >= {"value", "se", "identified"}
        # 3 SE, as above (40 trials: the SEs are larger, the check the same).
        assert abs(result["params"][key]["value"] - values[key]) < 3 * \
            result["params"][key]["se"], result["params"][key]
    assert "mean_step[" in text
    assert cli.main(["batch", "--trials", "2", "--out", str(tmp_path / "again"), "--config",
                     str(tmp_path / "fit.toml")]) == 0


def test_progress_on_the_bar_and_the_parameter_table_last(small_study, capsys):
    code, text, err = run(capsys, small_study, "--no-filter", "--params", "task.zeta")
    assert code == 0, err
    # Off a terminal the bar is silent: one line on stderr, no per-evaluation lines.
    assert "model evaluation" not in err and len(err.strip().splitlines()) == 1, err
    lines = text.strip().splitlines()
    assert lines[-2].split()[-1] == "grade" and lines[-1].startswith("task.zeta "), lines[-3:]
    assert " p = " in lines[-3], lines[-3]


def test_bootstrap_of_one_refused_one_line_exit_2(small_study, capsys, tmp_path):
    code, _, err = run(capsys, small_study, "--no-filter", "--params", "task.zeta",
                       "--bootstrap", "1", "--json", tmp_path / "fit.json")
    assert code == 2 and "--bootstrap: must be 0 (none) or an integer >= 2" in err, err
    assert len(err.strip().splitlines()) == 1 and not (tmp_path / "fit.json").exists(), err


def test_a_failed_bootstrap_refit_is_counted_and_the_json_strict(small_study, capsys, tmp_path,
                                                                  monkeypatch):
    solve, calls = study.Problem.solve, []

    def failing_second_refit(self, start, progress=None, **kw):
        calls.append(len(calls))
        if len(calls) == 4:  # the two stages of the fit, then the refits: fail the second
            raise analysis.AnalysisError("planted failure")
        return solve(self, start, progress, **kw)

    monkeypatch.setattr(study.Problem, "solve", failing_second_refit)
    path = tmp_path / "fit.json"
    code, text, err = run(capsys, small_study, "--no-filter", "--params", "task.zeta",
                          "--bootstrap", "3", "--json", path)
    assert code == 0, err
    result = json.loads(path.read_text(), parse_constant=pytest.fail)
    assert result["bootstrap"] == {"requested": 3, "refits": 2, "failed": 1,
                                   "failures": ["study 1: planted failure"]}
    assert result["n_bootstrap"] == 2 and result["params"]["task.zeta"]["se_bootstrap"] > 0
    assert "2 of 3 refits used, 1 failed" in text


# C_m with 3 agents (3 free numbers: the params module's docstring), 80 trials of 8 s at
# 25 Hz, the noise low so that the shares dominate the covariances (a fit of ~10 s).
CM_BASE = "[[0.010,0.002,-0.003],[0.002,0.012,-0.004],[-0.003,-0.004,0.015]]"
# CM_BASE with its share-difference block A moved (log-Cholesky coordinates + (0.35, 0.1,
# -0.25)) and its sum part kept: the family the fit varies, to 4 decimals. A = P C_m P
# doubles from the base's (0.0141 against 0.0070 for the first share).
CM_PLANTED = [[0.0163, -0.0092, 0.0007], [-0.0092, 0.0199, 0.0], [0.0007, 0.0, 0.0078]]
THREE = ["agents.names=['a','b','c']", "noise.process_var=0.01", "noise.measurement_var=0.1"]


def test_covariance_fit_recovers_a_planted_c_m(tmp_path, capsys):
    data = tmp_path / "cm"
    assert cli.main(["batch", "--trials", "80", "--seed", "3", "--out", str(data), "--set",
                     "trial.duration_s=8", "trial.control_rate_hz=25", "analysis.filter_hz=0",
                     "analysis.steady_s=[2,8]", "analysis.transient_s=[0.5,2]",
                     f"shares.covariance={json.dumps(CM_PLANTED)}", *THREE]) == 0
    path = tmp_path / "fit.json"
    code, text, err = run(capsys, data / "trials.zarr", "--no-filter", "--window-steady", 2, 8,
                          "--params", "shares.covariance", "--json", path, "--set",
                          f"shares.covariance={CM_BASE}", *THREE)
    assert code == 0, err
    fit = json.loads(path.read_text())["params"]["shares.covariance"]
    z = (np.array(fit["value"]) - CM_PLANTED) / np.array(fit["se"])
    # 3 SE, as above; and the SEs small enough to tell the planted A from the base's.
    assert np.all(np.abs(z) < 3), z.round(2)
    assert fit["grade"] != "not identified" and fit["relative_se"] < 0.5, fit
