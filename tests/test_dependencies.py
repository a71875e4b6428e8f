"""decograsp imports only what its install declares: a plain `pip install decograsp` works."""

import ast
import importlib.metadata
import re
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _canonical(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def _declared() -> set[str]:
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    requirements = list(project["dependencies"])
    for extra in project.get("optional-dependencies", {}).values():
        requirements += extra
    return {_canonical(re.split(r"[\s\[<>=!~;]", r, maxsplit=1)[0]) for r in requirements}


def test_every_third_party_import_in_src_is_a_declared_dependency() -> None:
    declared, dists = _declared(), importlib.metadata.packages_distributions()
    undeclared = []
    for path in sorted((ROOT / "src" / "decograsp").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            else:
                continue
            for top in {n.split(".")[0] for n in names}:
                if top in sys.stdlib_module_names or top == "decograsp" or top not in dists:
                    continue  # not installed here: an extra's SDK (checked where it is)
                if not {_canonical(d) for d in dists[top]} & declared:
                    undeclared.append(f"{path.relative_to(ROOT)}: {top} ({dists[top]})")
    assert not undeclared, "imported but not declared in pyproject.toml:\n" + "\n".join(undeclared)
