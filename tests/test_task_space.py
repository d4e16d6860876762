"""Task Jacobians: the named ones, the checks, the null-space projector; task.jacobian in config."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from controllers import task_space
from ipms_mj import config as cfg_mod
from ipms_mj import runner
from ipms_mj.theory import share_moments

ARMS_M = np.array([-0.25, -0.25, 0.25, 0.25])


def test_force_moment_rows_are_total_and_moment():
    forces_n = np.array([4.0, 6.0, 5.0, 5.0])
    total_n, moment_n_m = task_space.force_moment(ARMS_M) @ forces_n
    assert total_n == 20.0
    assert moment_n_m == pytest.approx(0.25 * (10.0 - 10.0))


@pytest.mark.parametrize("jac", [task_space.total(4), task_space.force_moment(ARMS_M),
                                 np.random.default_rng(0).normal(size=(3, 5))])
def test_null_projector_is_the_orthogonal_projector_onto_null_j(jac):
    proj = task_space.null_projector(jac)
    n = jac.shape[1]
    # Exact up to rounding of pinv on O(1) entries: 1e-12 is 1e4 ulps.
    np.testing.assert_allclose(proj @ proj, proj, atol=1e-12)
    np.testing.assert_allclose(proj, proj.T, atol=1e-12)
    np.testing.assert_allclose(jac @ proj, 0.0, atol=1e-12)
    assert np.linalg.matrix_rank(proj) == n - jac.shape[0]


@pytest.mark.parametrize(("jac", "words"), [
    (np.ones((2, 4)), "full row rank"),
    (np.ones((1, 3)), "one column per agent"),
    (np.ones((4, 4)), "1 <= k < 4"),
    (np.array([[1.0, np.nan, 1.0, 1.0]]), "finite"),
])
def test_defect_names_what_is_wrong(jac, words):
    assert words in task_space.defect(jac, 4)


def test_config_default_is_total_and_force_moment_uses_pad_positions():
    assert np.array_equal(cfg_mod.Config().task_jacobian(), np.ones((1, 4)))
    config = cfg_mod.from_dict({"task": {"jacobian": "force_moment"},
                                "apparatus": {"pad_positions_m": [-0.2, -0.25, 0.25, 0.2]}})
    np.testing.assert_array_equal(config.task_jacobian()[1], [-0.2, -0.25, 0.25, 0.2])


def test_config_reads_a_jacobian_file(tmp_path):
    jac = task_space.force_moment(ARMS_M)
    np.savetxt(tmp_path / "j.csv", jac, delimiter=",")
    np.save(tmp_path / "j.npy", jac)
    for name in ("j.csv", "j.npy"):
        config = cfg_mod.from_dict({"task": {"jacobian": str(tmp_path / name)}})
        np.testing.assert_array_equal(config.task_jacobian(), jac)


@pytest.mark.parametrize(("matrix", "words"), [
    (np.ones((2, 4)), "task.jacobian: must be full row rank 2"),
    (np.ones((1, 3)), "task.jacobian: must be a (k, 4) matrix"),
])
def test_config_refuses_a_bad_jacobian_in_one_line(tmp_path, matrix, words):
    path = tmp_path / "j.npy"
    np.save(path, matrix)
    with pytest.raises(cfg_mod.ConfigError, match=r"^" + words.replace("(", r"\(")
                       .replace(")", r"\)")) as err:
        cfg_mod.from_dict({"task": {"jacobian": str(path)}})
    assert "\n" not in str(err.value)


def test_config_refuses_an_unknown_name_and_force_moment_for_other_n():
    with pytest.raises(cfg_mod.ConfigError, match="task.jacobian: must be 'total' or"):
        cfg_mod.from_dict({"task": {"jacobian": "moment"}})
    with pytest.raises(cfg_mod.ConfigError, match="task.jacobian: .*4 pads"):
        cfg_mod.from_dict({"task": {"jacobian": "force_moment"},
                           "agents": {"names": ["a", "b", "c"]},
                           "shares": {"covariance": np.eye(3).tolist()}})


@pytest.mark.parametrize(("overrides", "words"), [
    ({"task": {"jacobian": "force_moment", "targets": [20.0, 6.0]}},
     "task.targets: must be targets that shares"),
    ({"task": {"jacobian": "force_moment", "targets": [20.0]}},
     "task.targets: must be 2 finite numbers"),
    ({"task": {"jacobian": "force_moment", "targets": [21.0, 0.0]}},
     "task.targets: must be 20.0 at row 0"),
    ({"task": {"jacobian": "force_moment"}, "shares": {"fixed": [0.35, 0.35, 0.15, 0.15]}},
     r"shares.fixed: must be shares consistent with task.targets within 0.001 \(the nearest "
     r"are \[0.25, 0.25, 0.25, 0.25\]\)"),
    ({"task": {"moment_bandwidth_ratio": 0.0}}, "task.moment_bandwidth_ratio: must be a finite"),
    ({"task": {"beam_kp_n_m_per_rad": -1.0}}, "task.beam_kp_n_m_per_rad: must be a finite"),
])
def test_config_refuses_infeasible_targets_and_shares_in_one_line(overrides, words):
    with pytest.raises(cfg_mod.ConfigError, match="^" + words) as err:
        cfg_mod.from_dict(overrides)
    assert "\n" not in str(err.value)


def test_fixed_shares_within_tolerance_are_projected_onto_the_feasible_set():
    config = cfg_mod.from_dict({"task": {"jacobian": "force_moment"},
                                "shares": {"fixed": [0.3, 0.2, 0.2, 0.3004]}})
    shares = runner.trial_inputs(config, 0, [0, 1])[0]
    arms = np.array(config.apparatus.pad_positions_m)
    # exact up to rounding of the O(1) projection: 1e-15 is a few ulps
    assert_allclose(shares @ arms, 0.0, atol=1e-15)
    assert_allclose(shares.sum(axis=1), 1.0, rtol=1e-15)


def test_sampled_shares_are_feasible_and_the_total_sampler_is_unchanged():
    total = cfg_mod.Config()
    moment = cfg_mod.from_dict({"task": {"jacobian": "force_moment"}})
    assert total.share_constraints() is None
    s_total = runner.trial_inputs(total, 4, range(50))[0]
    s_moment = runner.trial_inputs(moment, 4, range(50))[0]
    arms = np.array(moment.apparatus.pad_positions_m)
    assert_allclose(s_moment @ arms, 0.0, atol=1e-15)  # each side carries half
    assert_allclose(s_moment[:, :2].sum(axis=1), 0.5, atol=1e-15)
    assert np.all((s_moment >= 0) & (s_moment <= 1))
    # the C_m-metric projection of the same draw: the within-person split stays random
    assert np.std(s_moment[:, 0] - s_moment[:, 1]) > 0.1
    assert np.abs(s_total @ arms).max() > 0.05  # the total law's shares are not projected
    # the theory's share sample follows the sampler (mean: each side a half)
    moments = share_moments.share_moments(moment)
    assert_allclose(moments.mean[:2].sum(), 0.5, atol=1e-12)
    assert_allclose(arms @ moments.cov @ arms, 0.0, atol=1e-15)
