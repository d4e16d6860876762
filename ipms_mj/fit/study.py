"""Study-level parameters from a batch of trials by matching the model's exact moments.

Weighted least squares on the statistic vector (`statistics`): residuals
(model - data) / sd, sd the data's sampling SDs, solved by
`scipy.optimize.least_squares` (Levenberg-Marquardt, forward-difference
Jacobian) in the parameters' free coordinates (`params`). The statistics are
correlated (neighbouring samples of the step response, covariances sharing a
finger), so the parameters' covariance is the sandwich

    Cov = (J^T J)^-1 J^T R J (J^T J)^-1,     R = the statistics' correlation matrix,

J the weighted Jacobian; with R = I it would be the textbook (J^T J)^-1.
docs/fit.md says how to read it and when a parameter counts as identified.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
from scipy import optimize

from ipms_mj import analysis
from ipms_mj import config as config_mod
from ipms_mj.fit import identify
from ipms_mj.fit import params as params_mod
from ipms_mj.fit.moments import model_config, model_vector
from ipms_mj.fit.setup import data_config
from ipms_mj.fit.statistics import DataStatistics, Layout, data_statistics

DIFF_STEP = 1e-4
"""Forward-difference step of the Jacobian in the free (log) coordinates: a 0.01 %
change, far above predict's rounding and small against every curvature."""
MAX_NFEV_PER_PARAM = 30
"""Evaluation budget of the solver per parameter."""
FIRST_TOLERANCE = 1e-3
"""`TOLERANCE` of the first stage when a second follows: its solution only places
the simulated study that sets the weights."""
SIM_SEED_OFFSET = 1_000_000
"""Seed of the reweighting study: `fit_study`'s seed plus this (apart from the bootstrap's)."""
TOLERANCE = 1e-5
"""Relative change of the cost and of the free coordinates that ends the solve: a
1e-5 relative change of a parameter is far inside any SE."""


@dataclasses.dataclass(frozen=True)
class Problem:
    """What a study fit matches: the model, its parameters, and the data's statistics.

    Attributes:
      config: the model on the data's time base, at the starting point.
      params: the fitted parameters.
      layout: where the statistics sit.
      data: the data's statistics.
    """

    config: config_mod.Config
    params: list[params_mod.Param]
    layout: Layout
    data: DataStatistics

    def residuals(self, free: np.ndarray) -> np.ndarray:
        """(nstat,) weighted residuals (model - data) / sd at `free`."""
        cfg = params_mod.apply(self.config, self.params, free)
        return (model_vector(cfg, self.layout, self.data.n_trials) - self.data.values) \
            / self.data.sd

    def solve(self, start: np.ndarray, progress: Callable[[int, float], None] | None = None,
              *, tolerance: float = TOLERANCE) -> optimize.OptimizeResult:
        """Least squares from `start`; `progress(evaluations, cost)` after each evaluation.

        `tolerance`: the relative change of cost and coordinates that ends it.

        Raises:
          AnalysisError: if a parameter moves no statistic at `start` (its
            Jacobian column is zero), before the solver's first step.
        """
        ev = Evaluator(self, progress)
        identify.check_columns(self.params, ev.jacobian(start))
        res = optimize.least_squares(ev.residuals, start, jac=ev.jacobian, method="lm",
                                     ftol=tolerance, xtol=tolerance,
                                     max_nfev=MAX_NFEV_PER_PARAM * len(start))
        res.evaluations = ev.count
        return res


class Evaluator:
    """Residuals and forward-difference Jacobian of a problem, each point evaluated once."""

    def __init__(self, problem: Problem, progress: Callable[[int, float], None] | None):
        """Count evaluations and report them to `progress(count, cost)`."""
        self.problem, self.progress = problem, progress
        self.count = 0
        self._cache: dict[bytes, np.ndarray] = {}

    def residuals(self, free: np.ndarray) -> np.ndarray:
        """(nstat,) weighted residuals at `free`."""
        key = np.asarray(free, dtype=float).tobytes()
        if key not in self._cache:
            r = self.problem.residuals(np.asarray(free, dtype=float))
            self.count += 1
            if len(self._cache) > 4 * len(free) + 8:  # the last Jacobian's points suffice
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = r
            if self.progress is not None:
                self.progress(self.count, 0.5 * float(r @ r))
        return self._cache[key]

    def jacobian(self, free: np.ndarray) -> np.ndarray:
        """(nstat, P) d(residuals)/d(free), forward differences of step `DIFF_STEP`."""
        base = self.residuals(free)
        return np.column_stack([(self.residuals(free + DIFF_STEP * e) - base) / DIFF_STEP
                                for e in np.eye(len(free))])


@dataclasses.dataclass(frozen=True)
class StudyFit:
    """A fitted study.

    Attributes:
      problem: what was matched.
      free: (P,) fitted free coordinates.
      cov_free: (P, P) their sandwich covariance.
      fitted: (nstat,) the model's statistics at the fit.
      identified: {key: (bool, reason)} per parameter.
      nfev: model evaluations.
      bootstrap: (B, P) free coordinates refitted on simulated studies, or None.
    """

    problem: Problem
    free: np.ndarray
    cov_free: np.ndarray
    fitted: np.ndarray
    identified: dict[str, tuple[bool, str]]
    nfev: int
    bootstrap: np.ndarray | None = None

    def config(self) -> config_mod.Config:
        """The fitted model, with the statistics' windows and filter (``batch --config``)."""
        prob = self.problem
        return model_config(params_mod.apply(prob.config, prob.params, self.free), prob.layout)

    def to_dict(self) -> dict:
        """``{"params": {key: {"value", "se", "identified", ...}}, "statistics", "n_trials"}``."""
        prob = self.problem
        out: dict = {}
        parts = params_mod.split(prob.params, self.free)
        bounds = np.cumsum([0] + [p.size for p in prob.params])
        boot_cov = None if self.bootstrap is None else np.atleast_2d(
            np.cov(self.bootstrap, rowvar=False))
        for i, (param, part) in enumerate(zip(prob.params, parts, strict=True)):
            sl = slice(bounds[i], bounds[i + 1])
            jac = param.reported_jacobian(part)
            se = np.sqrt(np.diag(jac @ self.cov_free[sl, sl] @ jac.T))
            ok, reason = self.identified[param.key]
            entry = {"value": _shaped(param, param.reported(part)), "se": _shaped(param, se),
                     "identified": ok, "why": reason}
            if boot_cov is not None:
                entry["se_bootstrap"] = _shaped(
                    param, np.sqrt(np.diag(jac @ boot_cov[sl, sl] @ jac.T)))
            out[param.key] = entry
        names = prob.layout.names()
        stats = {name: {"data": float(d), "fit": float(f), "sd": float(s)}
                 for name, d, f, s in zip(names, prob.data.values, self.fitted, prob.data.sd,
                                          strict=True)}
        chi2 = float(np.sum(((self.fitted - prob.data.values) / prob.data.sd) ** 2))
        return {"params": out, "statistics": stats, "n_trials": prob.data.n_trials,
                "correlation": identify.correlation(self.cov_free).tolist(),
                "chi2": chi2, "n_statistics": len(names), "nfev": self.nfev,
                "n_bootstrap": 0 if self.bootstrap is None else len(self.bootstrap)}


def _shaped(param: params_mod.Param, values: np.ndarray) -> float | list:
    """A scalar's number, or the covariance's upper triangle as the full (N, N) list."""
    if param.size == 1:
        return float(values[0])
    n = param.nagent
    full = np.zeros((n, n))
    full[np.triu_indices(n)] = values
    return (full + np.triu(full, 1).T).tolist()


def setup(t: np.ndarray, force: np.ndarray, base: config_mod.Config,
          params: list[params_mod.Param], *, target_force_n: float | None,
          step_s: tuple[float, float], steady_s: tuple[float, float], filter_hz: float,
          agent_names: tuple[str, ...] | None = None) -> tuple[Problem, np.ndarray]:
    """Check the request against the data and build the problem and its start.

    The start: every parameter at `base`'s value, except zeta and wn from a step
    fit of the data's mean team average (and desired_form = zeta_wn).

    Raises:
      AnalysisError: naming the flag, for too few trials for the parameters, a
        window outside the data, a constant signal, or a parameter the
        configuration makes irrelevant (noise off, fixed shares).
    """
    keys = {p.key for p in params}
    if not base.noise.enabled and keys & {"noise.process_var", "noise.measurement_var"}:
        raise analysis.AnalysisError("--params: the noise variances are not identifiable with "
                                     "noise.enabled = false")
    if base.shares.fixed and params_mod.COVARIANCE in keys:
        raise analysis.AnalysisError("--params: shares.covariance is not identifiable with "
                                     "shares.fixed set (every trial has the same shares)")
    ntrial, nparam = force.shape[0], sum(p.size for p in params)
    if ntrial < nparam + 1:
        raise analysis.AnalysisError(
            f"fit: {nparam} parameters need at least {nparam + 1} trials (the statistics' "
            f"covariance from K trials has rank K - 1), got {ntrial}")
    cfg = data_config(base, t, target_force_n=target_force_n)
    layout = Layout.build(t, step_s=step_s, steady_s=steady_s,
                          agent_names=agent_names or tuple(f"f{i}" for i in
                                                           range(force.shape[2])),
                          filter_hz=filter_hz)
    stats = data_statistics(layout, force)
    if keys & {"task.zeta", "task.omega_n_rad_s"}:
        mean = layout.prepare(force).mean(axis=(0, 2))[None]
        step = analysis.fit_step(t[: layout.step_idx[-1] + 1], mean[:, : layout.step_idx[-1] + 1])
        cfg = config_mod.from_dict({"task": {"desired_form": "zeta_wn",
                                             "zeta": float(step.zeta[0]),
                                             "omega_n_rad_s": float(step.omega_n[0])}}, cfg)
    start = np.concatenate([p.free(cfg) for p in params])
    return Problem(cfg, params, layout, stats), start


def fit_study(problem: Problem, start: np.ndarray, *, reweight: bool = True, seed: int = 0,
              progress: Callable[[int, float], None] | None = None) -> StudyFit:
    """Solve, then the sandwich covariance and the identifiability flags.

    With `reweight` (the default) the fit has two stages: first weighted by the
    data's own sampling covariance, then, from that solution, by the sampling
    covariance of one study of K trials simulated at it (``runner.run``, seed
    `SIM_SEED_OFFSET` + `seed`), which also gives the sandwich's correlation
    matrix. Weights estimated from the data correlate with the statistics they
    weight (a variance estimate that comes out low gets a large weight), which
    biases variance parameters low by up to ~2 SE at K = 182 (docs/fit.md);
    weights from a simulation do not.

    Raises:
      AnalysisError: as `Problem.solve`.
    """
    res = problem.solve(start, progress, tolerance=FIRST_TOLERANCE if reweight else TOLERANCE)
    nfev = res.evaluations
    if reweight:
        from ipms_mj import runner  # noqa: PLC0415

        sim_cfg = model_config(params_mod.apply(problem.config, problem.params, res.x),
                               problem.layout)
        trials = runner.run(sim_cfg, ntrial=problem.data.n_trials, seed=SIM_SEED_OFFSET + seed)
        sim = data_statistics(problem.layout, trials.force)
        problem = dataclasses.replace(problem, data=dataclasses.replace(problem.data,
                                                                        cov=sim.cov))
        res = problem.solve(res.x, progress)
        nfev += res.evaluations
    jac = res.jac
    bread = np.linalg.pinv(jac.T @ jac)
    sd = problem.data.sd
    corr = problem.data.cov / np.outer(sd, sd)
    cov = bread @ (jac.T @ corr @ jac) @ bread
    fitted = res.fun * sd + problem.data.values
    return StudyFit(problem, res.x, cov, fitted, identify.flags(problem.params, jac, cov), nfev)


def bootstrap(fit: StudyFit, count: int, *, seed: int,
              progress: Callable[[int], None] | None = None) -> StudyFit:
    """`fit` with `count` parametric-bootstrap refits: simulate a study at the fit, refit.

    Study b is ``runner.run(fit.config(), ntrial=K, seed=seed + b)`` (ideal
    plant), refitted from the fit with its own statistics' weights.
    """
    from ipms_mj import runner  # noqa: PLC0415

    prob = fit.problem
    sim_cfg = fit.config()
    rows = []
    for b in range(count):
        trials = runner.run(sim_cfg, ntrial=prob.data.n_trials, seed=seed + b)
        refit = dataclasses.replace(prob, data=data_statistics(prob.layout, trials.force))
        rows.append(refit.solve(fit.free).x)
        if progress is not None:
            progress(b + 1)
    return dataclasses.replace(fit, bootstrap=np.array(rows))
