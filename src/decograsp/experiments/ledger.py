"""The test-seed ledger: every scoring on the test split, so that test scenes are scored once.

A results folder (``docs/results``) keeps ``test_seeds.json``: one :class:`Scoring` per run
that drew test scenes into it, with the test seed, the experiment (whose spec and seed
make the scenes), the fingerprint of the code that made the results
(:func:`measured_source`) and the models' sha256. Before the first trial of a test-split
run into that folder, :func:`admit` checks it:

- the scenes of ``(experiment, seed)`` were scored before with other code or models: a
  **rescore**, refused unless asked for, and then the run is marked *seen*;
- the scenes are new: the seed must be the experiment's next unused one (one above the
  highest it has scored), never one picked at will.

The same code on the same scenes is no rescore: a resumed run, or a variant of the
experiment (another grasp rule, true masks) run beside it. ``experiments report`` writes
the ledger out as ``TEST_SEEDS.md``.
"""

from __future__ import annotations

import hashlib
import subprocess
from dataclasses import asdict, dataclass, fields
from datetime import UTC, datetime
from pathlib import Path

from decograsp.errors import ConfigError
from decograsp.inputs import read_json
from decograsp.storage import atomic_write_json

LEDGER = "test_seeds.json"
# Code that reads results rather than makes them: a change to it is no change to what
# a scoring measured.
NOT_MEASURED = (
    "cli/",
    "experiments/baseline_report.py",
    "experiments/breakdown.py",
    "experiments/labels.py",
    "experiments/ledger.py",
    "experiments/report.py",
    "experiments/seed_table.py",
    "experiments/table_i.py",
)
PACKAGE = Path(__file__).resolve().parents[1]


@dataclass(frozen=True)
class Scoring:
    """One run's scoring of test scenes.

    Attributes:
        seed: The test seed (``--seed``).
        experiment: The spec whose scenes were scored (its variants share them).
        run: The run file, relative to the ledger's folder.
        source: :func:`measured_source` when it ran (None: not recorded, before the ledger).
        models: The sha256 of the weights it used, by kind.
        commit: The git commit it ran at (``+dirty``: with uncommitted changes).
        date: When it was admitted (UTC, ISO 8601).
        rescore: Scored with ``--rescore`` after a scoring with other code (rows: seen).
    """

    seed: int
    experiment: str
    run: str
    source: str | None
    models: dict[str, str]
    commit: str | None
    date: str
    rescore: bool = False

    def same_code(self, other: Scoring) -> bool:
        """Whether both ran the same measured code, and the same weights of every kind both use.

        A variant without a model (true masks, the scripted controller) beside a run with
        it is the same code on the same scenes.
        """
        shared = self.models.keys() & other.models.keys()
        same_weights = all(self.models[k] == other.models[k] for k in shared)
        return self.source is not None and self.source == other.source and same_weights


def measured_source(package: Path = PACKAGE) -> str:
    """sha256 over the package's Python sources that make results (not :data:`NOT_MEASURED`)."""
    digest = hashlib.sha256()
    for path in sorted(package.rglob("*.py")):
        name = path.relative_to(package).as_posix()
        if name.startswith(NOT_MEASURED):
            continue
        digest.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def _git(package: Path, *args: str) -> str:
    return subprocess.run(
        ["git", *args], cwd=package, capture_output=True, text=True, timeout=10, check=True
    ).stdout.strip()


def git_commit(package: Path = PACKAGE) -> str | None:
    """The checkout's commit, ``+dirty`` with uncommitted source or model changes (None: no git)."""
    try:
        head = _git(package, "rev-parse", "--short", "HEAD")
        models = str(package.parents[1] / "models")
        dirty = _git(package, "status", "--porcelain", "--", str(package), models)
    except (OSError, subprocess.SubprocessError):
        return None
    return head + ("+dirty" if dirty else "") if head else None


def read_ledger(folder: Path) -> list[Scoring]:
    """The scorings recorded in ``folder`` (none if it has no ledger).

    Raises:
        ConfigError: a ledger that is not one (damaged or edited by hand).
    """
    path = folder / LEDGER
    if not path.is_file():
        return []
    d = read_json(path, "test-seed ledger", "restore it from git (it is never rebuilt)")
    names = {f.name for f in fields(Scoring)}
    try:
        return [Scoring(**{k: v for k, v in s.items() if k in names}) for s in d["scorings"]]
    except (KeyError, TypeError, AttributeError) as e:
        raise ConfigError(
            f"test-seed ledger {path} is damaged ({e}); restore it from git"
        ) from None


def admit(folder: Path, new: Scoring, rescore: bool) -> Scoring:
    """Check a test-split run against the ledger; the scoring to record (marked if a rescore).

    Raises:
        ConfigError: scenes scored with other code, without ``rescore``; or a seed that
            is not the experiment's next unused one.
    """
    mine = [s for s in read_ledger(folder) if s.experiment == new.experiment]
    same_scenes = [s for s in mine if s.seed == new.seed]
    used = sorted({s.seed for s in mine})
    following = used[-1] + 1 if used else 0
    if not same_scenes and new.seed != following:
        raise ConfigError(
            f"test seed {new.seed} is not {new.experiment}'s next unused one in "
            f"{folder / LEDGER}: take --seed {following} (seeds are taken in order, "
            "never picked)"
        )
    other = [s for s in same_scenes if not s.same_code(new)]
    if not other:
        return new
    if not rescore:
        first = other[0]
        raise ConfigError(
            f"test seed {new.seed} of {new.experiment} was scored at commit "
            f"{first.commit or 'unknown'} with other code or models ({first.run}): its "
            f"scenes are seen; take the next unused seed (--seed {following}), or pass "
            "--rescore to score them again (the report marks such rows seen)"
        )
    return Scoring(**{**asdict(new), "rescore": True})


def record(folder: Path, scoring: Scoring) -> None:
    """Add ``scoring`` to ``folder``'s ledger once (atomically; the same run's entry kept)."""
    entries = read_ledger(folder)
    key = (scoring.seed, scoring.run, scoring.source, scoring.models)
    if any((s.seed, s.run, s.source, s.models) == key for s in entries):
        return
    entries.append(scoring)
    # Every entry is a scoring of the test split: the file says so at its top.
    atomic_write_json(folder / LEDGER, {"split": "test", "scorings": [asdict(s) for s in entries]})


def scoring_now(seed: int, experiment: str, run: str, models: dict[str, str]) -> Scoring:
    """A scoring of test seed ``seed`` by the code and models here, now."""
    return Scoring(
        seed=seed,
        experiment=experiment,
        run=run,
        source=measured_source(),
        models=dict(models),
        commit=git_commit(),
        date=datetime.now(UTC).isoformat(timespec="seconds"),
    )
