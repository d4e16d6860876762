"""The front door: every shell block of the README and docs/ runs, the tables of public
names are complete, the config reference is generated, the API example runs."""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import datetime
import io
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
PAGES = ["README.md", *(f"docs/{p.name}" for p in sorted((ROOT / "docs").glob("*.md")))]
PREFIXES = (".venv/bin/ipms-mj ", "ipms-mj ")
NOTES = sorted((ROOT / "docs" / "notes").glob("*.md"))
PAGE_BYTES = 12 * 1024
"""A reference page's limit (docs/config.md, generated, aside); dated studies go to docs/notes/."""

# Shell blocks. Every ```sh block of README.md and docs/*.md is run by
# test_shell_line_runs, line by line in page order, in one temporary directory
# per page (with the inputs its commands name, _INPUTS), each ipms-mj line
# through cli.main and shortened (_shortened). A block that cannot run cheaply
# (a viewer, a second machine, setup.sh) has, on the line right before its fence,
#     <!-- illustrative: why -->
# and is only parsed (test_every_documented_command_parses).
_BLOCK = re.compile(r"^(?:<!-- illustrative: (?P<why>.*?) -->\n)?```sh\n(?P<body>.*?)^```",
                    re.M | re.S)
SHORT = ["--set", "trial.duration_s=1", "trial.control_rate_hz=200",
         "analysis.steady_s=[0.5,1]", "analysis.transient_s=[0.2,0.5]"]
"""1 s at 200 Hz, windows inside it: what every simulating command gets appended."""


@dataclasses.dataclass(frozen=True)
class ShellLine:
    """A command line of a ``sh`` block: page, line number, text, and why it is not run."""

    page: str
    lineno: int
    text: str
    illustrative: str | None


def _shell_lines(page: str) -> list[ShellLine]:
    """The lines of the ``sh`` blocks of a page, blank lines and comments left out."""
    text = (ROOT / page).read_text()
    out = []
    for block in _BLOCK.finditer(text):
        first = text.count("\n", 0, block.start("body")) + 1
        out += [ShellLine(page, first + k, line, block.group("why"))
                for k, line in enumerate(block.group("body").splitlines())
                if line.strip() and not line.lstrip().startswith("#")]
    return out


def _argv(line: str) -> tuple[list[str], str | None] | None:
    """An ``ipms-mj`` line's argv and the file its stdout goes to (``> FILE``); None if another."""
    prefix = next((p for p in PREFIXES if line.startswith(p)), None)
    if prefix is None:
        return None
    words = shlex.split(line[len(prefix):], comments=True)
    words = words[:-1] if words[-1:] == ["&"] else words
    if ">" in words:
        return words[:words.index(">")], words[words.index(">") + 1]
    return words, None


def _commands(page: str) -> list[list[str]]:
    """The ``ipms-mj`` command lines of the ``sh`` blocks of a page, as argv lists."""
    return [found[0] for line in _shell_lines(page) if (found := _argv(line.text))]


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
    commands = [argv for page in PAGES for argv in _commands(page)]
    assert len(_commands("README.md")) >= 5
    for argv in commands:
        parser.parse_args(argv)  # SystemExit (exit 2) on a stale option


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


def _ipms(argv: list[str], stdout_to: str | None = None) -> int:
    """``ipms-mj ARGV`` in-process; its stdout written to `stdout_to` if given."""
    if stdout_to is None:
        return cli.main(argv)
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = cli.main(argv)
    Path(stdout_to).write_text(out.getvalue())
    return code


def _shortened(argv: list[str]) -> list[str]:
    """`argv` made cheap by options appended (the last --set, --trials, window ... wins)."""
    command, extra = argv[0], []
    if command in ("simulate", "batch", "compare", "sweep", "reproduce", "predict"):
        extra += SHORT
    if command in ("batch", "compare", "sweep", "reproduce"):  # 2, or enough to record
        recorded = argv[argv.index("--rrd-trials") + 1:] if "--rrd-trials" in argv else []
        recorded = [int(k) for k in itertools.takewhile(str.isdigit, recorded)]
        extra += ["--trials", str(max([1, *recorded]) + 1)]
    if command == "analyze":
        extra += ["--window-steady", "0.5", "1", "--window-transient", "0.2", "0.5"]
    if command == "fit-trial":
        extra += ["--repeats", "2", "--per-repeat", "1", "--window", "0", "1"]
    if command == "fit":
        extra += ["--window-steady", "1", "2", "--window-step", "0", "0.5"]
        # A C_m fit costs ~25 s a fit here (the share sampler at each model evaluation):
        # one fit, no refits (tests/test_fit_study.py covers the bootstrap).
        refits = "0" if any("shares.covariance" in word for word in argv) else "2"
        extra += ["--bootstrap", refits] if "--bootstrap" in argv else []
    return [*argv, *extra]


def _lab_data_inputs(text: str) -> None:
    """docs/lab-data.md's inputs: the README's runs/ring (shortened), lab.csv, its moment.csv."""
    assert _ipms(["batch", "--out", "runs/ring", *SHORT, "--trials", "2"]) == 0
    assert _ipms(["export", "runs/ring", "--to", "csv", "--out", "lab.csv"]) == 0
    Path("moment.csv").write_text(re.search(r"`moment.csv` is\n\n```\n(.*?)```", text,
                                            re.S).group(1))


def _fit_inputs(text: str) -> None:  # noqa: ARG001 (the page's text, unused here)
    """docs/fit.md's runs/batch: 20 trials (a fit of 12 parameters needs 13) of 2 s at 100 Hz."""
    assert _ipms(["batch", "--trials", "20", "--set", "trial.duration_s=2",
                  "trial.control_rate_hz=100", "analysis.steady_s=[1,2]",
                  "analysis.transient_s=[0.2,1]"]) == 0


_INPUTS = {"docs/lab-data.md": _lab_data_inputs, "docs/fit.md": _fit_inputs}
_RUN = [line for page in PAGES for line in _shell_lines(page) if line.illustrative is None]


def test_command_lines_stand_in_sh_blocks_only():
    # A bare or other fence with ipms-mj lines is neither run nor marked (docs/scaling.md had two).
    fence = re.compile(r"^```(?P<info>[^\n]*)\n(?P<body>.*?)^```", re.M | re.S)
    for page in PAGES:
        for block in fence.finditer((ROOT / page).read_text()):
            if block.group("info").strip() != "sh":
                commands = [line for line in block.group("body").splitlines()
                            if line.startswith(PREFIXES)]
                assert not commands, f"{page}: {commands[0]!r} outside an sh block"


def test_shell_blocks_are_runnable_or_illustrative():
    assert len(_RUN) >= 20 and sum(line.page == "README.md" for line in _RUN) >= 6
    for line in _RUN:
        assert _argv(line.text), (f"{line.page}:{line.lineno}: {line.text!r} is not an ipms-mj "
                                  "command: mark its block <!-- illustrative: why -->")
    for page in PAGES:
        for line in _shell_lines(page):
            assert line.illustrative != "", f"{page}:{line.lineno}: illustrative needs a reason"


@pytest.fixture(scope="module")
def page_dirs(tmp_path_factory):
    """Each page's working directory, with its inputs, and the line numbers already run there."""
    made: dict[str, tuple[Path, set[int]]] = {}

    def page_dir(page: str) -> tuple[Path, set[int]]:
        if page not in made:
            made[page] = (tmp_path_factory.mktemp(Path(page).stem), set())
            with contextlib.chdir(made[page][0]):
                _INPUTS.get(page, lambda text: None)((ROOT / page).read_text())
        return made[page]

    return page_dir


@pytest.mark.parametrize("line", [pytest.param(line, id=f"{line.page}:{line.lineno}")
                                  for line in _RUN])
def test_shell_line_runs(line, page_dirs, monkeypatch):
    directory, done = page_dirs(line.page)
    monkeypatch.chdir(directory)
    earlier = [e for e in _RUN if e.page == line.page and e.lineno < line.lineno]
    for before in earlier:  # what this line reads (already run, unless selected alone)
        if before.lineno not in done:
            argv, stdout_to = _argv(before.text)
            assert _ipms(_shortened(argv), stdout_to) == 0, f"{before.page}:{before.lineno}"
            done.add(before.lineno)
    argv, stdout_to = _argv(line.text)
    done.add(line.lineno)
    assert _ipms(_shortened(argv), stdout_to) == 0


# Reference pages and notes. A reference page says what a thing is and how to use it
# (at most PAGE_BYTES); a dated measurement or study is a note in docs/notes/, named
# YYYY-MM-DD-topic.md by the day it was made, linked from the page it supports. Links
# between them must resolve, anchors included.
_FENCE = re.compile(r"^```.*?^```", re.M | re.S)
_LINK = re.compile(r"\]\(([^)\s]+)\)")


def _prose(path: Path) -> str:
    """The Markdown of `path` without its fenced code blocks."""
    return _FENCE.sub("", path.read_text())


def _anchors(path: Path) -> set[str]:
    """The anchors GitHub gives the headings of `path` (a repeated one numbered -1, -2, ...)."""
    anchors, counts = set(), {}
    for heading in re.findall(r"^#{1,6} (.+)$", _prose(path), re.M):
        slug = re.sub(r"[^\w\- ]", "", heading.strip().lower()).replace(" ", "-")
        anchors.add(f"{slug}-{counts[slug]}" if slug in counts else slug)
        counts[slug] = counts.get(slug, 0) + 1
    return anchors


def _links(path: Path) -> list[tuple[Path, str]]:
    """The relative links of `path` as (file, anchor); external and mail links left out."""
    out = []
    for target in _LINK.findall(_prose(path)):
        if re.match(r"[a-z]+:", target):
            continue
        name, _, anchor = target.partition("#")
        out.append(((path.parent / name).resolve() if name else path, anchor))
    return out


def test_anchors_follow_githubs_slugs():
    page = ROOT / "docs" / "lab-data.md"
    assert {"1-input", "14-on-the-command-line-ipms-mj-analyze"} <= _anchors(page)


def test_reference_pages_are_short():
    sizes = {page: len((ROOT / page).read_bytes()) for page in PAGES}
    long = {page: size for page, size in sizes.items()
            if page not in ("README.md", "docs/config.md") and size > PAGE_BYTES}
    assert not long, f"over {PAGE_BYTES} bytes (move dated studies to docs/notes/): {long}"
    assert sizes["README.md"] < 8000


def test_notes_are_dated_and_linked_from_a_reference_page():
    assert NOTES, "docs/notes/ holds the dated studies"
    linked = {file for page in PAGES for file, _ in _links(ROOT / page)}
    for note in NOTES:
        date = re.match(r"(\d{4}-\d{2}-\d{2})-[a-z0-9][a-z0-9-]*\.md$", note.name)
        assert date, f"{note.name}: a note is named YYYY-MM-DD-topic.md"
        datetime.date.fromisoformat(date.group(1))  # ValueError on a date that does not exist
        assert note in linked, f"{note.name} is linked from no page of {PAGES}"


def test_relative_links_and_their_anchors_resolve():
    broken = [f"{page.relative_to(ROOT)} -> {file.relative_to(ROOT)}#{anchor}"
              for page in [ROOT / p for p in PAGES] + NOTES for file, anchor in _links(page)
              if not file.exists() or (anchor and file.suffix == ".md"
                                       and anchor not in _anchors(file))]
    assert not broken, broken


def test_docs_pages_named_in_code_exist():
    """A page (and anchor) the code, tests or scripts name, e.g. docs/reproduction.md#rmse.

    ``#anchor`` is the placeholder of a docstring (compare/side_by_side.py), not an anchor.
    """
    for folder in ("ipms_mj", "controllers", "scripts", "tests"):
        for source in (ROOT / folder).rglob("*.py"):
            named = re.findall(r"docs/([\w./-]+?\.md)(?:#([\w-]+))?", source.read_text())
            for name, anchor in named:
                page = ROOT / "docs" / name
                assert page.is_file(), f"{source.relative_to(ROOT)} names docs/{name}"
                assert anchor in ("", "anchor") or anchor in _anchors(page), (
                    f"{source.relative_to(ROOT)}: docs/{name}#{anchor}")
