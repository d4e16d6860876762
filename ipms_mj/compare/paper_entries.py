"""reproduce.json's side-by-side keys: the published numbers, the prediction, the plants' rows.

`paper_entries` calls `ipms_mj.theory.predict` once per number of trials it
needs (the run's, each plant's analysed trials, the paper's 182) and builds
the `side_by_side` rows from the summaries of a `reproduce` run.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from ipms_mj.analysis import SCHEMA_KEYS
from ipms_mj.analysis.batch import FAILED_KEY
from ipms_mj.compare.published import published
from ipms_mj.compare.side_by_side import PUBLISHED_TRIALS, side_by_side, with_team_views
from ipms_mj.config import Config
from ipms_mj.theory import predict


class Predictions:
    """`ipms_mj.theory.predict` of one config, once per number of trials K."""

    def __init__(self, config: Config):
        self.config = config
        self._by_k: dict[int, dict] = {}

    def __call__(self, ntrial: int) -> dict:
        """``predict(config, ntrial=ntrial)``, computed once.

        Raises:
          ConfigError: if the config cannot be predicted (call it before simulating).
        """
        if ntrial not in self._by_k:
            self._by_k[ntrial] = predict(self.config, ntrial=ntrial)
        return self._by_k[ntrial]


def paper_entries(predictions: Predictions, summaries: Mapping[str, Mapping[str, Any]], *,
                  ntrial: int) -> dict[str, Any]:
    """reproduce.json's side-by-side keys for a run of `ntrial` trials per plant.

    Args:
      predictions: `Predictions` of the run's configuration.
      summaries: plant name -> its `summarize_trials` dict.
      ntrial: trials per plant (the predicted column's K).

    Returns:
      ``published`` (`published()`), ``predicted`` (``predict(config,
      ntrial=ntrial)``), one summary-schema entry per plant (`SCHEMA_KEYS` and
      `FAILED_KEY`) and ``side_by_side`` (the `side_by_side` rows).
    """
    config = predictions.config
    nagent, team = config.nagent, config.analysis.team_output.value

    def sd_tree(k: int) -> dict:
        return with_team_views(predictions(k)["sampling_sd"], team, nagent)

    views = {name: with_team_views(s, s["settings"]["team_output"], nagent)
             for name, s in summaries.items()}
    sd_at = {name: sd_tree(s["n_trials"]) for name, s in summaries.items()
             if s["n_trials"] >= 2}  # with one trial left a plant's z-scores are None
    sd_at["published"] = sd_tree(PUBLISHED_TRIALS)
    predicted = with_team_views(predictions(ntrial), team, nagent)
    predicted["sampling_sd"] = sd_tree(ntrial)
    paper = published()
    entries: dict[str, Any] = {"published": paper, "predicted": predictions(ntrial)}
    for name, s in summaries.items():
        entries[name] = {key: s[key] for key in (*SCHEMA_KEYS, FAILED_KEY)}
    entries["side_by_side"] = side_by_side(paper, views, predicted=predicted, sd_at=sd_at,
                                           nagent=nagent)
    return entries
