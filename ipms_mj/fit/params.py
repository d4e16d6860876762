"""The parameters a study fit can estimate: config keys, free coordinates, reported values.

Every parameter is positive and fitted in log coordinates (a step is a
relative change; no bound is needed).

The shares' covariance C_m: each trial's draw is normalised to sum 1, so the
data see C_m only through the normalised shares, s - 1/N ~ P d (d ~ N(0, C_m),
P = I - 1 1^T / N, to first order): N of C_m's N(N+1)/2 numbers (those that
move only the draw's sum) change no statistic, and a solver left free in them
runs off to infinity. In the orthonormal basis Q = [U, 1/sqrt(N)] (U spans
the share differences) Q^T C_m Q = [[A, A beta], [beta^T A, v + beta^T A beta]]:
A ((N-1, N-1), P C_m P = U A U^T) is fitted through its log-Cholesky factor
(N(N-1)/2 numbers, lower triangle, log diagonal), beta and v > 0 (the sum's
regression on the differences and its residual variance) stay at the
starting config's (`Param.anchor`), and C_m stays symmetric positive definite.
It is reported as the matrix.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ipms_mj import config as config_mod

SCALARS = ("task.zeta", "task.omega_n_rad_s", "consensus.eta", "noise.process_var",
           "noise.measurement_var", "task.target_force_n")
"""Scalar keys, each > 0."""
COVARIANCE = "shares.covariance"
DEFAULT = SCALARS[:5]
"""``fit``'s default parameters."""
CHOICES = (*SCALARS, COVARIANCE)


@dataclasses.dataclass(frozen=True)
class Param:
    """One requested parameter.

    Attributes:
      key: its config key, ``section.field``.
      nagent: N (the covariance's size).
      anchor: for C_m, the (N, N) covariance whose beta and v (module
        docstring) the fit keeps (`anchored`); None for a scalar.
    """

    key: str
    nagent: int
    anchor: tuple[tuple[float, ...], ...] | None = None

    @property
    def size(self) -> int:
        """Number of free coordinates."""
        return self.nagent * (self.nagent - 1) // 2 if self.key == COVARIANCE else 1

    @property
    def diff_step(self) -> float:
        """Forward-difference step of the Jacobian in these free coordinates.

        1e-4 (a 0.01 % change) for the scalars: far above predict's rounding and
        small against every curvature. 1e-2 for C_m: its moments come from a
        fixed sample of accepted draws (`ipms_mj.theory.share_moments`) that
        changes by whole draws crossing [0, 1]'s edges, a jitter that grows as
        the step's square root against the step: measured at 25 Hz, the
        Jacobian's column norms moved by up to 40 % between steps 1e-4 and 1e-2.
        """
        return 1e-2 if self.key == COVARIANCE else 1e-4

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of the free coordinates the solver keeps to.

        Unbounded for a scalar. For C_m, A's Cholesky factor L: diagonal in [1e-3, 1]
        (log in [-6.9, 0]), off-diagonal in [-1, 1] (|L_ij| <= sqrt(A_ii) <= 1): a
        share difference with an SD above 1 is all cut by the truncation to
        [0, 1] (the draws are then nearly uniform on the cube, and C_m no longer
        moves any statistic); one below 1e-3 (1e-3 of the target in force) is
        below any force noise.
        """
        if self.key != COVARIANCE:
            return np.full(1, -np.inf), np.full(1, np.inf)
        m = self.nagent - 1
        rows, cols = np.tril_indices(m)
        diag = rows == cols
        return np.where(diag, np.log(1e-3), -1.0), np.where(diag, 0.0, 1.0)

    def anchored(self, cfg: config_mod.Config) -> Param:
        """This parameter with C_m's `anchor` taken from `cfg` (a scalar: unchanged)."""
        if self.key != COVARIANCE:
            return self
        return dataclasses.replace(self, anchor=tuple(map(tuple, cfg.shares.covariance)))

    def free(self, cfg: config_mod.Config) -> np.ndarray:
        """The free coordinates of `cfg`'s value."""
        section, field = self.key.split(".")
        value = np.asarray(getattr(getattr(cfg, section), field), dtype=float)
        if self.key != COVARIANCE:
            return np.log([float(value)])
        u = _basis(self.nagent)[:, :-1]
        chol = np.linalg.cholesky(u.T @ value @ u)
        chol[np.diag_indices(self.nagent - 1)] = np.log(np.diag(chol))
        return chol[np.tril_indices(self.nagent - 1)]

    def value(self, free: np.ndarray) -> float | np.ndarray:
        """The config value at `free` (a float, or the (N, N) covariance)."""
        if self.key != COVARIANCE:
            return float(np.exp(free[0]))
        m = self.nagent - 1
        chol = np.zeros((m, m))
        chol[np.tril_indices(m)] = free
        chol[np.diag_indices(m)] = np.exp(np.diag(chol))
        a = chol @ chol.T
        q = _basis(self.nagent)
        anchor = q.T @ np.asarray(self.anchor, dtype=float) @ q
        beta = np.linalg.solve(anchor[:m, :m], anchor[:m, m])
        resid = anchor[m, m] - anchor[:m, m] @ beta
        inner = np.block([[a, (a @ beta)[:, None]],
                          [(beta @ a)[None, :], np.array([[resid + beta @ a @ beta]])]])
        cov = q @ inner @ q.T
        return 0.5 * (cov + cov.T)

    def overrides(self, free: np.ndarray) -> dict:
        """``{section: {field: value}}`` at `free`."""
        section, field = self.key.split(".")
        value = self.value(free)
        return {section: {field: value if np.isscalar(value) else value.tolist()}}

    def reported(self, free: np.ndarray) -> np.ndarray:
        """The reported numbers at `free`: the value, or the covariance's upper triangle."""
        value = self.value(free)
        if np.isscalar(value):
            return np.array([value])
        return value[np.triu_indices(self.nagent)]

    def reported_jacobian(self, free: np.ndarray) -> np.ndarray:
        """d(reported)/d(free), (nreported, size): exact for scalars, central differences else."""
        if self.key != COVARIANCE:
            return np.array([[np.exp(free[0])]])
        h = 1e-6
        cols = [(self.reported(free + h * e) - self.reported(free - h * e)) / (2 * h)
                for e in np.eye(self.size)]
        return np.column_stack(cols)


def _basis(n: int) -> np.ndarray:
    """(N, N) orthonormal Q: N - 1 columns spanning the share differences, last 1 / sqrt(N)."""
    q, _ = np.linalg.qr(np.column_stack([np.ones(n), np.eye(n)[:, : n - 1]]))
    return np.roll(q * np.sign(q[0, 0]), -1, axis=1)


def parse(text: str | None, nagent: int) -> list[Param]:
    """The parameters of ``--params KEY,KEY,...`` (None: `DEFAULT`).

    Raises:
      ValueError: naming the flag, for an unknown or repeated key.
    """
    keys = list(DEFAULT) if text is None else [k.strip() for k in text.split(",") if k.strip()]
    for key in keys:
        if key not in CHOICES:
            raise ValueError(f"--params: {key!r} is not a fittable key; choose from "
                             + ", ".join(CHOICES))
    if len(set(keys)) != len(keys) or not keys:
        raise ValueError(f"--params: must name distinct keys, got {text!r}")
    return [Param(k, nagent) for k in keys]


def apply(cfg: config_mod.Config, params: list[Param], free: np.ndarray) -> config_mod.Config:
    """`cfg` with every parameter at its part of the free vector `free`."""
    overrides: dict = {}
    for param, part in zip(params, split(params, free), strict=True):
        for section, values in param.overrides(part).items():
            overrides.setdefault(section, {}).update(values)
    return config_mod.from_dict(overrides, cfg)


def split(params: list[Param], free: np.ndarray) -> list[np.ndarray]:
    """`free` cut into each parameter's coordinates."""
    bounds = np.cumsum([0] + [p.size for p in params])
    return [free[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True)]
