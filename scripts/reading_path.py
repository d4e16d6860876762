"""The reading path of ``ipms-mj batch``: the project modules it calls, CLI to stored trials.

Runs ``ipms-mj batch`` in this process on a tiny run (``--trials 4``, a short
trial, into a temporary directory) under `sys.setprofile` (and
`threading.setprofile`, for the threads the run starts), and counts the
distinct project modules, files under ``ipms_mj/`` and ``controllers/`` of
this checkout, one of whose Python functions is *called*:

- from the entry into ``ipms_mj.cli.main``, argument parsing included, but not
  the registration of the other subcommands' parsers (the calls
  ``build_parser`` makes other than ``batch_parser``, and what they call);
- until the return of the function that stores the trials: ``engine.run_to_store``
  (``--format zarr``, the default) or ``Trials.save`` (``--format npz``). What
  follows (run.json, summary.json, the printed lines) is not counted;
- calls made while a module body executes (import time, also of modules
  imported lazily during the run, the command's own module among them: the
  CLI imports it after parsing) are not counted.

The same command runs once first in a subprocess, unprofiled, so that numba's
on-disk cache is warm (compiling under the profiler takes minutes); the
profiled run's own process starts with no project state.

Compiled code (numba kernels, MuJoCo) is not seen; a module whose only
contribution is a compiled function is not counted unless Python code of it
runs. Usage::

    python scripts/reading_path.py [--plant ideal|apparatus] [--format zarr|npz] [--list]

A leaf (marked by --list) is a called module that calls no other project
module on the way: a reader learns what it does from the call's name and
arguments, or opens it last.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import subprocess
import sys
import tempfile
import threading
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("ipms_mj", "controllers")


def _project_module(filename: str) -> str | None:
    """The dotted module of `filename` if it is a project file (None otherwise)."""
    try:
        rel = Path(filename).resolve().relative_to(ROOT)
    except ValueError:
        return None
    if rel.parts[0] not in PACKAGES or rel.suffix != ".py":
        return None
    parts = rel.with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def reading_path(batch_args: list[str]) -> tuple[list[str], set[tuple[str, str]]]:
    """The project modules called by ``ipms-mj batch <batch_args> --out TMP``, sorted.

    Also returns the (caller, callee) pairs of distinct project modules seen.
    """
    sys.path.insert(0, str(ROOT))
    from ipms_mj import cli  # noqa: PLC0415 (after the path is set)
    from ipms_mj.cli.parser import batch_parser  # noqa: PLC0415
    from ipms_mj.runner import engine  # noqa: PLC0415
    from ipms_mj.trials import Trials  # noqa: PLC0415

    if _project_module(cli.__file__) is None:
        raise SystemExit(f"imported {cli.__file__}, not this checkout's ({ROOT})")
    stops = {engine.run_to_store.__code__, Trials.save.__code__}
    registrar, kept = cli.build_parser.__code__, batch_parser.__code__
    seen: set[str] = set()
    edges: set[tuple[str, str]] = set()
    state = {"on": True}
    skipped = threading.local()  # per thread: depth inside a module body or a skipped call

    def profile(frame, event, _arg):
        if not state["on"] or event not in ("call", "return"):
            return
        code, depth = frame.f_code, getattr(skipped, "depth", 0)
        if depth or code.co_name == "<module>" or (
                event == "call" and frame.f_back is not None
                and frame.f_back.f_code is registrar and code is not kept):
            skipped.depth = depth + (1 if event == "call" else -1)
        elif event == "return":
            state["on"] = code not in stops
        else:
            module = _project_module(code.co_filename)
            if module is not None:
                seen.add(module)
                caller = frame.f_back and _project_module(frame.f_back.f_code.co_filename)
                if caller and caller != module:
                    edges.add((caller, module))

    with tempfile.TemporaryDirectory() as tmp:
        argv = ["batch", *batch_args, "--out", str(Path(tmp) / "run")]
        subprocess.run([sys.executable, "-m", "ipms_mj.cli", "batch", *batch_args,
                        "--out", str(Path(tmp) / "warm-up")], cwd=ROOT, check=True,
                       stdout=subprocess.DEVNULL)
        threading.setprofile(profile)
        sys.setprofile(profile)
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                status = cli.main(argv)
        finally:
            sys.setprofile(None)
            threading.setprofile(None)
    if status != 0:
        raise SystemExit(f"ipms-mj {' '.join(argv)}: exit status {status}")
    if state["on"]:
        raise SystemExit("the trials were never stored (no call of run_to_store or save)")
    return sorted(seen), edges


def main() -> None:
    """Print the count (and with --list, the modules)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plant", choices=("ideal", "apparatus"), default="ideal")
    parser.add_argument("--format", choices=("zarr", "npz"), default="zarr")
    parser.add_argument("--list", action="store_true", help="print the modules too")
    args = parser.parse_args()
    modules, edges = reading_path(["--trials", "4", "--chunk", "2", "--set", "trial.duration_s=0.5",
                            "analysis.steady_s=[0.3,0.5]", "analysis.transient_s=[0.1,0.3]",
                            "--plant", args.plant, "--format", args.format])
    callers = {caller for caller, _ in edges}
    if args.list:
        print("\n".join(f"{m}{'' if m in callers else '  (leaf)'}" for m in modules))
    print(f"{len(modules)} project modules called from the CLI to the stored trials "
          f"(batch --plant {args.plant} --format {args.format}); "
          f"{len(callers & set(modules))} of them call on into another (the rest are leaves)")


if __name__ == "__main__":
    main()
