"""The parameters a study fit can estimate: config keys, free coordinates, reported values.

Every parameter is positive and fitted in log coordinates (a step is a
relative change; no bound is needed). The shares' covariance C_m is fitted
through its log-Cholesky factor (lower triangle, log diagonal), so it stays
symmetric positive definite; it is reported as the matrix.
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
    """

    key: str
    nagent: int

    @property
    def size(self) -> int:
        """Number of free coordinates."""
        return self.nagent * (self.nagent + 1) // 2 if self.key == COVARIANCE else 1

    def free(self, cfg: config_mod.Config) -> np.ndarray:
        """The free coordinates of `cfg`'s value."""
        section, field = self.key.split(".")
        value = np.asarray(getattr(getattr(cfg, section), field), dtype=float)
        if self.key != COVARIANCE:
            return np.log([float(value)])
        chol = np.linalg.cholesky(value)
        chol[np.diag_indices(self.nagent)] = np.log(np.diag(chol))
        return chol[np.tril_indices(self.nagent)]

    def value(self, free: np.ndarray) -> float | np.ndarray:
        """The config value at `free` (a float, or the (N, N) covariance)."""
        if self.key != COVARIANCE:
            return float(np.exp(free[0]))
        chol = np.zeros((self.nagent, self.nagent))
        chol[np.tril_indices(self.nagent)] = free
        chol[np.diag_indices(self.nagent)] = np.exp(np.diag(chol))
        cov = chol @ chol.T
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
