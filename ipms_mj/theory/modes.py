"""The team in the Laplacian's orthonormal eigenbasis: N independent 2-agent-state modes.

Every agent has the same gains and i.i.d. noise, and the law is
u = a_task 1 + (1/N)(y_t L s - L (yhat + eta ydothat)) with a_task acting on
the average estimate. With L = V diag(lambda) V^T (V orthonormal, column 0 =
1/sqrt(N)), the mode coordinates z_m = V[:, m]^T z of every signal obey the
one-agent loop of `ipms_mj.theory.kernels` with

    mode 0 (the average, lambda = 0):  g = feedback,  c_k = sqrt(N) offset_k
    mode m >= 1:  g = -(lambda_m / N) [1, eta],  c = (y_t lambda_m / N) (V^T s)_m

and independent noise (V is orthonormal). Modes with the same eigenvalue
have the same dynamics: they form one class, computed once.

With a task Jacobian J (`controllers.law`) the law is u = G0 yhat + G1 ydothat
+ spread offset_k + bias(s), G0 = spread diag(f0) rows - L_J / N, G1 =
spread diag(f1) rows - eta L_J / N. Its modes are an orthonormal V that
diagonalises G0, G1 and L_J at once, with mode 0 the average 1/sqrt(N)
(so the team output and the total's UCM stay mode 0). That exists when the
task rows are orthogonal (or share one desired response) and L_J = P L P
(e.g. force + moment with equal arms on any graph); the other task modes
(the moment) must have a zero target, so they see neither offset nor shares.
Otherwise `decompose` refuses the config in one line.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from controllers.law import LawParams
from ipms_mj.config import ConfigError

EIGEN_TOL = 1e-9
"""Eigenvalues closer than this (relative to the largest) form one class."""


@dataclasses.dataclass(frozen=True)
class Modes:
    """The eigenbasis and its classes.

    Attributes:
      basis: (N, N) orthonormal V, column m = mode m; column 0 = 1/sqrt(N).
      eigenvalues: (N,) lambda_m of L, lambda_0 = 0.
      mode_class: (N,) class of each mode; class 0 is mode 0 alone.
      class_eigenvalue: (nclass,) lambda of each class.
      rows: (nclass, 2) command row g of each class, 1/s^2 and 1/s.
    """

    basis: np.ndarray
    eigenvalues: np.ndarray
    mode_class: np.ndarray
    class_eigenvalue: np.ndarray
    rows: np.ndarray

    @property
    def nagent(self) -> int:
        """N."""
        return len(self.eigenvalues)

    @property
    def nclass(self) -> int:
        """Number of classes (distinct dynamics)."""
        return len(self.class_eigenvalue)


def decompose(law: LawParams) -> Modes:
    """The modes of a law (any connected undirected graph; J as in the module docstring).

    Raises:
      ConfigError: if the law's task Jacobian has no such modes.
    """
    if law.ntask > 1:
        return _task_modes(law)
    n = law.nagent
    lam, vec = np.linalg.eigh(law.laplacian)
    order = np.argsort(lam)
    lam, vec = lam[order], vec[:, order]
    lam[0] = 0.0  # connected graph: one zero eigenvalue, eigenvector 1/sqrt(N)
    vec[:, 0] = 1.0 / np.sqrt(n)
    vec[:, 1:] -= vec[:, :1] @ (vec[:, :1].T @ vec[:, 1:])  # exactly orthogonal to 1
    vec[:, 1:], _ = np.linalg.qr(vec[:, 1:])
    tol = EIGEN_TOL * max(1.0, lam.max())
    classes, mode_class = [0.0], np.zeros(n, dtype=int)
    for m in range(1, n):
        near = [c for c in range(1, len(classes)) if abs(classes[c] - lam[m]) <= tol]
        if near:
            mode_class[m] = near[0]
        else:
            classes.append(float(lam[m]))
            mode_class[m] = len(classes) - 1
    class_lam = np.array(classes)
    rows = np.array([law.task.feedback] + [[-c / n, -c * law.eta / n] for c in class_lam[1:]])
    return Modes(vec, lam, mode_class, class_lam, rows)


def class_inputs(modes: Modes, law: LawParams) -> np.ndarray:
    """(nclass, nstep) input c_k of each class: mode 0's, and per unit (V^T s)_m, N/s^2."""
    n = modes.nagent
    out = np.empty((modes.nclass, law.nstep))
    out[0] = (np.sqrt(n) * law.task.offset if law.ntask == 1
              else modes.basis[:, 0] @ law.spread @ law.offsets().T)
    out[1:] = (law.target_force_n * modes.class_eigenvalue[1:] / n)[:, None]
    return out


def _task_modes(law: LawParams) -> Modes:
    """The joint orthonormal eigenbasis of G0, G1 and L_J, mode 0 the average (see module)."""
    n = law.nagent
    g0 = law.spread @ np.diag([t.feedback[0] for t in law.tasks]) @ law.rows
    g1 = law.spread @ np.diag([t.feedback[1] for t in law.tasks]) @ law.rows
    lap = law.consensus_laplacian
    g0, g1 = g0 - lap / n, g1 - law.eta * lap / n
    scale = max(np.abs(g0).max(), np.abs(g1).max(), np.abs(lap).max())
    tol = EIGEN_TOL * scale
    avg = np.full(n, 1.0 / np.sqrt(n))
    comp = np.linalg.svd(np.eye(n) - np.outer(avg, avg))[0][:, : n - 1]
    mix = g0 + np.sqrt(2.0) * g1 + np.pi * lap  # generic: its eigenvectors diagonalise all three
    _, vec = np.linalg.eigh(comp.T @ (0.5 * (mix + mix.T)) @ comp)
    basis = np.column_stack([avg, comp @ vec])
    diag = [basis.T @ m @ basis for m in (g0, g1, lap)]
    offsets = basis.T @ law.spread @ law.offsets().T  # (N, nstep) each mode's offset input
    if (any(np.abs(d - np.diag(np.diag(d))).max() > tol for d in diag)
            or np.abs(offsets[1:]).max() > tol * max(1.0, np.abs(offsets[0]).max())):
        raise ConfigError("task.jacobian: predict covers task variables with orthogonal rows "
                          "(or one desired response), the average as one of them, and zero "
                          "targets beyond the total (e.g. force_moment with equal lever arms)")
    rows = np.column_stack([np.diag(diag[0]), np.diag(diag[1])])
    lam = np.diag(diag[2]).copy()
    lam[np.abs(lam) <= tol] = 0.0
    classes, mode_class = [rows[0]], np.zeros(n, dtype=int)
    for m in range(1, n):
        near = [c for c in range(1, len(classes)) if np.abs(classes[c] - rows[m]).max() <= tol]
        if near:
            mode_class[m] = near[0]
        else:
            classes.append(rows[m])
            mode_class[m] = len(classes) - 1
    class_lam = np.array([lam[np.flatnonzero(mode_class == c)[0]] for c in range(len(classes))])
    return Modes(basis, lam, mode_class, class_lam, np.array(classes))
