"""The theorems generalised to a task Jacobian J: noise-free runs of the ideal plant.

For any full-row-rank J (force + moment, and random J): each task variable
follows its own desired response; u_task in range(J^T) and u_cons in null(J)
at every step; the disagreement in null(J) vanishes; the steady state is at
the shares (controllers/law.py, controllers/feasible.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_config
from numpy.testing import assert_allclose

from controllers import task_space
from ipms_mj import runner
from ipms_mj.config import ConfigError, law_params, presets
from ipms_mj.theory import predict

NAMES5 = "agents.names=['a','b','c','d','e']"
COV5 = "shares.covariance=" + str((0.01 * np.eye(5)).tolist())


def _random_jacobian(tmp_path, seed: int, k: int, n: int) -> tuple[str, np.ndarray]:
    jac = np.random.default_rng(seed).normal(size=(k, n))
    path = tmp_path / f"j{seed}.npy"
    np.save(path, jac)
    return str(path), jac


def _case(name: str, tmp_path, *extra: str):
    """(config assignments, shares) of a J case with feasible fixed shares."""
    if name == "force_moment":
        # moment target 0.5 N m: 5 N x 0.25 m x (s_B - s_A) = 0.5 -> each side 0.15 + 0.35 vs
        shares = [0.15, 0.15, 0.35, 0.35]
        return ("task.jacobian=force_moment", "task.targets=[20.0, 0.5]",
                f"shares.fixed={shares}", *extra), np.array(shares)
    path, jac = _random_jacobian(tmp_path, 11, 2, 5)
    shares = np.random.default_rng(12).dirichlet(np.ones(5))
    # 1_N is not in the rows of a random J: the targets the shares meet are y_t J s
    targets = (5.0 * jac @ shares).tolist()
    return (f"task.jacobian='{path}'", f"task.targets={targets}", f"shares.fixed={shares.tolist()}",
            NAMES5, COV5, *extra), shares


CASES = ["force_moment", "random"]


@pytest.mark.parametrize("case", CASES)
def test_each_task_variable_follows_its_desired_response(case, tmp_path):
    # As theorem 1: the continuous law's error is identically zero, the ZOH
    # loop's O(dt): halving dt halves it (2 % covers the O(dt^2) term, measured
    # for the average at 2.0075 and 2.0037 in tests/test_theorems.py).
    errors = []
    for rate in (500.0, 1000.0):
        assignments, _ = _case(case, tmp_path, "noise.enabled=false", "trial.duration_s=4",
                               f"trial.control_rate_hz={rate}", "task.moment_bandwidth_ratio=2")
        cfg = make_config(*assignments, preset=presets.preset("paper-zeta-wn"))
        law = law_params(cfg)
        trials = runner.run(cfg, ntrial=1, seed=1)
        task_vars = trials.estimate[0] @ law.rows.T  # (nstep, k)
        desired = np.stack([t.desired[:, 0] for t in law.tasks], axis=1)
        errors.append(np.abs(task_vars - desired).max(axis=0))
    assert np.all(errors[-1] > 0)  # not vacuous: each row has a target to reach
    assert_allclose(errors[0] / errors[1], 2.0, rtol=0.02)


@pytest.mark.parametrize("case", CASES)
def test_u_task_in_range_of_jt_and_u_cons_in_null_j_at_every_step(case, tmp_path):
    assignments, _ = _case(case, tmp_path, "trial.duration_s=1", "trial.control_rate_hz=500")
    cfg = make_config(*assignments)
    jac = cfg.task_jacobian()
    trials = runner.run(cfg, ntrial=2, seed=2)  # with noise: every direction is excited
    u_task, u_cons = trials.u_par, trials.u_perp
    proj = task_space.null_projector(jac)
    # Rounding: each command is a sum of ~(2N + k) terms of at most |u|, and
    # the projections sum N more: N (2N + k) eps |u| |J|, a margin of 8.
    n, k = jac.shape[1], jac.shape[0]
    tol = 8 * n * (2 * n + k) * np.finfo(float).eps * np.abs(trials.u).max() * np.abs(jac).max()
    assert_allclose(u_cons @ jac.T, 0.0, rtol=0, atol=tol)
    assert_allclose(u_task @ proj.T, 0.0, rtol=0, atol=tol)
    assert_allclose(u_task + u_cons, trials.u, rtol=0, atol=tol)
    assert np.abs(u_cons).max() > 1e3 * tol and np.abs(u_task).max() > 1e3 * tol


def _null_poles(cfg) -> float:
    """Slowest pole of x'' + eta mu x' + mu x = 0, mu the eigenvalues of P L P / N on null(J)."""
    law = law_params(cfg)
    proj = task_space.null_projector(law.jacobian)
    basis = np.linalg.svd(proj)[0][:, : law.nagent - law.ntask]  # orthonormal basis of null(J)
    mus = np.linalg.eigvalsh(basis.T @ law.consensus_laplacian @ basis / law.nagent)
    assert mus.min() > 0  # J 1 != 0: the consensus holds every direction of null(J)
    return max(np.roots([1.0, cfg.consensus.eta * mu, mu]).real.max() for mu in mus)


@pytest.mark.parametrize(("case", "graph"), [("force_moment", "complete"), ("random", "ring"),
                                             ("random", "complete")])
def test_disagreement_in_null_j_vanishes_at_the_shares(case, graph, tmp_path):
    assignments, shares = _case(case, tmp_path, "noise.enabled=false", "trial.duration_s=200",
                                "trial.control_rate_hz=100", f"consensus.graph={graph}")
    cfg = make_config(*assignments, preset=presets.preset("paper-zeta-wn"))
    law, y_t = law_params(cfg), cfg.task.target_force_n
    trials = runner.run(cfg, ntrial=1, seed=3)
    final = trials.force[0, -1]
    # feasible shares: the steady state y* = J^+ r_t + y_t P s is y_t s + c 1_N
    proj = task_space.null_projector(law.jacobian)
    steady = np.linalg.pinv(law.jacobian) @ law.targets + y_t * proj @ shares
    dev = steady - y_t * shares
    # an identity of the feasible set; pinv and the projector on O(1) entries round
    # to ~1e-15 relative of |steady| ~ 10 N: 1e-9 N leaves a factor 1e5
    assert_allclose(dev, dev.mean(), atol=1e-9)
    # The slowest null-space mode decays as e^{slow t} from |x(0)| <= |y*|, its
    # constant ~1.02 (tests/test_theorems.py), the 100 Hz steps move the pole
    # by ~2e-4 1/s (e^{0.04} over 200 s): a factor 2 covers both.
    slow = _null_poles(cfg)
    bound = 2 * 1.02 * np.abs(steady).max() * np.sqrt(cfg.nagent) * np.exp(slow * trials.t[-1])
    assert bound < 1e-6
    assert np.abs(proj @ (final - steady)).max() < bound
    # each target met: the task variables decay like the null-space mode bounded
    # above (the task loops are the faster ones), so within `bound` < 1e-6 of it
    assert_allclose(final @ law.jacobian.T, law.targets, atol=1e-6)


def test_a_jacobian_without_orthogonal_modes_takes_the_full_state_path(tmp_path):
    """No Laplacian modes: predict's full-state path, which needs unfiltered forces."""
    assignments, _ = _case("random", tmp_path, "trial.duration_s=1", "analysis.steady_s=[0.5, 1.0]",
                           "analysis.transient_s=[0.2, 0.5]")
    with pytest.raises(ConfigError, match="^analysis.filter_hz: predict's full-state") as err:
        predict(make_config(*assignments), ntrial=10)
    assert "\n" not in str(err.value)
    result = predict(make_config(*assignments, "analysis.filter_hz=0"), ntrial=10)
    assert "path" in result["exactness"] and result["ucm"]["across_trials"]["dv"] is not None


def test_between_person_covariance_sign_follows_how_tightly_the_moment_is_held():
    # Person A = a_index + a_middle, B = b_index + b_middle (equal arms): the
    # total is A + B, the moment (B - A) a. cov(A, B) = (var(A + B) - var(B - A)) / 4.
    # With the moment on the total's own response (ratio 1) both directions
    # have the same loop and i.i.d. noise, and feasible shares do not move
    # B - A: exactly 0. Held looser (ratio < 1) it varies more: negative;
    # tighter: positive. predict's exact expectation, per sample (across trials).
    a, b = np.array([1.0, 1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0, 1.0])
    covs = {}
    for ratio in (0.5, 1.0, 2.0):
        cfg = make_config("task.jacobian=force_moment", f"task.moment_bandwidth_ratio={ratio}",
                          "trial.duration_s=4", "analysis.steady_s=[2, 4]",
                          "analysis.transient_s=[1, 2]")
        cov = np.array(predict(cfg, ntrial=182)["covariances"]["across_trials"])
        covs[ratio] = a @ cov @ b
    scale = np.abs(covs[2.0])
    assert covs[0.5] < -0.1 * scale and covs[2.0] > 0
    assert abs(covs[1.0]) < 1e-9 * scale  # rounding of the modes' sums: ~1e-16 relative
