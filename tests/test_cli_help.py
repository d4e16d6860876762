"""``ipms-mj --help`` and every ``CMD --help`` stay light; the parser's copied values stay true."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from ipms_mj import config as config_mod
from ipms_mj import store, trials
from ipms_mj.analysis import AnalysisConfig, AnalysisSettings, TeamOutput, csvdata
from ipms_mj.cli import defaults, parser
from ipms_mj.config import presets
from ipms_mj.figures import batch as batch_figure
from ipms_mj.fit import params as fit_params
from ipms_mj.plants.params import Condition
from ipms_mj.runner import Plant

HEAVY = ("numba", "mujoco", "matplotlib", "zarr", "dask", "scipy", "numpy", "rerun")
"""Packages a help must not import: each costs 0.1-1 s (numpy 0.1 s here idle, 0.3 s
under load; the rest together about 2 s), against the 0.5 s a help may take."""

HELPS = """
import json, sys
from ipms_mj import cli

heavy = {heavy!r}
loaded = {{}}
for argv in {argvs!r}:
    try:
        cli.main([*argv, "--help"])
    except SystemExit as stop:
        assert stop.code == 0, (argv, stop.code)
    new = sorted(m for m in sys.modules if m.split(".")[0] in heavy
                 and not any(m in seen for seen in loaded.values()))
    loaded[" ".join(argv) or "(none)"] = new
print(json.dumps(loaded))
"""


def _commands() -> list[list[str]]:
    """Every command line whose help is asked: none, each command, ``config show``."""
    sub = next(a for a in parser.build_parser()._actions if a.dest == "command")
    return [[], *([name] for name in sub.choices), ["config", "show"]]


def test_every_help_imports_no_heavy_package():
    code = HELPS.format(heavy=HEAVY, argvs=_commands())
    result = subprocess.run([sys.executable, "-c", code], check=False, capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stderr
    loaded = json.loads(result.stdout.splitlines()[-1])
    assert len(loaded) == len(_commands()) >= 13  # the help itself ran for each
    assert {argv: mods for argv, mods in loaded.items() if mods} == {}


COPIES = {
    "PRESETS": tuple(presets.PRESETS),
    "DEFAULT_PRESET": presets.DEFAULT_PRESET,
    "CONDITIONS": tuple(c.value for c in Condition),
    "PLANTS": tuple(p.value for p in Plant),
    "ZARR_NAME": store.ZARR_NAME,
    "NPZ_NAME": store.NPZ_NAME,
    "DTYPES": tuple(store.DTYPES),
    "AGENT_SIGNALS": tuple(trials.AGENT_SIGNALS),
    "TEAM_OUTPUTS": tuple(t.value for t in TeamOutput),
    "TEAM_OUTPUT": AnalysisConfig().team_output.value,
    "STEADY_S": tuple(AnalysisConfig().steady_s),
    "TRANSIENT_S": tuple(AnalysisConfig().transient_s),
    "FILTER_HZ": AnalysisConfig().filter_hz,
    "OUTLIER_FORCE_N": AnalysisConfig().outlier_force_n,
    "STEP_WINDOW_S": tuple(AnalysisSettings().step_window),
    "TARGET_FORCE_N": config_mod.TaskConfig().target_force_n,
    "LAB_AGENTS": len(config_mod.AgentsConfig().names),
    "TIME_SPELLINGS": tuple(csvdata.TIME_SPELLINGS),
    "TRIAL_SPELLINGS": tuple(csvdata.TRIAL_SPELLINGS),
    "BATCH_SIZE_PX": tuple(batch_figure.BATCH_SIZE_PX),
    "FIT_PARAMS": tuple(fit_params.CHOICES),
    "FIT_DEFAULT": tuple(fit_params.DEFAULT),
}
"""Each copy in `ipms_mj.cli.defaults`, as its owner has it."""


def test_every_copied_value_is_its_owners():
    copied = {name for name in vars(defaults) if name.isupper()}
    assert copied == set(COPIES)  # a new copy gets its owner here
    assert {name: getattr(defaults, name) for name in COPIES} == COPIES


@pytest.mark.parametrize(("argv", "plant"), [
    (["simulate"], Plant.APPARATUS), (["batch"], Plant.IDEAL),
    (["batch", "--plant", "apparatus"], Plant.APPARATUS)])
def test_plant_is_parsed_into_the_runners_enum(argv, plant):
    assert parser.build_parser().parse_args(argv).plant is plant


def test_a_bad_plant_is_one_line_and_exit_2(capsys):
    with pytest.raises(SystemExit) as stop:
        parser.build_parser().parse_args(["batch", "--plant", "ideel"])
    assert stop.value.code == 2
    assert capsys.readouterr().err.splitlines()[-1] == (
        "ipms-mj batch: error: argument --plant: invalid choice: 'ideel' "
        "(choose from 'ideal', 'apparatus')")
