import pytest

from decograsp.errors import ConfigError
from decograsp.splits import (
    JOBS_PER_SEED,
    SEEDS_PER_SPLIT,
    SPLITS,
    TRAINING_SEEDS,
    check_training_seed,
    job_seed,
    split_seeds,
)


def test_the_seed_splits_are_disjoint_from_each_other_and_from_training() -> None:
    dev, test = (set(split_seeds(s)) for s in SPLITS)
    assert not dev & test
    assert not (dev | test) & set(TRAINING_SEEDS)
    # Every job of every protocol, perception and policy evaluation draws job_seed.
    for split in SPLITS:
        lo = job_seed(split, 0, 0)
        hi = job_seed(split, SEEDS_PER_SPLIT - 1, JOBS_PER_SEED - 1)
        assert lo in split_seeds(split) and hi in split_seeds(split)
    with pytest.raises(ConfigError, match="--seed"):
        job_seed("dev", SEEDS_PER_SPLIT, 0)
    with pytest.raises(ConfigError, match="at most"):
        job_seed("test", 0, JOBS_PER_SEED)
    with pytest.raises(ConfigError, match="unknown split"):
        job_seed("val", 0, 0)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="training seeds"):
        check_training_seed(job_seed("test", 0, 0))
