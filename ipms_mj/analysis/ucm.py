"""Uncontrolled-manifold (UCM) analysis for any linear(ised) task Jacobian.

For a task Jacobian J (m x N), ORT = row space of J (dimension n_ort = rank J)
and UCM = null space of J (dimension n_ucm = N - n_ort). The variance of the
deviations projected onto each subspace (totals over the subspace):

    V_UCM = sum_{b in UCM basis} var(b . dev),   V_ORT likewise,   V_TOT = V_UCM + V_ORT
    dV    = (V_UCM / n_ucm - V_ORT / n_ort) / (V_TOT / N)   in [-N / n_ort, N / n_ucm]
    dVz   = 0.5 ln((dV + N / n_ort) / (N / n_ucm - dV))

For total force, J = 1_N^T: n_ort = 1, n_ucm = N - 1, dV in [-N, N/(N-1)].
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ipms_mj.analysis.deviations import Deviations, covariance, deviation_chunks
from ipms_mj.analysis.errors import AnalysisError, check_min_trials


@dataclasses.dataclass(frozen=True)
class Subspaces:
    """Orthonormal bases of the ORT and UCM subspaces of a task Jacobian.

    Attributes:
      jacobian: (m, nagent) the task Jacobian.
      ort: (nagent, n_ort) orthonormal basis of the row space of J.
      ucm: (nagent, n_ucm) orthonormal basis of the null space of J.
    """

    jacobian: np.ndarray
    ort: np.ndarray
    ucm: np.ndarray

    @property
    def nagent(self) -> int:
        """Number of fingers N."""
        return self.ort.shape[0]

    @property
    def n_ort(self) -> int:
        """Dimension of ORT, rank J."""
        return self.ort.shape[1]

    @property
    def n_ucm(self) -> int:
        """Dimension of the UCM, N - rank J."""
        return self.ucm.shape[1]

    @property
    def basis(self) -> np.ndarray:
        """(nagent, nagent) orthonormal basis, the UCM's directions, then ORT's."""
        return np.hstack([self.ucm, self.ort])

    @property
    def dv_bounds(self) -> tuple[float, float]:
        """(lower, upper) = (-N / n_ort, N / n_ucm): dV with all variance in ORT, in UCM."""
        return -self.nagent / self.n_ort, self.nagent / self.n_ucm


def subspaces(nagent: int, jacobian: np.ndarray | None = None) -> Subspaces:
    """ORT and UCM of a task Jacobian, from its singular value decomposition.

    J = U S V^T: the first rank(J) rows of V^T span the row space (ORT), the
    others the null space (UCM); rank counts singular values above
    max(m, N) eps max(S).

    Args:
      nagent: number of fingers N.
      jacobian: (m, N) or (N,) task Jacobian; default total force, 1_N^T.

    Returns:
      The two orthonormal bases.

    Raises:
      AnalysisError: if the Jacobian is not finite, has the wrong width, or has
        rank 0 or N (then one subspace is empty and dV is undefined).
    """
    jac = np.ones((1, nagent)) if jacobian is None else np.atleast_2d(
        np.asarray(jacobian, dtype=np.float64))
    if jac.ndim != 2 or jac.shape[1] != nagent:
        raise AnalysisError(
            f"jacobian must have shape (m, nagent) with nagent = {nagent} columns "
            f"(one per finger), got shape {jac.shape}"
        )
    if not np.isfinite(jac).all():
        raise AnalysisError(f"jacobian must be finite, got {jac.tolist()}")
    _, sing, vt = np.linalg.svd(jac, full_matrices=True)
    tol = max(jac.shape) * np.finfo(np.float64).eps * (sing.max() if sing.size else 0.0)
    rank = int(np.sum(sing > tol))
    if not 0 < rank < nagent:
        raise AnalysisError(
            f"jacobian must have rank in [1, {nagent - 1}] so that both ORT and UCM are "
            f"non-empty, got rank {rank} (shape {jac.shape})"
        )
    return Subspaces(jacobian=jac, ort=vt[:rank].T, ucm=vt[rank:].T)


@dataclasses.dataclass(frozen=True)
class UCMResult:
    """Variance components and synergy index of one window.

    Attributes:
      v_ucm: V_UCM, variance in the UCM (total over its n_ucm dimensions), N^2.
      v_ort: V_ORT, variance in ORT (total over its n_ort dimensions), N^2.
      v_tot: V_TOT = V_UCM + V_ORT, N^2.
      dv: synergy index dV, unitless, in `Subspaces.dv_bounds`.
      dvz: Fisher-z transform of dV; +-inf when dV is at a bound.
      n_ucm: UCM dimension.
      n_ort: ORT dimension.
    """

    v_ucm: float
    v_ort: float
    v_tot: float
    dv: float
    dvz: float
    n_ucm: int
    n_ort: int


@dataclasses.dataclass(frozen=True)
class UCMSeries:
    """Across-trials variance components at each sample of a window.

    Attributes:
      v_ucm: (nstep,) V_UCM at each sample, N^2.
      v_ort: (nstep,) V_ORT at each sample, N^2.
      v_tot: (nstep,) V_TOT at each sample, N^2.
      dv: (nstep,) dV at each sample (NaN where V_TOT = 0).
    """

    v_ucm: np.ndarray
    v_ort: np.ndarray
    v_tot: np.ndarray
    dv: np.ndarray


def synergy_index(v_ucm: np.ndarray, v_ort: np.ndarray, sub: Subspaces) -> np.ndarray:
    """Synergy index dV = (V_UCM / n_ucm - V_ORT / n_ort) / (V_TOT / N), NaN where V_TOT = 0.

    Args:
      v_ucm: V_UCM, N^2 (any shape).
      v_ort: V_ORT, N^2 (same shape).
      sub: the subspaces (dimensions and N).

    Returns:
      dV, clipped to `Subspaces.dv_bounds` (it can only leave them by rounding).
    """
    v_tot = v_ucm + v_ort
    with np.errstate(invalid="ignore", divide="ignore"):
        dv = (v_ucm / sub.n_ucm - v_ort / sub.n_ort) / (v_tot / sub.nagent)
    return np.clip(dv, *sub.dv_bounds)


def fisher_z(dv: float, sub: Subspaces) -> float:
    """Fisher z of dV, dVz = 0.5 ln((dV + N/n_ort) / (N/n_ucm - dV)); +-inf at the bounds."""
    lower, upper = sub.dv_bounds
    dv = np.float64(dv)
    with np.errstate(divide="ignore"):
        return float(0.5 * np.log((dv - lower) / (upper - dv)))


def _check_width(shape: tuple[int, ...], sub: Subspaces, name: str) -> None:
    if shape[-1] != sub.nagent:
        raise AnalysisError(f"{name} must have nagent = {sub.nagent} fingers like the Jacobian "
                            f"(last axis), got shape {shape}")


def _result(v_ucm: float, v_ort: float, sub: Subspaces) -> UCMResult:
    if not v_ucm + v_ort > 0:
        raise AnalysisError("UCM analysis needs variance in the window, got V_TOT = 0")
    dv = float(synergy_index(np.float64(v_ucm), np.float64(v_ort), sub))
    return UCMResult(v_ucm=float(v_ucm), v_ort=float(v_ort), v_tot=float(v_ucm + v_ort),
                     dv=dv, dvz=fisher_z(dv, sub), n_ucm=sub.n_ucm, n_ort=sub.n_ort)


def ucm_across_trials(x: np.ndarray, sub: Subspaces) -> tuple[UCMResult, UCMSeries]:
    """UCM analysis with deviations from the across-trial mean at each sample.

    At sample j, V_UCM(j) = sum_k sum_b (b . dev[k, j])^2 / (ntrial - 1) (and
    likewise V_ORT); the window's V_UCM and V_ORT are their means over samples,
    and dV is computed from those means (not the mean of dV(j)).

    Args:
      x: (ntrial, nstep, nagent) forces in the window, N; ntrial >= 2.
      sub: the task's subspaces.

    Returns:
      The window's result and the per-sample series.

    Raises:
      AnalysisError: with fewer than 2 trials, or no variance.
    """
    _check_width(x.shape, sub, "forces")
    check_min_trials(x.shape[0], 2, "the across-trials UCM analysis")
    chunks, _ = deviation_chunks(x, Deviations.ACROSS_TRIALS)
    per_direction = np.zeros((x.shape[1], sub.nagent))  # sum_k (b . dev[k, j])^2
    for dev in chunks:
        coords = dev @ sub.basis
        per_direction += np.einsum("kjb,kjb->jb", coords, coords)
    return ucm_from_direction_variances(per_direction / (x.shape[0] - 1), sub)


def ucm_from_direction_variances(variances: np.ndarray,
                                 sub: Subspaces) -> tuple[UCMResult, UCMSeries]:
    """Across-trials UCM result and series from per-sample variances along the basis.

    Args:
      variances: (nstep, nagent) across-trial variance at each sample of the
        coordinates along [UCM basis, ORT basis] (in that order), N^2.
      sub: the task's subspaces.

    Returns:
      The window's result (from the means over samples) and the per-sample series.

    Raises:
      AnalysisError: if there is no variance.
    """
    v_ucm = variances[:, :sub.n_ucm].sum(axis=1)
    v_ort = variances[:, sub.n_ucm:].sum(axis=1)
    series = UCMSeries(v_ucm=v_ucm, v_ort=v_ort, v_tot=v_ucm + v_ort,
                       dv=synergy_index(v_ucm, v_ort, sub))
    return _result(v_ucm.mean(), v_ort.mean(), sub), series


def ucm_pooled(x: np.ndarray, sub: Subspaces) -> UCMResult:
    """UCM analysis of all samples of all trials, deviations from the grand mean.

    V_UCM = sum_{k,j} sum_b (b . dev[k, j])^2 / (ntrial nstep - 1), likewise V_ORT.

    Args:
      x: (ntrial, nstep, nagent) forces in the window, N.
      sub: the task's subspaces.

    Returns:
      The window's result.

    Raises:
      AnalysisError: if there is no variance.
    """
    _check_width(x.shape, sub, "forces")
    return ucm_from_covariance(covariance(x, Deviations.POOLED), sub)


def ucm_from_covariance(cov: np.ndarray, sub: Subspaces) -> UCMResult:
    """UCM analysis of a covariance of finger forces.

    V_UCM = trace(B_UCM^T C B_UCM), V_ORT = trace(B_ORT^T C B_ORT), B the
    orthonormal bases: the same totals as summing squared projections of the
    deviations that formed C.

    Args:
      cov: (nagent, nagent) covariance, N^2.
      sub: the task's subspaces.

    Returns:
      The result.

    Raises:
      AnalysisError: if there is no variance.
    """
    _check_width(np.shape(cov), sub, "covariance")
    # A PSD C can give -1e-17 on an empty subspace by rounding; that is zero.
    v_ucm = max(0.0, float(np.sum((cov @ sub.ucm) * sub.ucm)))
    v_ort = max(0.0, float(np.sum((cov @ sub.ort) * sub.ort)))
    return _result(v_ucm, v_ort, sub)
