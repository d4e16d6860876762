"""``ipms-mj fit-trial`` and ``ipms-mj fit``: the model's parameters from a lab's forces."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ipms_mj.atomic import write_json, write_text
from ipms_mj.cli.analyze import ANALYSIS_DEFAULTS, STEP_WINDOW_S, _check_json_out
from ipms_mj.cli.common import (
    InputError,
    ProgressBar,
    config_args,
    nonnegative_float,
    nonnegative_int,
    positive_float,
    positive_int,
    resolve_config,
)
from ipms_mj.cli.labfile import add_column_args, check_agents, load
from ipms_mj.compare.published import published
from ipms_mj.fit import params as params_mod


def _base_args(parser: argparse.ArgumentParser) -> None:
    """The configuration of what is not fitted (--base FILE), and the fitted config written out."""
    config_args(parser, file_flag="--base")
    parser.add_argument("--config", dest="config_out", type=Path, metavar="OUT.toml",
                        help="write the fitted model as a config TOML (runs with "
                             "'batch --config OUT.toml')")
    parser.add_argument("--json", type=Path, metavar="OUT", help="write the results as JSON")


def _filter_args(parser: argparse.ArgumentParser) -> None:
    flt = parser.add_mutually_exclusive_group()
    flt.add_argument("--filter-hz", type=positive_float, metavar="F",
                     default=ANALYSIS_DEFAULTS.filter_hz,
                     help="zero-phase Butterworth low-pass of data and model alike, Hz "
                          "(default: %(default)g)")
    flt.add_argument("--no-filter", dest="filter_hz", action="store_const", const=0.0,
                     help="fit the forces unfiltered")


def _data_args(parser: argparse.ArgumentParser) -> None:
    add_column_args(parser.add_argument_group("the data (lab recordings)"))


def add_parsers(sub: argparse._SubParsersAction) -> None:
    """Register ``fit-trial`` (and ``fit``)."""
    one = sub.add_parser(
        "fit-trial", help="fit zeta, wn, eta and the shares to one trial (Table I)",
        description="Fit task.zeta, task.omega_n_rad_s, consensus.eta and the N shares to one "
                    "trial's finger forces (the noise-free run as the conditional mean), with "
                    "standard errors, then the paper's Table I: RMSE between the trial and "
                    "the mean of 5 simulations at the fit. docs/fit.md.")
    one.add_argument("path", type=Path, metavar="DATA",
                     help="a batch directory or force file, as for 'analyze'")
    one.add_argument("--trial", type=int, required=True, metavar="K",
                     help="the trial's label in DATA (trial_index / the CSV's trial column)")
    _data_args(one)
    one.add_argument("--window", type=nonnegative_float, nargs=2, metavar=("A", "B"),
                     help="fit (and RMSE) window, s (default: the whole trial)")
    _filter_args(one)
    one.add_argument("--repeats", type=positive_int, default=20,
                     help="Table I repeats, each the mean of --per-repeat simulations "
                          "(default: %(default)s)")
    one.add_argument("--per-repeat", type=positive_int, default=5,
                     help="simulations averaged per repeat (default: %(default)s, the paper's)")
    one.add_argument("--seed", type=nonnegative_int, default=0,
                     help="seed of the simulations (default: 0)")
    one.add_argument("--png", type=Path, metavar="OUT.png",
                     help="draw the trial, the fit and the simulations' band")
    _base_args(one)

    study = sub.add_parser(
        "fit", help="fit study-level parameters to a set of trials by exact moments",
        description="Estimate model parameters (default: " + ", ".join(params_mod.DEFAULT)
                    + ") from a set of trials by weighted least squares on the data's "
                    "statistics (mean step response of the team average, across-trial "
                    "covariance per sample and of trial means, within-trial covariance) "
                    "against the model's exact moments, with standard errors, a grade of "
                    "how well the data identify each parameter and the fit's p-value. "
                    "docs/fit.md.")
    study.add_argument("path", type=Path, metavar="DATA",
                       help="a batch directory or force file, as for 'analyze'")
    _data_args(study)
    study.add_argument("--params", metavar="KEY,KEY,...",
                       help="config keys to fit, from " + ", ".join(params_mod.CHOICES)
                            + " (default: the first five)")
    steady = ANALYSIS_DEFAULTS.steady_s
    study.add_argument("--window-steady", type=nonnegative_float, nargs=2, metavar=("A", "B"),
                       default=steady, help="steady-state window of the covariances, s "
                                            f"(default: {steady[0]:g} {steady[1]:g})")
    study.add_argument("--window-step", type=nonnegative_float, nargs=2, metavar=("A", "B"),
                       default=STEP_WINDOW_S, help="window of the mean step response, s "
                                                   f"(default: {STEP_WINDOW_S[0]:g} "
                                                   f"{STEP_WINDOW_S[1]:g})")
    _filter_args(study)
    study.add_argument("--bootstrap", type=nonnegative_int, default=0, metavar="N",
                       help="also refit N >= 2 studies simulated at the fit (parametric "
                            "bootstrap SEs; each costs about half a fit; default: 0, none)")
    study.add_argument("--seed", type=nonnegative_int, default=0,
                       help="seed of the simulated studies: the reweighting one and the "
                            "bootstrap's (default: 0)")
    _base_args(study)


def _check_out(path: Path | None, flag: str) -> None:
    if path is not None and not path.parent.is_dir():
        raise InputError(f"{flag} {path}: directory {path.parent} does not exist")


def _say(line: str) -> None:
    print(f"ipms-mj fit: {line}", file=sys.stderr, flush=True)


def run_fit_trial(args: argparse.Namespace) -> int:
    """Run ``fit-trial``: check everything, fit, print and write the results."""
    from ipms_mj.fit import fit_trial  # noqa: PLC0415 (scipy.optimize only when fitting)

    _check_json_out(args.json)
    _check_out(args.config_out, "--config")
    _check_out(args.png, "--png")
    if args.repeats < 2:
        raise InputError(f"--repeats: must be an integer >= 2 (a standard error), got "
                         f"{args.repeats}")
    base = resolve_config(args)
    data = load(args, nagent=base.nagent, say=lambda line: _say(f"note: {line}"))
    check_agents(data, base.nagent)
    if args.trial not in data.trial_ids:
        shown = ", ".join(map(str, data.trial_ids[:10])) + (" ..." if len(data.trial_ids) > 10
                                                            else "")
        raise InputError(f"--trial: must be one of the trials of {args.path} ({shown}), got "
                         f"{args.trial}")
    row = data.trial_ids.index(args.trial)
    fit = fit_trial(data.t, data.force[row], base, target_force_n=data.target_force_n,
                    window_s=None if args.window is None else tuple(args.window),
                    filter_hz=args.filter_hz, repeats=args.repeats,
                    per_repeat=args.per_repeat, seed=args.seed, progress=_say)
    out = {**fit.to_dict(), "trial": args.trial, "source": str(args.path),
           "published_table1": published()["table1"]}
    if args.json is not None:
        write_json(args.json, out)
    if args.config_out is not None:
        write_text(args.config_out, fit.config.to_toml())
    if args.png is not None:
        from ipms_mj.fit.figures import plot_trial_fit  # noqa: PLC0415 (matplotlib is slow)

        plot_trial_fit(args.png, fit, names=data.agent_names,
                       title=f"{args.path.name}, trial {args.trial}: fit and simulations")
    print(format_trial(out, data.agent_names))
    for flag, path in (("json", args.json), ("config", args.config_out), ("png", args.png)):
        if path is not None:
            print(f"-> {path}")
    return 0


def format_trial(out: dict, names: tuple[str, ...]) -> str:
    """The text report of ``fit-trial``: parameters, then Table I beside the paper's."""
    lines = [f"trial {out['trial']} of {out['source']}: window {out['window_s'][0]:g}-"
             f"{out['window_s'][1]:g} s, {out['nfev']} model runs",
             f"{'parameter':22s} {'value':>10s} {'SE':>10s} {'SE if white':>12s}  identified"]
    for name, p in out["params"].items():
        lines.append(f"{name:22s} {p['value']:10.4g} {p['se']:10.2g} {p['se_white']:12.2g}  "
                     + ("yes" if p["identified"] else "NO: SE >= value"))
    lines.append(f"residual RMS {out['residual_rms_n']:.3g} N; residual variance / the "
                 f"model's noise after a fit: {out['noise_ratio']:.2f} (SEs scaled by it)")
    t1, paper = out["table1"], out["published_table1"]
    lines.append(f"Table I: RMSE (N) of the trial against the mean of {t1['per_repeat']} "
                 f"simulations, mean +- SE over {t1['repeats']} repeats; the paper's beside "
                 "(its experimental trial is not public: reference only)")
    rows = [("team", t1["team"], paper["team"])]
    rows += [(names[i], f, paper["fingers"][i] if i < len(paper["fingers"]) else None)
             for i, f in enumerate(t1["fingers"])]
    for label, ours, theirs in rows:
        ref = "" if theirs is None else f"   paper {theirs['mean']:.2f} +- {theirs['se']:.2f}"
        lines.append(f"  {label:12s} {ours['mean']:.3f} +- {ours['se']:.3f}{ref}")
    return "\n".join(lines)



def run_fit(args: argparse.Namespace) -> int:
    """Run ``fit``: check everything, fit the moments, print and write the results."""
    from ipms_mj.fit import study  # noqa: PLC0415 (scipy.optimize only when fitting)

    try:
        import ipms_mj.theory  # noqa: F401, PLC0415 (the exact moments: branch 'predict')
    except ImportError:
        raise InputError("fit: needs ipms_mj.theory (the model's exact moments), which this "
                         "installation lacks") from None
    _check_json_out(args.json)
    _check_out(args.config_out, "--config")
    if args.bootstrap == 1:
        raise InputError("--bootstrap: must be 0 (none) or an integer >= 2 (an SD needs two "
                         "refits), got 1")
    base = resolve_config(args)
    data = load(args, nagent=base.nagent, say=lambda line: _say(f"note: {line}"))
    check_agents(data, base.nagent)
    for note in data.excluded:
        _say(f"note: {note}")
    try:
        params = params_mod.parse(args.params, len(data.agent_names))
    except ValueError as err:
        raise InputError(str(err)) from None
    problem, start = study.setup(
        data.t, data.force, base, params, target_force_n=data.target_force_n,
        step_s=tuple(args.window_step), steady_s=tuple(args.window_steady),
        filter_hz=args.filter_hz, agent_names=data.agent_names)
    _say(f"{len(data.trial_ids)} trials, {len(problem.data.values)} statistics, "
         f"{len(start)} free parameter{'' if len(start) == 1 else 's'}")
    bars = _StageBars(study.typical_evaluations(problem))
    fit = study.fit_study(problem, start, seed=args.seed, progress=bars)
    bars.finish()
    if args.bootstrap:
        bar = ProgressBar(args.bootstrap, "fit, bootstrap refits")
        fit = study.bootstrap(fit, args.bootstrap, seed=args.seed, progress=lambda _: bar(1))
        bar.finish()
    out = {**fit.to_dict(), "source": str(args.path)}
    if args.json is not None:
        write_json(args.json, out)
    if args.config_out is not None:
        write_text(args.config_out, fit.config().to_toml())
    print(format_study(out))
    for flag, path in (("json", args.json), ("config", args.config_out)):
        if path is not None:
            print(f"-> {path}")
    return 0


class _StageBars:
    """`study.Progress` on a progress bar per stage, each of about `typical` evaluations.

    A stage's bar holds below its end until the stage ends (the solver's count is
    not known in advance).
    """

    def __init__(self, typical: int):
        self.typical, self.stage, self.bar = typical, None, None

    def __call__(self, stage: str, count: int) -> None:
        if stage != self.stage:
            self.finish()
            self.stage, self.bar = stage, ProgressBar(self.typical, f"fit, {stage}")
        if self.bar.done < self.typical - 1:
            self.bar(1)

    def finish(self) -> None:
        """Complete the current stage's bar."""
        if self.bar is not None:
            self.bar.finish()


def _numbers(value) -> list:
    """A parameter's number, or its matrix's numbers row by row (None where not available)."""
    return [value] if not isinstance(value, list) else [v for row in value for v in row]


def format_study(out: dict) -> str:
    """The text report of ``fit``: the statistics, the goodness of fit, the parameters last."""
    lines = [f"{'statistic':32s} {'data':>11s} {'fit':>11s} {'SD':>10s} {'z':>6s}"]
    for name, s in out["statistics"].items():
        lines.append(f"{name:32s} {s['data']:11.5g} {s['fit']:11.5g} {s['sd']:10.3g} "
                     f"{(s['fit'] - s['data']) / s['sd']:6.2f}")
    lines.append(
        f"{out['source']}: {out['n_trials']} trials, {out['nfev']} model evaluations; "
        f"chi2 = {out['chi2']:.4g} on {out['n_statistics']} statistics - "
        f"{out['n_statistics'] - out['chi2_dof']} free parameters, expected "
        f"{_text(out['chi2_expected'], '.3g')} +- {_text(out['chi2_sd'], '.2g')} for these "
        f"correlated statistics: p = {_text(out['p_value'], '.2g')}")
    boot = out.get("bootstrap")
    if boot is not None:
        lines.append(f"bootstrap: {boot['refits']} of {boot['requested']} refits used, "
                     f"{boot['failed']} failed" + "".join(f"\n  {why}"
                                                          for why in boot["failures"]))
    lines.append(f"{'parameter':24s} {'value':>11s} {'SE':>10s}"
                 + (f" {'SE (bootstrap)':>15s}" if boot is not None else "") + "  grade")
    for key, p in out["params"].items():
        values, ses = _numbers(p["value"]), _numbers(p["se"])
        boots = (_numbers(p["se_bootstrap"]) if p.get("se_bootstrap") is not None
                 else [None] * len(values))
        n = round(len(values) ** 0.5)
        for j, (v, se, bse) in enumerate(zip(values, ses, boots, strict=True)):
            label = key if len(values) == 1 else f"{key}[{j // n},{j % n}]"
            cell = "" if boot is None else f" {_text(bse, '15.3g'):>15s}"
            grade = f"{p['grade']} ({p['why']})" if j == 0 else ""
            lines.append(f"{label:24s} {_text(v, '11.5g'):>11s} {_text(se, '10.3g'):>10s}{cell}"
                         f"  {grade}")
    return "\n".join(lines)


def _text(value: float | None, spec: str) -> str:
    """`value` formatted by `spec`, or "n/a" for a number that is not available."""
    return "n/a" if value is None else format(value, spec)
