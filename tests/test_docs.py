"""The front door: README's commands, the generated config reference, the API example."""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import ipms_mj
from ipms_mj import cli
from ipms_mj.config import docgen

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()
SETUP_RUN = "sh scripts/setup.sh && .venv/bin/ipms-mj simulate"
SETUP_TEST = "sh scripts/setup.sh && .venv/bin/python -m pytest"
PREFIX = ".venv/bin/ipms-mj "


def _commands(text: str) -> list[list[str]]:
    """The ``ipms-mj`` command lines of the ``sh`` blocks of a Markdown text, as argv lists."""
    out = []
    for block in re.findall(r"```sh\n(.*?)```", text, re.S):
        for line in block.splitlines():
            if line.startswith(PREFIX):
                words = shlex.split(line[len(PREFIX):], comments=True)
                out.append(words[:words.index(">")] if ">" in words else words)
    return out


def test_readme_is_a_front_page_with_the_ci_commands():
    assert len(README.encode()) < 8000
    lines = README.splitlines()
    assert SETUP_RUN in lines and SETUP_TEST in lines
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()
    assert ci[-1] == SETUP_TEST  # CI runs exactly the README's test command
    assert (ROOT / "scripts" / "setup.sh").is_file()
    words = " ".join(README.split())
    assert "Modeling Human-Human Collaboration" in words and "126(5):1698" in words
    for target in re.findall(r"\]\(((?:docs|models)/[^)#]+)\)", README):
        assert (ROOT / target).is_file(), target


def test_every_documented_command_parses():
    parser = cli.build_parser()
    docs = [README, *(p.read_text() for p in sorted((ROOT / "docs").glob("*.md")))]
    commands = [argv for text in docs for argv in _commands(text)]
    assert len(_commands(README)) >= 5
    for argv in commands:
        parser.parse_args(argv)  # SystemExit (exit 2) on a stale option


def test_readme_worked_example_runs(tmp_path, monkeypatch, capsys):
    # The ideal-plant commands, shortened (the last --trials and --set win) to 1 s at 200 Hz.
    monkeypatch.chdir(tmp_path)
    short = ["--set", "trial.duration_s=1", "trial.control_rate_hz=200",
             "analysis.steady_s=[0.5,1]", "analysis.transient_s=[0.2,0.5]"]
    commands = _commands(README)
    show = next(argv for argv in commands if argv[:2] == ["config", "show"])
    capsys.readouterr()
    assert cli.main(show) == 0
    Path("rep.toml").write_text(capsys.readouterr().out)
    batch = next(argv for argv in commands if argv[0] == "batch" and "--plant" not in argv)
    assert cli.main([*batch, "--trials", "2", *short]) == 0
    analyze = next(argv for argv in commands if argv[0] == "analyze")
    assert cli.main([*analyze, "--window-steady", "0.5", "1", "--window-transient",
                     "0.2", "0.5"]) == 0
    simulate = next(argv for argv in commands if argv[0] == "simulate")
    assert cli.main([*simulate, "--plant", "ideal", "--no-rrd", *short]) == 0


def test_config_reference_is_generated():
    assert (ROOT / "docs" / "config.md").read_text() == docgen.config_reference(), (
        "docs/config.md is stale: run python -m ipms_mj.config.docgen")


def test_every_config_field_has_a_doc():
    for name, cls in docgen.sections().items():
        docs = docgen.field_docs(cls)
        assert [f.name for f in dataclasses.fields(cls)] == list(docs), name
        assert all(len(text) > 10 for text in docs.values()), name


def test_field_docs_reads_continuation_lines_and_stops_at_the_next_section():
    class Example:
        """Summary.

        Attributes:
            first: one line
                and its continuation.

            second: another.

        Raises:
            ValueError: not a field.
        """

    assert docgen.field_docs(Example) == {"first": "one line and its continuation.",
                                          "second": "another."}


def test_api_example_runs_and_equals_the_cli(tmp_path, monkeypatch, capsys):
    text = (ROOT / "docs" / "api.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 1 and 8 <= len(blocks[0].strip().splitlines()) <= 15
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    exec(compile(blocks[0], "docs/api.md", "exec"), namespace)  # noqa: S102 (the doc's example)
    assert namespace["summary"]["n_trials"] == 5 and "RMSE" in capsys.readouterr().out
    # The page says the arrays equal the CLI's: check it on the command it names.
    command = re.search(r"This is `ipms-mj (batch .*?)` without", text, re.S).group(1)
    assert cli.main([*shlex.split(command), "--out", "cli"]) == 0
    run = ipms_mj.load_trials("cli")  # the batch's trials.zarr
    with np.load("trials.npz") as api:
        for name in ("force", "measured", "u", "shares"):
            np.testing.assert_array_equal(api[name], getattr(run, name))


def test_public_names_resolve_and_import_is_light():
    for name in ipms_mj.__all__:
        assert getattr(ipms_mj, name) is not None, name
    with pytest.raises(AttributeError):
        ipms_mj.nonexistent  # noqa: B018
    code = "import sys, ipms_mj; sys.exit('mujoco' in sys.modules or 'numba' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0


def _first_column_names(text: str, header: str) -> set[str]:
    """The names in backticks in the first column of the Markdown table headed ``| header |``.

    A cell's name is the first identifier of each backticked span (`preset(name)`
    gives ``preset``, `fit-trial DATA --trial K` gives ``fit-trial``).
    """
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(f"| {header} |"))
    names = set()
    for line in itertools.takewhile(lambda row: row.startswith("|"), lines[start + 2:]):
        cell = line.split("|")[1]
        names.update(re.match(r"[\w-]*", span).group() for span in re.findall(r"`([^`]+)`", cell))
    return names


def test_api_table_names_every_public_name():
    names = _first_column_names((ROOT / "docs" / "api.md").read_text(), "name")
    assert set(ipms_mj.__all__) <= names, sorted(set(ipms_mj.__all__) - names)


def test_cli_table_names_every_command():
    commands = next(action.choices for action in cli.build_parser()._actions
                    if isinstance(action, argparse._SubParsersAction))
    names = _first_column_names((ROOT / "docs" / "cli.md").read_text(), "command")
    assert set(commands) <= names, sorted(set(commands) - names)
