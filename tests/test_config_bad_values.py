"""Every config key, given a value of the wrong type, shape or range: accepted, or one
ConfigError naming the key; never another exception (issue 20)."""

from __future__ import annotations

import contextlib
import dataclasses
import re
import signal

import numpy as np
import pytest
from conftest import make_config
from hypothesis import given, settings
from hypothesis import strategies as st

import ipms_mj
from ipms_mj import cli
from ipms_mj import config as config_mod
from ipms_mj.analysis import AnalysisError
from ipms_mj.analysis.signals import lowpass
from ipms_mj.plants import apparatus

KEYS = [f"{section.name}.{field.name}" for section in dataclasses.fields(config_mod.Config)
        for field in dataclasses.fields(getattr(config_mod.Config(), section.name))]
"""Every key of ``config show``, read off the Config dataclass (a new key is covered)."""

FIXED_BAD = ('"x"', "true", "[]", "[[]]", "[1, 2, 3]", "[[1, 2], [3]]", "[[[1]]]", '[["a"]]',
             "0", "-1", "nan", "inf", "-inf", "1e308", "1e-300")
"""The 14 values of issue 20 (wrong type, shape or range) and a tiny one, as --set text."""

SHORT = ("trial.duration_s=1", "trial.control_rate_hz=200", "analysis.steady_s=[0.5,1]",
         "analysis.transient_s=[0.2,0.5]")
"""A base on which the law is cheap to build (201 steps)."""


def names_the_key(message: str, key: str) -> bool:
    """Whether `message` names `key`: as ``section.name``, or as ``name`` in a message of its
    section (a cross-field check such as the apparatus's stability names its inputs bare)."""
    section, name = key.split(".")
    return key in message or (message.startswith(f"{section}.")
                              and re.search(rf"\b{re.escape(name)}\b", message) is not None)


def check_one(key: str, overrides: dict, base: config_mod.Config | None) -> None:
    """`overrides` on `base`: a Config whose pre-run checks pass, or a ConfigError naming `key`.

    On the short base an accepted config also builds its law (its Riccati equations and gains).
    """
    try:
        cfg = config_mod.from_dict(overrides, base)
        cfg.check_analysis()
        if base is not None:
            config_mod.law_params(cfg)
    except config_mod.ConfigError as err:
        message = str(err)
        assert "\n" not in message, message
        assert names_the_key(message, key), f"{key}: {message}"
        return
    assert isinstance(cfg, config_mod.Config)


def test_the_keys_are_those_config_show_prints():
    shown = config_mod.Config().to_dict()  # what `config show` writes as TOML
    assert KEYS == [f"{section}.{key}" for section, values in shown.items() for key in values]


@pytest.mark.parametrize("key", KEYS)
def test_fixed_bad_values_of_every_key_are_accepted_or_named(key):
    short = make_config(*SHORT)
    for text in FIXED_BAD:
        for base in (None, short):
            check_one(key, config_mod.parse_set([f"{key}={text}"]), base)


_NUMBERS = st.one_of(st.floats(), st.integers(-10**6, 10**6),
                     st.sampled_from([0, -1, 1e308, -1e308, 5e-324, 1e-300]))
_SCALARS = st.one_of(_NUMBERS, st.booleans(), st.text(max_size=4))
_SQUARE = st.integers(1, 4).flatmap(
    lambda n: st.lists(st.lists(_NUMBERS, min_size=n, max_size=n), min_size=n, max_size=n))
_VALUES = st.one_of(_SCALARS, _SQUARE,
                    st.recursive(_SCALARS, lambda inner: st.lists(inner, max_size=4),
                                 max_leaves=12))


@settings(max_examples=300, deadline=None)
@given(key=st.sampled_from(KEYS), value=_VALUES, through_set=st.booleans())
def test_drawn_values_of_every_key_are_accepted_or_named(key, value, through_set):
    section, name = key.split(".")
    overrides = (config_mod.parse_set([f"{key}={config_mod.toml_value(value)}"]) if through_set
                 else {section: {name: value}})
    check_one(key, overrides, make_config(*SHORT))


CLI_BAD = ["task.a_d=[1,2,3]", "agents.names=[[1]]", "task.b_d=[[1,2],[3]]",
           "consensus.adjacency=[[[1]]]", "apparatus.pad_positions_m=[[1,2],[3]]",
           "trial.duration_s=1e308", "trial.control_rate_hz=1e308", "noise.process_var=1e308",
           "task.target_force_n=-1", "task.q_task=[[1e308,0],[0,1e308]]"]


@pytest.mark.parametrize("assignment", CLI_BAD)
def test_bad_set_values_exit_2_with_one_line(assignment, tmp_path, capsys):
    argv = ["simulate", "--plant", "ideal", "--no-rrd", "--out", str(tmp_path / "run"),
            "--set", assignment]
    assert cli.main(argv) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert names_the_key(err.removeprefix("ipms-mj simulate: error: "),
                         assignment.partition("=")[0]), err
    assert not (tmp_path / "run").exists()  # refused before any work


@contextlib.contextmanager
def within_seconds(seconds: int):
    """Fail (instead of hanging) if the block takes longer than `seconds` s."""
    def stop(signum, frame):
        raise AssertionError(f"still running after {seconds} s")
    previous = signal.signal(signal.SIGALRM, stop)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def test_run_refuses_a_huge_control_rate_promptly():
    # 1 s at 1e308 Hz is a whole number of steps (1e308): before, accepted and run forever.
    with within_seconds(20), pytest.raises(config_mod.ConfigError,
                                           match=r"trial\.control_rate_hz"):
        ipms_mj.run(make_config("trial.duration_s=1", "trial.control_rate_hz=1e308"))


def test_a_timestep_of_too_many_physics_steps_is_refused():
    # 1e-300 s divides 1 ms "exactly" (5e296 steps): before, accepted and an OverflowError later.
    with pytest.raises(config_mod.ConfigError, match=r"apparatus\.timestep_s: must divide .* "
                       r"into at most 10000 physics steps"):
        apparatus.substeps(0.001, 1e-300)


def test_a_contact_loss_longer_than_the_trial_never_ends_it():
    # Before: int(ceil(1e308 / dt)) overflowed while the plant was built.
    cfg = make_config(*SHORT, "apparatus.max_contact_loss_s=1e308")
    trials = ipms_mj.run(cfg, plant=ipms_mj.Plant.APPARATUS)
    assert not trials.failed.any()


def test_a_cutoff_too_low_for_float64_is_refused():
    # Before: 1e-7 Hz at 200 Hz (1e-9 of fs/2) designed a filter that sosfiltfilt could not
    # start (numpy.linalg.LinAlgError: Singular matrix).
    force = np.ones((1, 50, 4))
    with pytest.raises(AnalysisError, match="cut-off must be >= 1e-06 fs/2 = 0.0001 Hz"):
        lowpass(force, 200.0, cutoff_hz=1e-7)


def test_a_huge_contact_damping_is_refused_as_unstable():
    # Before: sqrt(zeta^2 + 1) overflowed to inf, the limit was inf, the config accepted, and
    # MuJoCo's state blew up in the first step (the trial failed after the run had begun).
    with pytest.raises(config_mod.ConfigError, match=r"apparatus\.timestep_s: must be in \(0, "
                       r"2e-310\] s for contact_stiffness_n_per_m=5000\.0, "
                       r"contact_damping_n_s_per_m=1e\+308"):
        make_config("apparatus.contact_damping_n_s_per_m=1e308")
