"""``ipms-mj fit-trial`` and ``ipms-mj fit``: the model's parameters from a lab's forces."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ipms_mj.atomic import write_json, write_text
from ipms_mj.cli.analyze import _check_json_out
from ipms_mj.cli.common import InputError, ProgressBar, resolve_config
from ipms_mj.cli.labfile import at_step, check_agents, load
from ipms_mj.compare.published import published
from ipms_mj.fit import params as params_mod


def _check_out(path: Path | None, flag: str) -> None:
    if path is not None and not path.parent.is_dir():
        raise InputError(f"{flag} {path}: directory {path.parent} does not exist")


def _sayer(command: str):
    """A function printing a line on stderr after ``ipms-mj COMMAND:``."""
    def say(line: str) -> None:
        print(f"ipms-mj {command}: {line}", file=sys.stderr, flush=True)
    return say


def _trial_row(data, label: str, path: Path) -> int:
    """The row of the trial `label` names: a text label by its text, an integer id by its number.

    Raises:
      InputError: listing the file's first labels, if none is `label`.
    """
    names = data.trial_labels if data.trial_labels is not None else data.trial_ids
    for row, name in enumerate(names):
        if label.strip() == str(name):
            return row
    if data.trial_labels is None:
        try:
            return data.trial_ids.index(int(label))
        except ValueError:
            pass
    shown = ", ".join(map(str, names[:10])) + (" ..." if len(names) > 10 else "")
    raise InputError(f"--trial: must be one of the trials of {path} ({shown}), got {label}")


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
    say, notes = _sayer("fit-trial"), []
    data = at_step(load(args, nagent=base.nagent, say=notes.append), args.step_time)
    check_agents(data, base.nagent)
    row = _trial_row(data, args.trial, args.path)
    for note in notes:  # after the checks: bad input is one line
        say(f"note: {note}")
    label = None if data.trial_labels is None else data.trial_labels[row]
    fit = fit_trial(data.t, data.force[row], base, target_force_n=data.target_force_n,
                    window_s=None if args.window is None else tuple(args.window),
                    filter_hz=args.filter_hz, repeats=args.repeats,
                    per_repeat=args.per_repeat, seed=args.seed, progress=say)
    out = {**fit.to_dict(), "trial": data.trial_ids[row], "trial_label": label,
           "source": str(args.path), "published_table1": published()["table1"]}
    if args.json is not None:
        write_json(args.json, out)
    if args.config_out is not None:
        write_text(args.config_out, fit.config.to_toml())
    if args.png is not None:
        from ipms_mj.fit.figures import plot_trial_fit  # noqa: PLC0415 (matplotlib is slow)

        plot_trial_fit(args.png, fit, names=data.agent_names,
                       title=f"{args.path.name}, trial {_trial_name(out)}: fit and "
                             "simulations")
    print(format_trial(out, data.agent_names))
    for flag, path in (("json", args.json), ("config", args.config_out), ("png", args.png)):
        if path is not None:
            print(f"-> {path}")
    return 0


def _trial_name(out: dict) -> str:
    """How the report calls the fitted trial: its text label (quoted) or its integer id."""
    label = out.get("trial_label")
    return str(out["trial"]) if label is None else repr(label)


def format_trial(out: dict, names: tuple[str, ...]) -> str:
    """The text report of ``fit-trial``: parameters, then Table I beside the paper's."""
    lines = [f"trial {_trial_name(out)} of {out['source']}: window {out['window_s'][0]:g}-"
             f"{out['window_s'][1]:g} s, {out['nfev']} model runs",
             f"{'parameter':22s} {'value':>10s} {'SE':>10s} {'SE if white':>12s}  identified"]
    for name, p in out["params"].items():
        if p.get("at_bound"):
            lines.append(f"{name:22s} {p['value']:10.4g} {'n/a':>10s} {'n/a':>12s}  "
                         f"NO: at the bound {p['value']:g} (no SE)")
            continue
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
    say, notes = _sayer("fit"), []
    data = at_step(load(args, nagent=base.nagent, say=notes.append), args.step_time)
    check_agents(data, base.nagent)
    try:
        params = params_mod.parse(args.params, len(data.agent_names))
    except ValueError as err:
        raise InputError(str(err)) from None
    for note in (*notes, *data.excluded):  # after the checks: bad input is one line
        say(f"note: {note}")
    problem, start = study.setup(
        data.t, data.force, base, params, target_force_n=data.target_force_n,
        step_s=tuple(args.window_step), steady_s=tuple(args.window_steady),
        filter_hz=args.filter_hz, agent_names=data.agent_names)
    say(f"{len(data.trial_ids)} trials, {len(problem.data.values)} statistics, "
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
