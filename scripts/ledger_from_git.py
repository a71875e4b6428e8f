"""Enter the test-split scorings made before the ledger existed, read from git history.

Every committed version of every run file in a results folder is read back from git; a
version whose split is ``test`` is a scoring. Consecutive versions whose first trial is
the same are one scoring (a resumed run, a rebuilt report); a new first trial, or other
weights, is a new one, and a later scoring of the same experiment's scenes is a rescore.
The entries record no code fingerprint (none was kept then), so every such seed counts
as scored with other code than today's: spent.

    python scripts/ledger_from_git.py docs/results --moved-to history/test-seed-0
"""

from __future__ import annotations

import argparse
import json
import subprocess
from dataclasses import replace
from pathlib import Path

from decograsp.experiments.ledger import Scoring, read_ledger, record
from decograsp.splits import JOBS_PER_SEED, split_seeds


def _git(*args: str) -> str:
    return subprocess.run(["git", *args], capture_output=True, text=True, check=True).stdout


def versions(path: str) -> list[tuple[str, str, dict]]:
    """(commit, date, content) of every committed version of ``path``, oldest first."""
    out = []
    for line in reversed(_git("log", "--format=%h %cI", "--", path).splitlines()):
        commit, date = line.split()
        try:
            content = json.loads(_git("show", f"{commit}:{path}"))
        except (subprocess.CalledProcessError, json.JSONDecodeError):
            continue  # deleted at that commit, or not JSON
        if isinstance(content, dict):
            out.append((commit, date, content))
    return out


def scorings(folder: str, moved_to: str | None) -> list[Scoring]:
    """The test-split scorings of every run file committed in ``folder``."""
    found: list[Scoring] = []
    names = _git("log", "--format=", "--name-only", "--", f"{folder}/*.json").split()
    for path in sorted(set(names)):
        stem = Path(path).stem
        last_first, last_models = None, None
        for commit, date, d in versions(path):
            if d.get("split") != "test" or not d.get("trials") or "experiment" not in d:
                continue
            first = json.dumps(d["trials"][0], sort_keys=True)
            models = d.get("models") or {}
            if (first, models) == (last_first, last_models):
                continue  # the same scoring, resumed or reported again
            last_first, last_models = first, models
            seed = (d["layout_seeds"][0] - split_seeds("test").start) // JOBS_PER_SEED
            here = f"{moved_to}/{stem}.json" if moved_to else f"{stem}.json"
            run = f"{here}@{commit}"
            found.append(Scoring(seed, d["experiment"], run, None, models, commit, date))
    # A rescore: the same scenes scored earlier at another commit (variants run beside
    # each other at one commit are not).
    found.sort(key=lambda s: s.date)
    return [
        replace(
            s,
            rescore=any(
                (e.experiment, e.seed) == (s.experiment, s.seed) and e.commit != s.commit
                for e in found[:i]
            ),
        )
        for i, s in enumerate(found)
    ]


def main() -> None:
    """Enter the scorings git holds that the ledger does not."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folder", help="the results folder, as git knows it (docs/results)")
    parser.add_argument("--moved-to", help="where its run files now lie, within the folder")
    args = parser.parse_args()
    folder = Path(args.folder)
    known = {s.run for s in read_ledger(folder)}
    new = [s for s in scorings(args.folder, args.moved_to) if s.run not in known]
    for s in new:
        record(folder, s)
    print(f"entered {len(new)} scorings in {folder}")


if __name__ == "__main__":
    main()
