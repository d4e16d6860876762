"""`predict`: the summary.json numbers of an ideal batch, from the model's exact moments."""

from __future__ import annotations

import numpy as np

from ipms_mj.analysis.pca import pca_from_covariance
from ipms_mj.analysis.ucm import fisher_z, subspaces, synergy_index, ucm_from_covariance
from ipms_mj.config import Config, ConfigError, law_params
from ipms_mj.theory import sampling
from ipms_mj.theory.full_state import full_moments
from ipms_mj.theory.mode_moments import class_moments
from ipms_mj.theory.modes import decompose
from ipms_mj.theory.moments import expected_covariances, team_error, window_moments
from ipms_mj.theory.setup import loop_setup
from ipms_mj.theory.share_moments import share_moments

EXACT = {
    "exact": ["rmse.mean_square", "ucm.*.v_ucm", "ucm.*.v_ort", "ucm.*.v_tot",
              "estimates.c_m", "covariances.*"],
    "plug_in": ["ucm.*.dv", "ucm.*.dvz", "pca.*", "rmse.root_mean_square", "rmse.se"],
    "gamma_law": ["rmse.mean", "rmse.sd_per_trial"],
    "sampling_sd": "delta method on a window grid, leading order in 1/K (docs/theory.md)",
}
"""Which numbers are exact expectations and which approximations (docs/theory.md)."""
EXACT_FULL = {
    "exact": ["rmse.mean_square", "ucm.*.v_ucm", "ucm.*.v_ort", "ucm.*.v_tot",
              "estimates.c_m", "covariances.*"],
    "plug_in": ["ucm.*.dv", "ucm.*.dvz", "pca.*", "rmse.root_mean_square"],
    "path": "full state (theory.full_state): unfiltered forces, no sampling SDs",
}
"""The same for the full-state path."""


def predict(config: Config, *, ntrial: int) -> dict:
    """The expected summary.json numbers of an ideal batch of `ntrial` trials.

    Args:
      config: the configuration (its ``analysis`` section chooses the
        windows, the filter and the team output, as for ``batch``).
      ntrial: K, the number of trials, >= 2 (the pooled estimator's dof and
        every sampling SD depend on it).

    Returns:
      A JSON-ready dict: ``n_trials``, ``rmse``, ``pca``, ``ucm``,
      ``estimates`` as in summary.json (plus ``ucm.trial_means`` and
      ``pca.trial_means``), ``sampling_sd`` (the same tree: the SD of each
      number across batches of K trials), ``covariances`` (the expected
      covariances, N^2) and ``exactness``.

    Raises:
      ConfigError: for ntrial < 2 or windows outside the record.
    """
    if ntrial < 2:
        raise ConfigError(f"--trials: must be an integer >= 2, got {ntrial}")
    if not _modes_apply(config):
        return predict_full(config, ntrial=ntrial)
    settings = config.analysis
    setup = loop_setup(config)
    modes, window = setup.modes, setup.window
    cm = class_moments(setup, measurement_var=config.noise.measurement_var,
                       noise=config.noise.enabled)
    shares = share_moments(config)
    wm = window_moments(cm, modes, shares, window)
    expected = expected_covariances(wm, ntrial)
    basis = modes.basis
    agents = {key: basis @ c @ basis.T for key, c in expected.items()}
    sub = subspaces(modes.nagent)
    features = (None if shares.feature_cov is None
                else sampling.mode_features(shares.feature_cov, basis))
    omegas = _estimator_covariances(wm, cm, modes, features, ntrial)

    out: dict = {"n_trials": ntrial}
    sd: dict = {}
    out["rmse"], sd["rmse"] = _rmse(wm, cm, modes, config, ntrial)
    ucm, ucm_sd, pcs, pcs_sd = {}, {}, {}, {}
    for key in ("across_trials", "pooled", "trial_means"):
        ucm[key], ucm_sd[key] = _ucm(agents[key], omegas[key], sub)
    for key in ("pooled", "trial_means"):
        pcs[key], pcs_sd[key] = _pca(agents[key], omegas[key])
    out["pca"] = {**pcs["pooled"], "trial_means": pcs["trial_means"]}
    sd["pca"] = {**pcs_sd["pooled"], "trial_means": pcs_sd["trial_means"]}
    out["ucm"], sd["ucm"] = ucm, ucm_sd
    c_m = agents["within_trial"]
    out["estimates"] = {"c_m": c_m.tolist()}
    sd["estimates"] = {"c_m": np.sqrt(np.diag(omegas["within_trial"])).reshape(c_m.shape)
                       .tolist()}
    out["sampling_sd"] = sd
    out["covariances"] = {key: c.tolist() for key, c in agents.items()}
    out["exactness"] = EXACT
    out["settings"] = {"steady_s": list(settings.steady_s), "filter_hz": settings.filter_hz,
                       "team_output": settings.team_output.value, "nagent": modes.nagent,
                       "laplacian_eigenvalues": modes.eigenvalues.tolist(),
                       "shares": "fixed" if config.shares.fixed else "sampled"}
    return out


def _modes_apply(config: Config) -> bool:
    """Whether the Laplacian's modes cover `config` (the paper's law, a task they diagonalise)."""
    if config.law.kind != "consensus":
        return False
    try:
        decompose(law_params(config))
    except ConfigError:
        return False
    return True


def predict_full(config: Config, *, ntrial: int) -> dict:
    """`predict` by the full-state path (`theory.full_state`): every linear law, every task.

    The same keys, but ``sampling_sd``'s numbers are None (not derived on
    this path) and the RMSE's gamma-law numbers are missing.

    Raises:
      ConfigError: for a nonlinear law, a filter on, or windows outside the record.
    """
    fm = full_moments(config)
    agents = fm.expected(ntrial)
    n = fm.mean.shape[1]
    sub = subspaces(n)
    ucm = {}
    for key in ("across_trials", "pooled", "trial_means"):
        cov = agents[key]
        res = None if _no_variance(cov) else ucm_from_covariance(cov, sub)
        ucm[key] = {name: None if res is None else _finite(getattr(res, name))
                    for name in ("v_ucm", "v_ort", "v_tot", "dv", "dvz")}
    pcs = {}
    for key in ("pooled", "trial_means"):
        pcs[key], _ = _pca(agents[key], np.zeros((n * n, n * n)))
    team = config.analysis.team_output.value
    scale, target = ((1.0 / n, config.task.target_force_n) if team == "average"
                     else (1.0, n * config.task.target_force_n))
    err = scale * fm.mean.sum(axis=1) - target
    var = scale**2 * fm.sample_cov().sum(axis=(1, 2))
    mean_square = float(np.mean(err**2 + var))
    out = {"n_trials": ntrial,
           "rmse": {"mean_square": mean_square, "root_mean_square": float(np.sqrt(mean_square))},
           "pca": {**pcs["pooled"], "trial_means": pcs["trial_means"]}, "ucm": ucm,
           "estimates": {"c_m": agents["within_trial"].tolist()}}
    out["sampling_sd"] = _nones({k: out[k] for k in ("rmse", "pca", "ucm", "estimates")})
    return {**out,
            "covariances": {key: c.tolist() for key, c in agents.items()},
            "exactness": EXACT_FULL,
            "settings": {"steady_s": list(config.analysis.steady_s), "filter_hz": 0.0,
                         "team_output": team, "nagent": n, "law": config.law.kind,
                         "shares": "fixed" if config.shares.fixed else "sampled"}}


def _nones(tree):
    """`tree` with every number None (its shape kept)."""
    if isinstance(tree, dict):
        return {key: _nones(value) for key, value in tree.items()}
    if isinstance(tree, list):
        return [_nones(value) for value in tree]
    return None


def _estimator_covariances(wm, cm, modes, features, ntrial) -> dict:  # noqa: PLR0917
    """Cov(vec C_hat) (N^2, N^2) in agent coordinates of each estimator, for K trials."""
    grid, width = cm.grid, len(wm.mean)
    ng = len(grid)
    within = width / (width - 1) / ng
    h, mean = wm.response[grid], wm.mean[grid]
    full_mean = wm.mean.mean(axis=0)
    cls = modes.mode_class
    noise = cm.grid_cov
    trials = {
        "across_trials": (sampling.GridTrial(1.0 / ng, False, np.zeros_like(h), h, noise, cls),
                          ntrial - 1),
        "pooled": (sampling.GridTrial(1.0 / ng, False, mean - full_mean, h, noise, cls), ntrial),
        "within_trial": (sampling.GridTrial(within, True, mean, h, noise, cls), ntrial),
        "trial_means": (sampling.GridTrial(1.0, False, np.zeros((1, modes.nagent)),
                                           wm.response.mean(axis=0)[None],
                                           cm.var_mean[:, None, None], cls), ntrial - 1),
    }
    return {key: sampling.to_agents(sampling.trial_covariance(trial, wm.share_cov, features),
                                    modes.basis) / dof
            for key, (trial, dof) in trials.items()}


def _no_variance(cov: np.ndarray) -> bool:
    """Whether an expected covariance is zero (noise-free runs: its statistics are undefined)."""
    return not np.trace(cov) > 0


def _ucm(cov: np.ndarray, omega: np.ndarray, sub) -> tuple[dict, dict]:
    """UCM numbers of an expected covariance and their delta-method SDs.

    V_UCM and V_ORT are linear in C (gradients vec(B B^T)); dV and dVz are
    functions of the two, differentiated numerically.
    """
    names = ("v_ucm", "v_ort", "v_tot", "dv", "dvz")
    if _no_variance(cov):
        return dict.fromkeys(names), dict.fromkeys(names)
    res = ucm_from_covariance(cov, sub)
    values = [res.v_ucm, res.v_ort, res.v_tot, res.dv, res.dvz]
    grads = np.array([(sub.ucm @ sub.ucm.T).ravel(), (sub.ort @ sub.ort.T).ravel()])
    pair_cov = grads @ omega @ grads.T  # Cov(V_UCM, V_ORT)

    def ratios(v: np.ndarray) -> np.ndarray:
        dv = float(synergy_index(np.float64(v[0]), np.float64(v[1]), sub))
        return np.array([v[0], v[1], v[0] + v[1], dv, fisher_z(dv, sub)])

    sds = sampling.delta_sd_vector(ratios, np.array(values[:2]), pair_cov)
    return ({k: _finite(v) for k, v in zip(names, values, strict=True)},
            {k: _finite(v) for k, v in zip(names, sds, strict=True)})


def _pca(cov: np.ndarray, omega: np.ndarray) -> tuple[dict, dict]:
    """PCA of an expected covariance and the delta-method SDs (None where undefined)."""
    n = len(cov)
    if _no_variance(cov):
        empty = {"explained_variance_pct": None, "angle_deg": None, "variances_n2": None}
        return empty, dict(empty)
    res = pca_from_covariance(cov)
    values = np.concatenate([res.explained_variance_pct, res.angle_deg, res.variances])
    sds = sampling.pca_sd(res.variances, res.components, omega)

    def split(v):
        v = [_finite(x) for x in v]
        return {"explained_variance_pct": v[:n], "angle_deg": v[n:2 * n],
                "variances_n2": v[2 * n:]}

    return split(values), split(sds)


def _rmse(wm, cm, modes, config: Config, ntrial: int) -> tuple[dict, dict]:
    """Expected RMSE numbers: the mean square exactly, the RMSE's mean and SE on the grid."""
    n, team = modes.nagent, config.analysis.team_output.value
    err_mean, err_var = team_error(wm, nagent=n, target_force_n=config.task.target_force_n,
                                   team_output=team)
    mean_square = float(np.mean(err_mean**2 + err_var))
    scale2 = 1.0 / n if team == "average" else float(n)
    expected, sd_trial = sampling.root_mean_square_moments(mean_square, err_mean[cm.grid],
                                                           scale2 * cm.grid_cov[0])
    rms = np.sqrt(mean_square)
    se = sd_trial / np.sqrt(ntrial)
    return ({"mean": float(expected), "se": float(se), "mean_square": mean_square,
             "root_mean_square": float(rms), "sd_per_trial": float(sd_trial)},
            {"mean": float(se), "se": float(se / np.sqrt(2.0 * (ntrial - 1)))})


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None
