"""Study-level parameters from a batch of trials by matching the model's exact moments.

Weighted least squares on the statistic vector (`statistics`): residuals
(model - data) / sd, sd the data's sampling SDs, solved by
`scipy.optimize.least_squares` (Levenberg-Marquardt, forward-difference
Jacobian) in the parameters' free coordinates (`params`). The statistics are
correlated (neighbouring samples of the step response, covariances sharing a
finger), so the parameters' covariance is the sandwich

    Cov = (J^T J)^-1 J^T R J (J^T J)^-1,     R = the statistics' correlation matrix,

J the weighted Jacobian; with R = I it would be the textbook (J^T J)^-1.
The weights are 1 / sd^2 only (R is not in them), so chi2 = sum of the squared
residuals is referred to its law under R (`identify.chi2_reference`).
docs/fit.md says how to read it and how a parameter is graded.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np
from scipy import optimize

from controllers.shares import SharesError
from ipms_mj import analysis
from ipms_mj import config as config_mod
from ipms_mj.fit import identify
from ipms_mj.fit import params as params_mod
from ipms_mj.fit.moments import model_config, model_vector
from ipms_mj.fit.setup import data_config
from ipms_mj.fit.statistics import DataStatistics, Layout, data_statistics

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
STAGES = ("stage 1 of 2, weights from the data", "stage 2 of 2, weights from a simulated study")
"""The two stages' names (`fit_study`), for progress."""
UNEVALUABLE = (config_mod.ConfigError, SharesError, np.linalg.LinAlgError, FloatingPointError)
"""What the model raises at a point it cannot evaluate (e.g. a C_m the solver drove
to singular): `Problem.solve` says so as an AnalysisError."""
Progress = Callable[[str, int], None]
"""``progress(stage, evaluations)``: called after each model evaluation of a stage."""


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

    def solve(self, start: np.ndarray, progress: Callable[[int], None] | None = None,
              *, tolerance: float = TOLERANCE) -> optimize.OptimizeResult:
        """Least squares from `start` within the parameters' bounds (`Param.bounds`).

        `progress(evaluations)` after each evaluation.

        `tolerance`: the relative change of cost and coordinates that ends it.

        Raises:
          AnalysisError: if a parameter moves no statistic at `start` (its
            Jacobian column is zero), before the solver's first step; if the
            solver steps where the model cannot be evaluated (`UNEVALUABLE`).
        """
        lower, upper = (np.concatenate(b) for b in zip(*(p.bounds() for p in self.params),
                                                       strict=True))
        start = np.clip(start, lower, upper)
        ev = Evaluator(self, progress)
        if not np.isfinite(ev.residuals(start)).all():
            raise analysis.AnalysisError(
                "fit: the model cannot be evaluated at the starting point ("
                + ", ".join(p.key for p in self.params) + " from the data's step fit and the "
                "base config): the data do not look like the model's step response; check "
                "--step-time and the target, or start from a --base config nearer the data")
        identify.check_columns(self.params, ev.jacobian(start))
        # Levenberg-Marquardt, or, with bounds (C_m), the trust-region reflective method.
        bounded = bool(np.isfinite(lower).any() or np.isfinite(upper).any())
        try:
            res = optimize.least_squares(ev.residuals, start, jac=ev.jacobian,
                                         method="trf" if bounded else "lm",
                                         bounds=(lower, upper), ftol=tolerance, xtol=tolerance,
                                         max_nfev=MAX_NFEV_PER_PARAM * len(start))
        except UNEVALUABLE as err:
            raise analysis.AnalysisError(
                f"fit: the solver stepped to parameters the model cannot evaluate ({err}): "
                "the data hardly determine them; fit fewer parameters or more trials") from None
        res.evaluations = ev.count
        return res


def typical_evaluations(problem: Problem) -> int:
    """Model evaluations a stage of `problem` typically takes: 5 Jacobians of P + 1 points.

    Measured at 25 Hz: 48 evaluations in the two stages for the five defaults, 37 for
    a 3 x 3 C_m alone (3 free numbers), 4 to 5 Jacobians a stage.
    """
    return 5 * (sum(p.size for p in problem.params) + 1)


class Evaluator:
    """Residuals and forward-difference Jacobian of a problem, each point evaluated once."""

    def __init__(self, problem: Problem, progress: Callable[[int], None] | None):
        """Count evaluations and report them to `progress(count)`."""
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
                self.progress(self.count)
        return self._cache[key]

    def jacobian(self, free: np.ndarray) -> np.ndarray:
        """(nstat, P) d(residuals)/d(free), forward differences (`Param.diff_step`)."""
        base = self.residuals(free)
        steps = np.concatenate([[p.diff_step] * p.size for p in self.problem.params])
        return np.column_stack([(self.residuals(free + h * e) - base) / h
                                for h, e in zip(steps, np.eye(len(free)), strict=True)])


@dataclasses.dataclass(frozen=True)
class StudyFit:
    """A fitted study.

    Attributes:
      problem: what was matched.
      free: (P,) fitted free coordinates.
      cov_free: (P, P) their sandwich covariance.
      fitted: (nstat,) the model's statistics at the fit.
      jac: (nstat, P) the weighted Jacobian at the fit.
      grades: {key: Grade} per parameter.
      nfev: model evaluations.
      bootstrap: (B, P) free coordinates of the refits that succeeded, or None.
      bootstrap_failed: why each failed refit failed.
    """

    problem: Problem
    free: np.ndarray
    cov_free: np.ndarray
    fitted: np.ndarray
    jac: np.ndarray
    grades: dict[str, identify.Grade]
    nfev: int
    bootstrap: np.ndarray | None = None
    bootstrap_failed: tuple[str, ...] = ()

    def config(self) -> config_mod.Config:
        """The fitted model, with the statistics' windows and filter (``batch --config``)."""
        prob = self.problem
        return model_config(params_mod.apply(prob.config, prob.params, self.free), prob.layout)

    def to_dict(self) -> dict:
        """The JSON of docs/fit.md (strict: a number that is not finite is None)."""
        prob = self.problem
        out: dict = {}
        boot = self.bootstrap
        boot_cov = (np.atleast_2d(np.cov(boot, rowvar=False))
                    if boot is not None and len(boot) >= 2 else None)
        for param, part, sl in zip(prob.params, params_mod.split(prob.params, self.free),
                                   _slices(prob.params), strict=True):
            grade = self.grades[param.key]
            entry = {"value": _shaped(param, param.reported(part)),
                     "se": _shaped(param, _reported_se(param, part, self.cov_free[sl, sl])),
                     "identified": grade.grade == identify.IDENTIFIED, "grade": grade.grade,
                     "why": grade.why, "relative_se": _finite(grade.relative_se),
                     "max_correlation": _finite(grade.correlation),
                     "correlated_with": grade.partner}
            if boot is not None:
                entry["se_bootstrap"] = None if boot_cov is None else _shaped(
                    param, _reported_se(param, part, boot_cov[sl, sl]))
            out[param.key] = entry
        names = prob.layout.names()
        stats = {name: {"data": float(d), "fit": float(f), "sd": float(s)}
                 for name, d, f, s in zip(names, prob.data.values, self.fitted, prob.data.sd,
                                          strict=True)}
        chi2 = float(np.sum(((self.fitted - prob.data.values) / prob.data.sd) ** 2))
        mean, var = identify.chi2_reference(self.jac, prob.data.correlation)
        corr = identify.correlation(self.cov_free)
        result = {"params": out, "statistics": stats, "n_trials": prob.data.n_trials,
                  "correlation": [[_finite(c) for c in row] for row in corr],
                  "chi2": chi2, "n_statistics": len(names),
                  "chi2_dof": len(names) - len(self.free), "chi2_expected": _finite(mean),
                  "chi2_sd": _finite(np.sqrt(var)),
                  "p_value": _finite(identify.p_value(chi2, mean, var)), "nfev": self.nfev,
                  "n_bootstrap": 0 if boot is None else len(boot)}
        if boot is not None:
            result["bootstrap"] = {"requested": len(boot) + len(self.bootstrap_failed),
                                   "refits": len(boot), "failed": len(self.bootstrap_failed),
                                   "failures": list(self.bootstrap_failed)}
        return result


def _slices(params: list[params_mod.Param]) -> list[slice]:
    """Each parameter's slice of the free vector."""
    bounds = np.cumsum([0] + [p.size for p in params])
    return [slice(a, b) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def _reported_se(param: params_mod.Param, part: np.ndarray, cov: np.ndarray) -> np.ndarray:
    """SEs of `param`'s reported numbers from its free coordinates' covariance (delta method)."""
    jac = param.reported_jacobian(part)
    return np.sqrt(np.clip(np.diag(jac @ cov @ jac.T), 0.0, None))


def _relative_se(param: params_mod.Param, part: np.ndarray, cov: np.ndarray) -> float:
    """SE / value (C_m: the largest over its diagonal, the variances)."""
    value, se = param.reported(part), _reported_se(param, part, cov)
    if param.key != params_mod.COVARIANCE:
        return float(se[0] / value[0])
    rows, cols = np.triu_indices(param.nagent)
    return float(np.max(se[rows == cols] / value[rows == cols]))


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def _shaped(param: params_mod.Param, values: np.ndarray) -> float | list:
    """A scalar's number, or the covariance's upper triangle as the full (N, N) list."""
    if param.key != params_mod.COVARIANCE:
        return _finite(values[0])
    n = param.nagent
    full = np.zeros((n, n))
    full[np.triu_indices(n)] = values
    return [[_finite(v) for v in row] for row in full + np.triu(full, 1).T]


def setup(t: np.ndarray, force: np.ndarray, base: config_mod.Config,
          params: list[params_mod.Param], *, target_force_n: float | None,
          step_s: tuple[float, float], steady_s: tuple[float, float], filter_hz: float,
          agent_names: tuple[str, ...] | None = None) -> tuple[Problem, np.ndarray]:
    """Check the request against the data and build the problem and its start.

    The start: every parameter at `base`'s value, except zeta and wn from a step
    fit of the data's mean team average (and desired_form = zeta_wn). C_m's
    part that no statistic sees is kept at `base`'s (`params`' module docstring).

    Raises:
      AnalysisError: naming the flag, for too few trials for the parameters, a
        window outside the data, a constant signal, or a parameter the
        configuration makes irrelevant (noise off, fixed shares) or that this
        fit cannot vary (C_m with task targets beyond the total).
    """
    keys = {p.key for p in params}
    if not base.noise.enabled and keys & {"noise.process_var", "noise.measurement_var"}:
        raise analysis.AnalysisError("--params: the noise variances are not identifiable with "
                                     "noise.enabled = false")
    if params_mod.COVARIANCE in keys:
        if base.shares.fixed:
            raise analysis.AnalysisError("--params: shares.covariance is not identifiable with "
                                         "shares.fixed set (every trial has the same shares)")
        if base.share_constraints() is not None:
            raise analysis.AnalysisError(
                "--params: shares.covariance can be fitted with task.jacobian = 'total' only "
                "(the draws' projection onto the feasible shares depends on all of C_m), got "
                f"{base.task.jacobian!r}")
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
    params = [p.anchored(cfg) for p in params]
    start = np.concatenate([p.free(cfg) for p in params])
    return Problem(cfg, params, layout, stats), start


def fit_study(problem: Problem, start: np.ndarray, *, reweight: bool = True, seed: int = 0,
              progress: Progress | None = None) -> StudyFit:
    """Solve, then the sandwich covariance and the parameters' grades.

    With `reweight` (the default) the fit has two stages (`STAGES`): first
    weighted by the data's own sampling covariance, then, from that solution, by
    the sampling covariance of one study of K trials simulated at it
    (``runner.run``, seed `SIM_SEED_OFFSET` + `seed`), which also gives the
    sandwich's correlation matrix. Weights estimated from the data correlate
    with the statistics they weight (a variance estimate that comes out low gets
    a large weight), which biases variance parameters low by up to ~2 SE at
    K = 182 (docs/fit.md); weights from a simulation do not.

    Raises:
      AnalysisError: as `Problem.solve`.
    """
    def stage(name: str) -> Callable[[int], None] | None:
        return None if progress is None else lambda count: progress(name, count)

    res = problem.solve(start, stage(STAGES[0]),
                        tolerance=FIRST_TOLERANCE if reweight else TOLERANCE)
    nfev = res.evaluations
    if reweight:
        from ipms_mj import runner  # noqa: PLC0415

        sim_cfg = model_config(params_mod.apply(problem.config, problem.params, res.x),
                               problem.layout)
        trials = runner.run(sim_cfg, ntrial=problem.data.n_trials, seed=SIM_SEED_OFFSET + seed)
        sim = data_statistics(problem.layout, trials.force)
        problem = dataclasses.replace(problem, data=dataclasses.replace(problem.data,
                                                                        cov=sim.cov))
        res = problem.solve(res.x, stage(STAGES[1]))
        nfev += res.evaluations
    jac = res.jac
    bread = np.linalg.pinv(jac.T @ jac)
    cov = bread @ (jac.T @ problem.data.correlation @ jac) @ bread
    fitted = res.fun * problem.data.sd + problem.data.values
    relative = [_relative_se(p, part, cov[sl, sl]) for p, part, sl in
                zip(problem.params, params_mod.split(problem.params, res.x),
                    _slices(problem.params), strict=True)]
    return StudyFit(problem, res.x, cov, fitted, jac,
                    identify.grades(problem.params, relative, jac, cov), nfev)


def bootstrap(fit: StudyFit, count: int, *, seed: int,
              progress: Callable[[int], None] | None = None) -> StudyFit:
    """`fit` with `count` parametric-bootstrap refits: simulate a study at the fit, refit.

    Study b is ``runner.run(fit.config(), ntrial=K, seed=seed + b)`` (ideal
    plant), refitted from the fit with its own statistics' weights. A refit
    that fails (an AnalysisError: `Problem.solve`, `data_statistics`), ends
    without converging or leaves a coordinate that is not finite is left
    out, and why is kept (`StudyFit.bootstrap_failed`).
    """
    from ipms_mj import runner  # noqa: PLC0415

    prob = fit.problem
    sim_cfg = fit.config()
    rows, failed = [], []
    for b in range(count):
        trials = runner.run(sim_cfg, ntrial=prob.data.n_trials, seed=seed + b)
        try:
            res = dataclasses.replace(prob, data=data_statistics(prob.layout, trials.force)) \
                .solve(fit.free)
        except analysis.AnalysisError as err:
            failed.append(f"study {b}: {err}")
        else:
            if res.status <= 0 or not np.all(np.isfinite(res.x)):
                failed.append(f"study {b}: the solver did not converge ({res.message})")
            else:
                rows.append(res.x)
        if progress is not None:
            progress(b + 1)
    return dataclasses.replace(fit, bootstrap=np.array(rows).reshape(len(rows), len(fit.free)),
                               bootstrap_failed=tuple(failed))
