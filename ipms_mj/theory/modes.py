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
"""

from __future__ import annotations

import dataclasses

import numpy as np

from controllers.law import LawParams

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
    """The modes of a law (any connected undirected graph)."""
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
    out[0] = np.sqrt(n) * law.task.offset
    out[1:] = (law.target_force_n * modes.class_eigenvalue[1:] / n)[:, None]
    return out
