"""Synthetic-data cost per image: generator v3 against v4, side by side on the same seeds.

Both samplers render image ``i`` of the same seed in turn, alternating which goes first,
so that machine noise hits both alike; the ratio is the headline. v4's time is also split
by what it drew (an aftermath pile runs the drop's physics until it rests), which is what
decides how long a v4 training set takes to make.
"""

from __future__ import annotations

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import argparse
import statistics
import time
from collections import defaultdict

import numpy as np

from decograsp.objects.catalog import ObjectSet, class_names
from decograsp.perception.data.synthetic import SceneSampler
from report import write_section


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--images", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--size", type=int, default=600)
    args = parser.parse_args()
    classes = class_names(ObjectSet.world)
    samplers = {v: SceneSampler(args.size, args.size, classes, version=v) for v in (3, 4)}
    times: dict[int, list[float]] = {3: [], 4: []}
    by_layout: dict[str, list[float]] = defaultdict(list)
    for i in range(args.images):
        for v in (3, 4) if i % 2 else (4, 3):
            t0 = time.perf_counter()
            _, _, drawn = samplers[v].sample(np.random.default_rng([args.seed, i]), i)
            dt = time.perf_counter() - t0
            times[v].append(dt)
            if v == 4:
                by_layout[str(drawn["layout"])].append(dt)
    for s in samplers.values():
        s.close()
    med = {v: statistics.median(t) for v, t in times.items()}
    mean = {v: statistics.fmean(t) for v, t in times.items()}
    rows = [
        f"| {kind} | {len(t)} | {statistics.median(t):.2f} | {max(t):.2f} |"
        for kind, t in sorted(by_layout.items(), key=lambda kv: -sum(kv[1]))
    ]
    body = "\n".join(
        [
            "## Synthetic data per image, generator v3 vs v4 (`data_generation`)",
            "",
            f"{args.images} images of seed {args.seed} at {args.size}x{args.size}, each "
            "rendered by both generators in turn (annotations included, files not written).",
            "",
            "| generator | median s/image | mean s/image | max s |",
            "|---|---|---|---|",
            *(f"| v{v} | {med[v]:.2f} | {mean[v]:.2f} | {max(times[v]):.2f} |" for v in (3, 4)),
            "",
            f"**v4 / v3 mean time: {mean[4] / mean[3]:.1f}x** (the mean sets how long a "
            "data set takes).",
            "",
            "v4 by what it drew:",
            "",
            "| layout | images | median s | max s |",
            "|---|---|---|---|",
            *rows,
        ]
    )
    write_section("data_generation", body)
    print(body)


if __name__ == "__main__":
    main()
