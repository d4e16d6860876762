"""``fit``'s grades of planted linear problems, and its p-value on known chi-square laws."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ipms_mj import config as config_mod
from ipms_mj.fit import identify
from ipms_mj.fit import params as params_mod

KEYS = ("task.zeta", "task.omega_n_rad_s", "consensus.eta", "noise.process_var")


def planted_jacobian(norms, collinear: bool) -> np.ndarray:
    """(40, 4) orthogonal columns of the given norms; the last two nearly equal if `collinear`."""
    q, _ = np.linalg.qr(np.random.default_rng(0).standard_normal((40, 4)))
    jac = q * np.asarray(norms, dtype=float)
    if collinear:
        jac[:, 3] = jac[:, 2] + 1e-4 * q[:, 3]
    return jac


def graded(jac: np.ndarray) -> dict[str, identify.Grade]:
    """The grades with R = I: Cov = (J^T J)^-1, SE in log coordinates = the relative SE."""
    params = [params_mod.Param(key, 4) for key in KEYS]
    cov = np.linalg.inv(jac.T @ jac)
    return identify.grades(params, list(np.sqrt(np.diag(cov))), jac, cov)


def test_planted_grades_identified_weak_and_not_identified():
    # Orthogonal columns: SE = 1 / norm exactly, no correlation.
    g = graded(planted_jacobian([20.0, 3.0, 1.5, 10.0], collinear=False))
    assert [g[k].grade for k in KEYS] == ["identified", "weak", "not identified", "identified"]
    np.testing.assert_allclose([g[k].relative_se for k in KEYS], [0.05, 1 / 3, 1 / 1.5, 0.1])
    assert all(g[k].correlation < 1e-9 for k in KEYS)
    # The last two columns equal to 1e-4: the data pin their sum only.
    g = graded(planted_jacobian([20.0, 3.0, 10.0, 10.0], collinear=True))
    assert g["task.zeta"].grade == "identified" and g["task.omega_n_rad_s"].grade == "weak"
    for key, partner in (("consensus.eta", "noise.process_var"),
                         ("noise.process_var", "consensus.eta")):
        assert g[key].grade == "not identified" and g[key].partner == partner, g[key]
        assert "flat direction" in g[key].why and g[key].correlation > 0.999, g[key]


def test_a_correlation_beyond_the_thresholds_lowers_the_grade():
    # Two unit-norm-SE columns at angle theta: the estimates' correlation is -cos(theta).
    params = [params_mod.Param(key, 4) for key in KEYS[:2]]
    for rho, grade in ((0.85, "identified"), (0.95, "weak"), (0.995, "not identified")):
        cov = 1e-4 * np.array([[1.0, -rho], [-rho, 1.0]])
        jac = np.linalg.cholesky(np.linalg.inv(cov)).T
        g = identify.grades(params, [0.01, 0.01], jac, cov)
        assert g["task.zeta"].grade == grade and g["task.zeta"].correlation == pytest.approx(rho)


def test_p_value_of_known_chi_square_laws():
    # chi-square(2): P(X >= x) = exp(-x / 2), so x = 2 ln 20 has p = 0.05.
    x = 2 * math.log(20)
    assert identify.p_value(x, 2.0, 4.0) == pytest.approx(0.05, rel=1e-12)
    # 3 chi-square(2) has mean 6, variance 36: the same p at 3x.
    assert identify.p_value(3 * x, 6.0, 36.0) == pytest.approx(0.05, rel=1e-12)


def test_chi2_reference_with_and_without_correlated_statistics():
    jac = planted_jacobian([20.0, 3.0, 1.5, 10.0], collinear=False)
    # Uncorrelated: chi-square(nstat - P), mean 36 and variance 72 (to rounding).
    np.testing.assert_allclose(identify.chi2_reference(jac, np.eye(40)), (36.0, 72.0))
    # Each statistic twice (correlation 1 between the copies): chi2 is twice the single
    # copies', mean 2 x 36, variance 4 x 72.
    twice = np.vstack([jac, jac])
    corr = np.kron(np.ones((2, 2)), np.eye(40))
    np.testing.assert_allclose(identify.chi2_reference(twice, corr), (72.0, 288.0))


def test_covariance_coordinates_move_only_what_the_shares_show():
    cfg = config_mod.from_dict({})
    param = params_mod.parse("shares.covariance", 4)[0].anchored(cfg)
    free = param.free(cfg)
    assert param.size == len(free) == 6  # N(N-1)/2 of C_m's N(N+1)/2 = 10 numbers
    paper = np.array(cfg.shares.covariance)
    np.testing.assert_allclose(param.value(free), paper, atol=1e-15)  # rounding only
    # Every bound corner stays positive definite.
    lower, upper = param.bounds()
    for corner in (lower, upper, np.where(np.arange(6) % 2, lower, upper)):
        assert np.linalg.eigvalsh(param.value(corner)).min() > 0, corner
    # The part the normalised shares show, P C_m P, moves with the free numbers; the sum's
    # regression on the differences stays the anchor's (the params module's docstring).
    proj, q = np.eye(4) - 1 / 4, params_mod._basis(4)
    anchor = q.T @ paper @ q
    for step in (-0.5, 0.5):
        moved = param.value(free + step)
        assert not np.allclose(proj @ moved @ proj, proj @ paper @ proj, atol=1e-4)
        inner = q.T @ moved @ q
        np.testing.assert_allclose(np.linalg.solve(inner[:3, :3], inner[:3, 3]),
                                   np.linalg.solve(anchor[:3, :3], anchor[:3, 3]),
                                   rtol=1e-9)  # cond(A) < 4e4: rounding below 1e-11
