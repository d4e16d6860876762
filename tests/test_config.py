"""Config: validation messages, TOML round trip, presets, --set."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import make_config

from ipms_mj import config as config_mod
from ipms_mj.analysis import AnalysisError, AnalysisSettings
from ipms_mj.config import presets

BAD = [
    ("consensus.eta=0", "consensus.eta: must be a finite number > 0, got 0.0"),
    ("consensus.eta=-1", "consensus.eta: must be a finite number > 0, got -1.0"),
    ("noise.process_var=-0.1", "noise.process_var: must be a finite number >= 0"),
    ("noise.measurement_var=0", "noise.measurement_var: must be a finite number > 0"),
    ("shares.covariance=[[1,0.5,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]", "shares.covariance: must "
     "be symmetric"),
    ("shares.covariance=[[1,2,0,0],[2,1,0,0],[0,0,1,0],[0,0,0,1]]",
     "shares.covariance: must be positive definite (smallest eigenvalue -1)"),
    ("task.q_task=[[1,0],[0,0]]", "task.q_task: must be positive definite"),
    ("shares.fixed=[0.5,0.5,0.2,0.1]", "shares.fixed: must be shares summing to 1"),
    ("shares.fixed=[0.5,0.5]", "shares.fixed: must be 4 shares"),
    ("shares.fixed=[1.5,-0.5,0,0]", "shares.fixed: must be shares each in [0, 1], got [1.5"),
    ("trial.duration_s=0.0001", "trial.duration_s: must be >= one control step (0.001 s)"),
    ("trial.control_rate_hz=0", "trial.control_rate_hz: must be a finite number > 0, got 0.0"),
    ("noise.bogus=1", "noise.bogus: unknown key; noise has enabled"),
    ("bogus.key=1", "bogus: unknown section"),
    ("consensus.graph=ringo", "consensus.graph: must be one of 'complete'"),
    ("consensus.eta=fast", "consensus.eta: must be of type float"),
    ("task.a_d=[[0,1],[82,13.04]]", "task.a_d: must be Hurwitz"),
    ("task.zeta=0", "task.zeta: must be a finite number > 0, got 0.0"),
    ("estimation.p0=[[1,0],[0,-1]]", "estimation.p0: must be positive semi-definite"),
]


@pytest.mark.parametrize(("assignment", "message"), BAD)
def test_bad_values_name_the_key_and_the_range(assignment, message):
    with pytest.raises(config_mod.ConfigError) as err:
        make_config(assignment)
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_disconnected_adjacency_is_rejected():
    adj = "[[0,1,0,0],[1,0,0,0],[0,0,0,1],[0,0,1,0]]"
    with pytest.raises(config_mod.ConfigError, match="consensus.adjacency: must be a connected"):
        make_config("consensus.graph=adjacency", f"consensus.adjacency={adj}")


def test_adjacency_graph_is_used():
    adj = [[0, 1, 0, 1], [1, 0, 1, 0], [0, 1, 0, 1], [1, 0, 1, 0]]
    cfg = make_config("consensus.graph=adjacency", f"consensus.adjacency={adj}")
    np.testing.assert_array_equal(cfg.adjacency(), adj)


@pytest.mark.parametrize("name", list(presets.PRESETS))
def test_toml_round_trip(name):
    cfg = presets.preset(name)
    assert config_mod.from_toml(cfg.to_toml()) == cfg


def test_presets_follow_model_md():
    assert presets.preset("paper").task.desired_matrices()[0][1, 0] == -82.0
    a_d, b_d = presets.preset("paper-zeta-wn").task.desired_matrices()
    np.testing.assert_allclose(a_d, [[0, 1], [-9.32**2, -2 * 0.72 * 9.32]])
    np.testing.assert_allclose(b_d, [0, 9.32**2])
    rep = presets.preset("representative-trial")
    assert rep.consensus.eta == 6.0 and rep.shares.fixed == (0.2562, 0.2458, 0.2118, 0.2861)
    with pytest.raises(config_mod.ConfigError, match="--preset: must be one of"):
        presets.preset("nope")


def test_required_set_keys_exist():
    cfg = make_config("consensus.eta=6", "noise.process_var=0.1", "noise.measurement_var=2",
                      "task.target_force_n=4", "trial.duration_s=10",
                      "shares.fixed=[0.25,0.25,0.25,0.25]")
    assert cfg.consensus.eta == 6.0 and cfg.trial.duration_s == 10.0


def test_set_parsing_errors():
    with pytest.raises(config_mod.ConfigError, match="expected section.key=value"):
        config_mod.parse_set(["eta=6"])
    assert config_mod.parse_set(["consensus.graph=ring"]) == {"consensus": {"graph": "ring"}}


def test_bad_toml_names_the_file(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text("[consensus\neta = 1")
    with pytest.raises(config_mod.ConfigError, match=str(path)):
        config_mod.load(path)
    with pytest.raises(config_mod.ConfigError, match="cannot read"):
        config_mod.load(tmp_path / "missing.toml")


def test_one_error_style_bare_field_alone_section_in_a_config():
    """A settings type used alone names the bare field; composed in a config, section.field."""
    with pytest.raises(config_mod.ConfigError) as alone:
        config_mod.ApparatusParams(finger_mass_kg=0.0)
    assert str(alone.value) == "finger_mass_kg must be in (0, inf), got 0.0"
    with pytest.raises(config_mod.ConfigError) as composed:
        make_config("apparatus.finger_mass_kg=0")
    assert str(composed.value) == "apparatus.finger_mass_kg: must be in (0, inf), got 0.0"
    assert (composed.value.section, composed.value.key, composed.value.got) == (
        "apparatus", "finger_mass_kg", 0.0)
    with pytest.raises(AnalysisError, match=r"^team_output must be one of \['average', 'sum'\]"):
        AnalysisSettings(team_output="mean")
