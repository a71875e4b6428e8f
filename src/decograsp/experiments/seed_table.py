"""``TEST_SEEDS.md``: the ledger of a results folder written out, one row per scoring.

Each row says which test seed scored which experiment's scenes, at which commit, whether
it was a rescore, and whether the code or weights it measured have changed since (a
scoring followed by such a change may have been looked at before the change was made:
its scenes are spent).
"""

from __future__ import annotations

from pathlib import Path

from decograsp.errors import DecograspError
from decograsp.experiments.ledger import LEDGER, Scoring, measured_source, read_ledger
from decograsp.experiments.records import read_run
from decograsp.storage import atomic_write_bytes

SEED_TABLE = "TEST_SEEDS.md"


def _models_now(folder: Path, scoring: Scoring) -> dict[str, str] | None:
    """The weights the scoring's run would use now (None: its file or models are gone)."""
    from decograsp.experiments.resume import run_models
    from decograsp.experiments.settings import settings_from_json

    try:
        run = read_run(folder / scoring.run)
        return run_models(settings_from_json(run.settings))
    except DecograspError:
        return None


def _changed(folder: Path, scoring: Scoring, source: str) -> str:
    if scoring.source is None:
        return "unknown (code not recorded)"
    what = []
    if scoring.source != source:
        what.append("code")
    now = _models_now(folder, scoring)
    if now is None:
        what.append("weights unknown")
    elif now != scoring.models:
        what.append("weights")
    return "yes: " + ", ".join(what) if what else "no"


def _trials(folder: Path, scoring: Scoring) -> str:
    try:
        return str(len(read_run(folder / scoring.run).trials))
    except DecograspError:
        return "-"


def write_seed_table(folder: Path) -> Path | None:
    """Write ``folder/TEST_SEEDS.md`` from its ledger (None: the folder has none)."""
    scorings = read_ledger(folder)
    if not scorings:
        return None
    source = measured_source()
    lines = [
        "# Test seeds scored",
        "",
        f"Every scoring of test scenes into this folder, from `{LEDGER}` (written by the "
        "runs themselves, never by hand; `decograsp experiments report` writes this page). "
        "A test seed's scenes are scored once per experiment: a later scoring with other "
        "code is refused unless `--rescore`, and then marked. *Changed since*: the code "
        "or weights the scoring measured are no longer those here, so its misses may have "
        "informed a change; those scenes are spent, and a change is scored on the next "
        "unused seed.",
        "",
        "| test seed | experiment | run | trials | commit | date (UTC) | rescore | changed since |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for s in sorted(scorings, key=lambda s: (s.seed, s.experiment, s.date, s.run)):
        lines.append(
            f"| {s.seed} | {s.experiment} | `{s.run}` | {_trials(folder, s)} | "
            f"{s.commit or 'unknown'} | {s.date} | {'**yes** (seen)' if s.rescore else 'no'} | "
            f"{_changed(folder, s, source)} |"
        )
    lines.append("")
    return atomic_write_bytes(folder / SEED_TABLE, "\n".join(lines).encode())
