"""Segmenter model folders: safetensors weights plus a JSON manifest, checked on every load.

A model folder (a training run's ``model/`` or the shipped ``models/perception/``) holds::

    weights.safetensors   the state dict (no pickle: loading cannot run code)
    config.json           {"kind": "segmenter", "segmenter": SegmenterConfig, "sha256": ...,
                           "versions": {...}, "metrics": {...}, "training": {...}}

Writing, hashing and shipping are :data:`SEGMENTER`'s (a
:class:`~decograsp.storage.ModelFolder`); this module adds the network: loading rebuilds
it from the config and requires the weights to match it exactly (every key, every
shape). Any mismatch is one clear :class:`~decograsp.errors.CheckpointError` and nothing
is half-loaded.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch
import torchvision
from safetensors import SafetensorError
from safetensors.torch import load_file, save

from decograsp.errors import CheckpointError, ConfigError
from decograsp.perception.segmenter import Segmenter, SegmenterConfig, build_model
from decograsp.storage import ModelFolder, model_folder

WEIGHTS = "weights.safetensors"
CONFIG = "config.json"
SEGMENTER = ModelFolder(kind="segmenter", weights=WEIGHTS, required=("segmenter",), manifest=CONFIG)


def save_segmenter(
    model: torch.nn.Module,
    config: SegmenterConfig,
    folder: str | Path,
    extra: dict[str, Any] | None = None,
) -> Path:
    """Write ``weights.safetensors`` then ``config.json`` (the manifest, last) atomically.

    ``extra`` adds manifest entries (the training record) to the config and versions.
    """
    state = {k: v.detach().cpu().contiguous() for k, v in model.state_dict().items()}
    manifest = {
        "segmenter": config.as_json(),
        "versions": {
            "torch": torch.__version__.split("+")[0],
            "torchvision": torchvision.__version__.split("+")[0],
        },
        **(extra or {}),
    }
    return SEGMENTER.write(folder, save(state), manifest)


def read_manifest(folder: str | Path) -> dict[str, Any]:
    """The manifest of a model folder (not yet checked against the weights)."""
    return SEGMENTER.read_manifest(folder)


def load_segmenter(folder: str | Path, classes: tuple[str, ...] | None = None) -> Segmenter:
    """Load and verify a model folder.

    Args:
        folder: The model folder, found by :func:`~decograsp.storage.model_folder` (so
            ``models/perception`` is the shipped one from any working directory).
        classes: If given, the class list the caller expects; a different one is refused.

    Raises:
        CheckpointError: missing or truncated files, hash mismatch (tampered), weights
            that do not fit the configured architecture, or unexpected classes.
    """
    folder = model_folder(folder)
    manifest = SEGMENTER.verify(folder)
    weights = folder / WEIGHTS
    try:
        config = SegmenterConfig.from_json(manifest["segmenter"])
    except (ConfigError, TypeError) as e:
        raise CheckpointError(f"{folder / CONFIG}: bad segmenter config: {e}") from None
    if classes is not None and tuple(classes) != config.classes:
        raise CheckpointError(
            f"{folder} was trained on classes {list(config.classes)}, expected {list(classes)}"
        )
    try:
        state = load_file(weights)
    except (SafetensorError, OSError) as e:
        raise CheckpointError(f"cannot read {weights}: {e}") from None
    model = build_model(config)
    own = model.state_dict()
    missing = sorted(set(own) - set(state))
    unexpected = sorted(set(state) - set(own))
    wrong = sorted(k for k in set(own) & set(state) if own[k].shape != state[k].shape)
    if missing or unexpected or wrong:
        parts = []
        for label, keys in (
            ("missing", missing),
            ("unexpected", unexpected),
            ("wrong shape", wrong),
        ):
            if keys:
                parts.append(f"{label}: {', '.join(keys[:3])}{' ...' if len(keys) > 3 else ''}")
        raise CheckpointError(
            f"{weights} does not fit a {config.name} segmenter (" + "; ".join(parts) + ")"
        )
    model.load_state_dict(state, strict=True)
    return Segmenter(config, model)
