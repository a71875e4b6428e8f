"""docs/failure-modes.md names, for every row of the bad-input table, tests that exist.

So the table cannot claim a behaviour that no test pins: renaming or deleting a test it
names fails here, and so does a row without a test.
"""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "failure-modes.md"
NODE = re.compile(r"`(tests/[\w/]+\.py)::(\w+)`")
# The minimum the project's reference sets (REFERENCE.md's table), by (where, inject).
REQUIRED = {
    "env": 4,
    "scene": 1,
    "perception": 2,
    "data": 2,
    "models": 1,
    "training": 1,
    "camera": 1,
    "robot": 2,
    "gripper": 1,
    "units": 1,
}


def table_rows() -> list[list[str]]:
    lines = DOC.read_text().splitlines()
    start = lines.index("| where | inject | what happens | pinned by |")
    rows = []
    for line in lines[start + 2 :]:
        if not line.startswith("|"):
            break
        rows.append([cell.strip() for cell in line.strip("|").split("|")])
    return rows


def test_every_row_names_tests_and_every_named_test_exists() -> None:
    rows = table_rows()
    counts: dict[str, int] = {}
    for where, inject, _, pinned in rows:
        counts[where] = counts.get(where, 0) + 1
        nodes = NODE.findall(pinned)
        assert nodes, f"row {where} | {inject} names no test"
        for path, name in nodes:
            source = ROOT / path
            assert source.is_file(), f"{path} (row {where} | {inject}) does not exist"
            assert re.search(rf"^def {name}\(", source.read_text(), re.M), (
                f"{path} has no test {name} (row {where} | {inject})"
            )
    for where, n in REQUIRED.items():
        assert counts.get(where, 0) >= n, f"the table has {counts.get(where, 0)} {where} rows"
