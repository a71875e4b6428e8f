"""The run a results file holds: resumed or fresh, checked before the first trial.

:func:`resume_report` continues a run file only if it holds this very run (experiment,
settings, weights and, on the test split, code) and admits a test-split run through the
folder's ledger (:mod:`decograsp.experiments.ledger`); :func:`run_models` names the
weights a run uses; :func:`scoring_of` is the ledger's entry for a run.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

from decograsp.errors import ConfigError
from decograsp.experiments import ledger
from decograsp.experiments.records import RunReport, read_run
from decograsp.experiments.settings import RealRunSettings, RunSettings, settings_from_json
from decograsp.experiments.specs import ExperimentSpec
from decograsp.inputs import check_writable
from decograsp.loop.config import PerceptionKind
from decograsp.policy.action import ControllerKind
from decograsp.splits import Split, job_seed
from decograsp.storage import model_folder


def resume_report(
    out: Path | None,
    spec: ExperimentSpec,
    settings: RunSettings | RealRunSettings,
    backgrounds: tuple[str, ...],
    rescore: bool = False,
) -> RunReport:
    """The run to continue: ``out``'s if it holds this very run, else a fresh one.

    The header records the split and the seeds of its scenes (a simulated run), the
    backgrounds and the speeds. Called before the first trial, it also checks that ``out``
    can be written (creating its folders), so no finished trial is lost to a bad path.
    A test-split run is admitted by the ledger of ``out``'s folder
    (:func:`decograsp.experiments.ledger.admit`): its header records the test seed, the
    code and the commit, and ``seen`` when ``rescore`` let it score seen scenes.

    Raises:
        ConfigError: ``out`` cannot be written, is damaged (never overwritten: one line
            says which file and what to do), or holds another experiment or settings,
            or trials of other code; test scenes the ledger refuses.
    """
    fresh = RunReport(
        experiment=spec.name,
        title=spec.title,
        settings=json.loads(json.dumps(asdict(settings))),  # enums and tuples as JSON reads them
        paper=json.loads(json.dumps(spec.paper)),
        backgrounds=backgrounds,
        speeds=spec.speeds or None,
        models=run_models(settings),
    )
    if isinstance(settings, RunSettings):
        n = settings.trials * max(1, len(spec.speeds))
        last = job_seed(settings.split, settings.seed, n - 1)
        fresh.split = str(settings.split)
        fresh.layout_seeds = (job_seed(settings.split, settings.seed, 0), last)
        if settings.split == Split.test:
            now = ledger.scoring_now(settings.seed, spec.name, "", fresh.models or {})
            fresh.test_seed, fresh.source, fresh.commit = now.seed, now.source, now.commit
            fresh.scored_at = now.date
    if out is None:
        return fresh
    check_writable(out)
    if fresh.test_seed is not None:
        admitted = ledger.admit(out.parent, scoring_of(fresh, out.name), rescore)
        fresh.seen = admitted.rescore
    if not out.is_file():
        return fresh
    old = read_run(out)
    # A file written before a setting existed records what it ran with, not today's default.
    recorded = json.loads(json.dumps(asdict(settings_from_json(old.settings))))
    if (old.experiment, recorded, old.speeds, old.backgrounds) != (
        fresh.experiment,
        fresh.settings,
        fresh.speeds,
        fresh.backgrounds,
    ):
        raise ConfigError(
            f"{out} holds a different run ({old.experiment}, {old.settings}, "
            f"backgrounds {list(old.backgrounds)}); choose another --json path"
        )
    # A file from before the record: only a run without models is known to match.
    recorded = {} if old.models is None and not fresh.models else old.models
    if old.trials and recorded != fresh.models:
        raise ConfigError(
            f"{out} holds trials run with other model weights ({old.models or 'not recorded'}, "
            f"now {fresh.models}): their results would mix two models; choose another --json "
            "path, or move the file away to start over"
        )
    if old.trials and old.test_seed is not None and old.source != fresh.source:
        raise ConfigError(
            f"{out} holds test-split trials run with other code (commit {old.commit}): their "
            "results would mix two versions; score the changed code on the next unused "
            "test seed, in another --json path"
        )
    old.settings = fresh.settings
    old.models = fresh.models
    if not old.trials:  # nothing scored yet: the header is this invocation's
        old.test_seed, old.source, old.commit = fresh.test_seed, fresh.source, fresh.commit
        old.scored_at = fresh.scored_at
    old.seen = old.seen or fresh.seen
    return old


def run_models(settings: RunSettings | RealRunSettings) -> dict[str, str]:
    """The sha256 of the weights a run's trials use, from each model folder's manifest.

    Raises:
        CheckpointError: a model folder with no valid manifest.
    """
    from decograsp.perception.checkpoint import SEGMENTER  # torchvision: only when run
    from decograsp.policy.checkpoint import POLICY

    models, loop = {}, settings.loop
    if loop.controller == ControllerKind.policy:
        models["policy"] = POLICY.read_manifest(model_folder(loop.policy_model))["sha256"]
    if loop.perception == PerceptionKind.maskrcnn:
        folder = model_folder(loop.perception_model)
        models["segmenter"] = SEGMENTER.read_manifest(folder)["sha256"]
    return models


def scoring_of(report: RunReport, run: str) -> ledger.Scoring:
    """The ledger's entry for a test-split run (its header says what scored what)."""
    assert report.test_seed is not None and report.scored_at is not None
    return ledger.Scoring(
        seed=report.test_seed,
        experiment=report.experiment,
        run=run,
        source=report.source,
        models=report.models or {},
        commit=report.commit,
        date=report.scored_at,
        rescore=report.seen,
    )
