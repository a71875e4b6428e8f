"""Scale-out: the speed-up of 2 workers over 1, and the full report's wall time on a cluster.

Each configuration runs the real command in a fresh process (start-up, model loading and
the workers' spawn included), on fresh output folders:

- **data generation**: ``decograsp data generate`` of ``--images`` 600x600 images;
- **static trials**: ``decograsp experiment transfer`` with the shipped models on the
  three tables (short trials: start-up weighs), and ``experiment multi-object`` on the
  white table (cleared tables, minutes per trial);

serially (one worker: the command's default, torch on 2 threads), serially with
``--threads 1`` (what each worker gets) and with ``--workers 2`` (1 thread each), in
rotating order. The outputs are compared: the
images and COCO JSON byte for byte, the trial records in every field but the timing ones.

The cluster estimate takes the committed test-split runs (``docs/results``): their
simulated seconds, times the wall seconds per simulated second of the serial multi-object
run, give each run's serial wall time; static runs
then share ``--cores`` at the parallel efficiency measured here, bounded below by their
longest trial; runs that time their loop (moving) stay serial, and the end-to-end
baseline's training takes the wall time it recorded.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from report import write_section

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "docs" / "results"
CLI = [sys.executable, "-m", "decograsp.cli"]
TIMING = ("compute_ms", "sim_seconds")


def timed(command: list[str]) -> float:
    """Wall seconds of one command (it must succeed)."""
    t0 = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def untimed_trials(path: Path) -> list[dict]:
    trials = json.loads(path.read_text())["trials"]
    for t in trials:
        for k in TIMING:
            t.pop(k, None)
        t["attempts"] = [{k: v for k, v in a.items() if k not in TIMING} for a in t["attempts"]]
    return trials


def same_dataset(a: Path, b: Path) -> bool:
    files = sorted(p.relative_to(a) for p in a.rglob("*") if p.is_file())
    return files == sorted(p.relative_to(b) for p in b.rglob("*") if p.is_file()) and all(
        (a / f).read_bytes() == (b / f).read_bytes() for f in files
    )


CONFIGS = {  # name -> extra options
    "serial": [],  # the default: one worker, torch on 2 threads
    "serial-1t": ["--threads", "1"],  # one worker, one thread: what each of 2 workers gets
    "2 workers": ["--workers", "2"],
}


def compare(kind: str, command: list[str], out: Path, rounds: int) -> dict[str, list[float]]:
    """Wall times of ``command`` in each configuration, rotating; outputs compared."""
    walls: dict[str, list[float]] = {c: [] for c in CONFIGS}
    names = list(CONFIGS)
    for r in range(rounds):
        for c in names[r % 3 :] + names[: r % 3]:
            target = out / f"{kind}_{r}_{names.index(c)}"
            place = ["--out", str(target)] if kind == "data" else ["--json", f"{target}.json"]
            walls[c].append(timed([*command, *place, *CONFIGS[c]]))
        outputs = [out / f"{kind}_{r}_{k}" for k in range(len(names))]
        for other in outputs[1:]:
            if kind == "data":
                assert same_dataset(outputs[0], other), "datasets differ"
            else:
                a, b = (
                    untimed_trials(Path(f"{outputs[0]}.json")),
                    untimed_trials(Path(f"{other}.json")),
                )
                assert a == b, f"{kind}: trial records differ"
    return walls


def wall_per_sim_second(wall: float, run: Path) -> float:
    """Serial wall seconds per simulated second of a run's trials."""
    return wall / sum(t["sim_seconds"] for t in json.loads(run.read_text())["trials"])


def cluster_estimate(rate: float, efficiency: float, cores: int) -> tuple[list[str], float, float]:
    """Rows of the worked estimate, the serial and the cluster total (seconds)."""
    rows, serial_total, cluster_total = [], 0.0, 0.0
    for path in sorted(RESULTS.glob("*.json")):
        d = json.loads(path.read_text())
        if "trials" not in d:
            continue
        sims = [t["sim_seconds"] for t in d["trials"]]
        serial = rate * sum(sims)
        alone = d["experiment"] == "moving" and d["settings"].get("latency_ms") is None
        cluster = serial if alone else max(serial / (cores * efficiency), rate * max(sims))
        serial_total += serial
        cluster_total += cluster
        how = "serial (times its loop)" if alone else f"{cores} workers"
        rows.append(
            f"| {path.stem} | {len(sims)} | {sum(sims):,.0f} | {serial / 60:.1f} | "
            f"{how} | {cluster / 60:.1f} |"
        )
    baseline = json.loads((RESULTS / "end_to_end.json").read_text())
    e2e = sum(curve[-1]["wall_seconds"] for curve in baseline["curves"].values())
    rows.append(f"| end-to-end baseline (training) | - | - | {e2e / 60:.1f} | serial | "
                f"{e2e / 60:.1f} |")  # fmt: skip
    return rows, serial_total + e2e, cluster_total + e2e


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--images", type=int, default=256, help="Images per dataset.")
    parser.add_argument("--trials", type=int, default=6, help="Transfer trials per table.")
    parser.add_argument("--cluttered", type=int, default=6, help="Multi-object trials (white).")
    parser.add_argument("--rounds", type=int, default=1, help="Rotating rounds (not clutter).")
    parser.add_argument("--cores", type=int, default=64, help="Cores of the estimated cluster.")
    args = parser.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="decograsp-scaling-"))
    experiment = [*CLI, "experiment", "--split", "dev", "--seed", "5"]
    cases = (
        ("data", "data generation (600x600 images)", args.images, args.rounds,
         [*CLI, "data", "generate", "--images", str(args.images), "--seed", "3"]),
        ("transfer", "static trials: transfer, 3 tables", 3 * args.trials, args.rounds,
         [*experiment, "transfer", "--trials", str(args.trials)]),
        ("cluttered", "static trials: multi-object, white", args.cluttered, 1,
         [*experiment, "multi-object", "--background", "white", "--trials",
          str(args.cluttered)]),
    )  # fmt: skip
    lines, speedups, walls = [], {}, {}
    try:
        for kind, label, jobs, rounds, command in cases:
            walls[kind] = w = compare(kind, command, tmp, rounds)
            one, one_1t, two = (statistics.median(w[c]) for c in CONFIGS)
            speedups[kind] = one / two
            lines.append(
                f"| {label} | {jobs} | {rounds} | {one:.1f} | {one_1t:.1f} | {two:.1f} | "
                f"**{one / two:.2f}** | {one_1t / two:.2f} |"
            )
            print(lines[-1], flush=True)
        rate = wall_per_sim_second(walls["cluttered"]["serial"][0], tmp / "cluttered_0_0.json")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    efficiency = speedups["cluttered"] / 2
    rows, serial, cluster = cluster_estimate(rate, efficiency, args.cores)
    print("\n".join(rows))
    write_section("scaling", "\n".join([
        "## Scale-out: 2 workers against 1 (`scaling`)",
        "",
        "The commands as a user runs them, each in a fresh process (start-up, model loading "
        "and the workers' spawn included), the configurations in rotating order, median "
        "over the rounds. Serial: one worker, torch on 2 threads (the default); serial 1 thread: "
        "`--threads 1`, what each worker gets; 2 workers: `--workers 2`, 1 thread each. "
        "Trials: the dev split with the shipped models. The outputs of the three are "
        "compared every round: datasets byte-identical, trial records identical but for "
        "timing.",
        "",
        "| jobs | n | rounds | serial s | serial 1 thread s | 2 workers s | speed-up over "
        "serial (limit 2.0) | over serial 1 thread |",
        "|---|---|---|---|---|---|---|---|",
        *lines,
        "",
        f"### Worked estimate: the full report (`experiments run --all`) on {args.cores} cores",
        "",
        f"Wall seconds per simulated second, from the serial multi-object run above: "
        f"{rate:.3f}. Each committed test-split run's simulated seconds x that rate is its "
        f"serial wall time; static runs then spread over {args.cores} workers at the "
        f"multi-object run's parallel efficiency ({efficiency:.2f} = speed-up / 2), never "
        "below their longest trial; moving runs with the measured latency stay serial; the "
        "end-to-end baseline trains serially (its recorded wall time). One Ray worker per "
        "core; loading the models once per worker (seconds) is not counted.",
        "",
        "| run | trials | simulated s | serial min | on the cluster | cluster min |",
        "|---|---|---|---|---|---|",
        *rows,
        f"| **total** | | | **{serial / 60:.0f}** | | **{cluster / 60:.0f}** |",
    ]))  # fmt: skip


if __name__ == "__main__":
    main()
