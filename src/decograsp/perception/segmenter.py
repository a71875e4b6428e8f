"""The segmenter: torchvision's Mask R-CNN in two named configurations.

- ``lite`` (default, sized for a CPU): ResNet-18 trunk up to its stride-16 stage with
  GroupNorm (trainable from scratch with small batches), a 128-channel FPN over strides
  4/8/16 plus a pooled stride-32 level, anchors for tabletop objects of 15-150 px
  including elongated ones, slim box and mask heads, RPN/ROI sampling sized for up to
  ~15 objects, working resolution 320x320.
- ``paper``: torchvision's standard ResNet-50-FPN Mask R-CNN at 600x600, as in the paper
  (BatchNorm, all layers trainable).

Both train from scratch (no download ever); ``init_weights`` loads a local torchvision
checkpoint where its tensors fit.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn
from torchvision.models import resnet18
from torchvision.models.detection import MaskRCNN, maskrcnn_resnet50_fpn
from torchvision.models.detection.anchor_utils import AnchorGenerator
from torchvision.models.detection.backbone_utils import BackboneWithFPN
from torchvision.models.detection.faster_rcnn import FastRCNNPredictor, TwoMLPHead
from torchvision.models.detection.mask_rcnn import MaskRCNNHeads, MaskRCNNPredictor
from torchvision.models.detection.rpn import RPNHead
from torchvision.ops import MultiScaleRoIAlign
from torchvision.ops.feature_pyramid_network import LastLevelMaxPool

from decograsp.errors import CheckpointError, ConfigError
from decograsp.types import Instance


@dataclass(frozen=True)
class SegmenterConfig:
    """Architecture and working resolution of a segmenter.

    Attributes:
        name: ``lite`` or ``paper``.
        classes: Class names; label ``k + 1`` is ``classes[k]``, 0 is the background.
        image_size: Images are resized to this square size before the network.
        backbone: ``resnet18_c4`` (lite) or ``resnet50_fpn`` (paper).
        fpn_channels: Channels of the feature pyramid.
        anchor_sizes: Anchor size per pyramid level, pixels at the working resolution.
        aspect_ratios: Anchor height/width ratios (elongated objects need 1:4).
        rpn_pre_nms_train: Proposals kept before NMS per level, training.
        rpn_post_nms_train: Proposals kept after NMS, training.
        rpn_pre_nms_test: Same at inference.
        rpn_post_nms_test: Same at inference.
        rpn_batch: Anchors sampled per image for the RPN loss.
        box_batch: ROIs sampled per image for the box and mask losses.
        box_head_dim: Width of the box head's two MLP layers.
        mask_head_layers: Channels of the mask head's conv layers.
        detections_per_image: Detections returned per image at most.
        score_threshold: Detections below this score are dropped by the network.
    """

    name: str = "lite"
    classes: tuple[str, ...] = ()
    image_size: int = 320
    backbone: str = "resnet18_c4"
    fpn_channels: int = 128
    anchor_sizes: tuple[int, ...] = (16, 32, 64, 128)
    aspect_ratios: tuple[float, ...] = (0.25, 0.5, 1.0, 2.0, 4.0)
    rpn_pre_nms_train: int = 1000
    rpn_post_nms_train: int = 400
    rpn_pre_nms_test: int = 500
    rpn_post_nms_test: int = 150
    rpn_batch: int = 128
    box_batch: int = 128
    box_head_dim: int = 256
    mask_head_layers: tuple[int, ...] = (128, 128, 128, 128)
    detections_per_image: int = 30
    score_threshold: float = 0.05

    def as_json(self) -> dict[str, Any]:
        """JSON-ready fields (tuples as lists)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}

    @classmethod
    def from_json(cls, data: Any) -> SegmenterConfig:
        """Inverse of :meth:`as_json`, every field checked.

        A model's config must name every field (a default filled in silently could
        differ from the one it was trained with) and nothing else.

        Raises:
            ConfigError: not a JSON object, unknown or missing keys, or a field of the
                wrong type or range (the message names the field).
        """
        if not isinstance(data, dict):
            raise ConfigError(f"must be a JSON object, got {type(data).__name__}")
        known = set(cls.__dataclass_fields__)
        extra, missing = set(data) - known, known - set(data)
        if extra:
            raise ConfigError(f"unknown keys: {', '.join(sorted(map(str, extra)))}")
        if missing:
            raise ConfigError(f"missing keys: {', '.join(sorted(missing))}")
        for key, (valid, what) in _FIELD_RULES.items():
            if not valid(data[key]):
                raise ConfigError(f"field {key!r} must be {what}, got {data[key]!r:.80}")
        return cls(**{k: tuple(v) if isinstance(v, list) else v for k, v in data.items()})


def _count(value: Any, low: int = 1, high: int = 100_000) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and low <= value <= high


def _counts(value: Any) -> bool:
    return isinstance(value, list) and len(value) > 0 and all(_count(v) for v in value)


def _number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _names(value: Any) -> bool:
    return (
        isinstance(value, list)
        and len(value) > 0
        and all(isinstance(v, str) and v.strip() == v != "" for v in value)
        and len(set(value)) == len(value)
    )


BACKBONES = ("resnet18_c4", "resnet50_fpn")
_COUNT = "an integer from 1 to 100000"
# What each field of a config read from a file must be (see SegmenterConfig.from_json).
_FIELD_RULES: dict[str, tuple[Callable[[Any], bool], str]] = {
    "name": (lambda v: isinstance(v, str) and v != "", "a non-empty string"),
    "classes": (_names, "a non-empty list of distinct, non-empty class names"),
    "image_size": (lambda v: _count(v, 32, 4096), "an integer from 32 to 4096"),
    "backbone": (lambda v: isinstance(v, str) and v in BACKBONES, f"one of {BACKBONES}"),
    "fpn_channels": (lambda v: _count(v, 2, 4096), "an integer from 2 to 4096"),
    "anchor_sizes": (_counts, f"a non-empty list, each {_COUNT}"),
    "aspect_ratios": (
        lambda v: isinstance(v, list) and len(v) > 0 and all(_number(r) and r > 0 for r in v),
        "a non-empty list of positive numbers",
    ),
    **{
        key: (_count, _COUNT)
        for key in (
            "rpn_pre_nms_train",
            "rpn_post_nms_train",
            "rpn_pre_nms_test",
            "rpn_post_nms_test",
            "rpn_batch",
            "box_batch",
            "box_head_dim",
            "detections_per_image",
        )
    },
    "mask_head_layers": (_counts, f"a non-empty list, each {_COUNT}"),
    "score_threshold": (lambda v: _number(v) and 0.0 <= v <= 1.0, "a number in [0, 1]"),
}


PRESETS: dict[str, SegmenterConfig] = {
    "lite": SegmenterConfig(),
    "paper": SegmenterConfig(
        name="paper",
        image_size=600,
        backbone="resnet50_fpn",
        fpn_channels=256,
        anchor_sizes=(32, 64, 128, 256, 512),
        aspect_ratios=(0.5, 1.0, 2.0),
        rpn_pre_nms_train=2000,
        rpn_post_nms_train=2000,
        rpn_pre_nms_test=1000,
        rpn_post_nms_test=1000,
        rpn_batch=256,
        box_batch=512,
        box_head_dim=1024,
        mask_head_layers=(256, 256, 256, 256),
        detections_per_image=100,
    ),
}


def preset(name: str, classes: tuple[str, ...]) -> SegmenterConfig:
    """The named configuration for ``classes``."""
    if name not in PRESETS:
        raise ConfigError(f"unknown segmenter config {name!r}; use one of {', '.join(PRESETS)}")
    if not classes:
        raise ConfigError("a segmenter needs at least one class")
    return replace(PRESETS[name], classes=tuple(classes))


def _group_norm(channels: int) -> nn.GroupNorm:
    return nn.GroupNorm(min(32, channels // 2), channels)


def build_model(config: SegmenterConfig) -> MaskRCNN:
    """Build the (untrained) Mask R-CNN of ``config``. Never downloads anything."""
    num_classes = len(config.classes) + 1
    size = config.image_size
    if config.backbone == "resnet50_fpn":
        return maskrcnn_resnet50_fpn(
            weights=None,
            weights_backbone=None,
            num_classes=num_classes,
            trainable_backbone_layers=5,
            min_size=size,
            max_size=size,
            rpn_pre_nms_top_n_train=config.rpn_pre_nms_train,
            rpn_post_nms_top_n_train=config.rpn_post_nms_train,
            rpn_pre_nms_top_n_test=config.rpn_pre_nms_test,
            rpn_post_nms_top_n_test=config.rpn_post_nms_test,
            rpn_batch_size_per_image=config.rpn_batch,
            box_batch_size_per_image=config.box_batch,
            box_detections_per_img=config.detections_per_image,
            box_score_thresh=config.score_threshold,
        )
    if config.backbone != "resnet18_c4":
        raise ConfigError(f"unknown backbone {config.backbone!r}")
    trunk = resnet18(weights=None, norm_layer=_group_norm)
    c = config.fpn_channels
    backbone = BackboneWithFPN(
        trunk,
        return_layers={"layer1": "0", "layer2": "1", "layer3": "2"},
        in_channels_list=[64, 128, 256],
        out_channels=c,
        extra_blocks=LastLevelMaxPool(),
    )
    levels = ["0", "1", "2"]
    anchors = AnchorGenerator(
        sizes=tuple((s,) for s in config.anchor_sizes),
        aspect_ratios=(config.aspect_ratios,) * len(config.anchor_sizes),
    )
    if len(config.anchor_sizes) != len(levels) + 1:
        raise ConfigError("lite backbone has 4 pyramid levels: give 4 anchor sizes")
    mask_layers = list(config.mask_head_layers)
    return MaskRCNN(
        backbone,
        num_classes=None,
        min_size=size,
        max_size=size,
        rpn_anchor_generator=anchors,
        rpn_head=RPNHead(c, anchors.num_anchors_per_location()[0]),
        rpn_pre_nms_top_n_train=config.rpn_pre_nms_train,
        rpn_post_nms_top_n_train=config.rpn_post_nms_train,
        rpn_pre_nms_top_n_test=config.rpn_pre_nms_test,
        rpn_post_nms_top_n_test=config.rpn_post_nms_test,
        rpn_batch_size_per_image=config.rpn_batch,
        box_roi_pool=MultiScaleRoIAlign(levels, output_size=7, sampling_ratio=2),
        box_head=TwoMLPHead(c * 7 * 7, config.box_head_dim),
        box_predictor=FastRCNNPredictor(config.box_head_dim, num_classes),
        box_batch_size_per_image=config.box_batch,
        box_detections_per_img=config.detections_per_image,
        box_score_thresh=config.score_threshold,
        mask_roi_pool=MultiScaleRoIAlign(levels, output_size=14, sampling_ratio=2),
        mask_head=MaskRCNNHeads(c, mask_layers, 1, norm_layer=_group_norm),
        mask_predictor=MaskRCNNPredictor(mask_layers[-1], mask_layers[-1], num_classes),
    )


def load_init_weights(model: nn.Module, path: str | Path) -> tuple[int, int]:
    """Copy the tensors of a local checkpoint that fit ``model`` (same name and shape).

    Accepts a ``.safetensors`` file (such as ``models/perception/weights.safetensors``,
    to fine-tune the shipped model) or a torch file holding a state dict or a dict with
    a ``model`` entry, loaded with ``weights_only=True``. Returns ``(copied, skipped)``.

    Raises:
        CheckpointError: if the file is missing or unreadable, or nothing fits.
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"init weights {path} not found")
    try:
        if path.suffix == ".safetensors":  # e.g. a shipped decograsp model, to fine-tune
            from safetensors.torch import load_file

            state = load_file(path)
        else:
            # A torchvision checkpoint the user points at exists only as a torch file, so
            # it is read by torch's restricted unpickler (tensors and plain containers
            # only, no code); decograsp's own weights go through safetensors above.
            state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch and safetensors raise many types for bad files
        raise CheckpointError(f"cannot read init weights {path}: {e}") from None
    if isinstance(state, dict) and "model" in state and isinstance(state["model"], dict):
        state = state["model"]
    own = model.state_dict()
    fits = {k: v for k, v in state.items() if k in own and own[k].shape == v.shape}
    if not fits:
        raise CheckpointError(f"no tensor of {path} fits this architecture")
    model.load_state_dict(fits, strict=False)
    return len(fits), len(state) - len(fits)


@dataclass
class Segmenter:
    """A trained segmenter ready for inference on RGB frames.

    Attributes:
        config: Architecture, classes and resolution.
        model: The network (kept in eval mode).
        score_threshold: Instances below this score are not returned.
        mask_threshold: Pixel probability above which a pixel is in the mask.
    """

    config: SegmenterConfig
    model: MaskRCNN
    score_threshold: float = 0.5
    mask_threshold: float = 0.5
    last_infer_ms: float = field(default=0.0, init=False)

    def __post_init__(self) -> None:
        self.model.eval()

    @torch.inference_mode()
    def predict(self, rgb: NDArray[np.uint8], full_masks: bool = True) -> list[Instance]:
        """Instances in an RGB image (H, W, 3) uint8.

        Args:
            rgb: The image.
            full_masks: Resize the masks to the input resolution (for metrics and
                figures). ``False`` keeps them at the working resolution with their
                :attr:`~decograsp.types.Instance.scale`: the control loop's poses need no
                more, and the resize plus PCA on full-size masks make a control step
                about 1.2x slower (``benchmarks/loop_latency.py``).
        """
        if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
            raise ConfigError(f"expected an (H, W, 3) uint8 image, got {rgb.shape} {rgb.dtype}")
        h, w = rgb.shape[:2]
        t0 = time.perf_counter()
        x = torch.from_numpy(rgb).permute(2, 0, 1).float().div_(255.0)
        size = self.config.image_size
        small = nn.functional.interpolate(
            x[None], size=(size, size), mode="bilinear", antialias=True, align_corners=False
        )[0]
        # Boxes under the threshold would be discarded anyway: dropping them inside the
        # network spares the mask head (the dominant cost on a CPU) from computing them.
        self.model.roi_heads.score_thresh = self.score_threshold
        out = self.model([small])[0]
        keep = out["scores"] >= self.score_threshold
        masks = out["masks"][keep]
        sx, sy = w / size, h / size
        scale = (1.0, 1.0) if full_masks else (sx, sy)
        if len(masks) and full_masks:
            masks = nn.functional.interpolate(
                masks, size=(h, w), mode="bilinear", align_corners=False
            )
        instances = []
        for box, label, score, mask in zip(
            out["boxes"][keep], out["labels"][keep], out["scores"][keep], masks, strict=True
        ):
            x0, y0, x1, y1 = box.tolist()
            instances.append(
                Instance(
                    class_name=self.config.classes[int(label) - 1],
                    score=float(score),
                    mask=(mask[0] > self.mask_threshold).numpy(),
                    box=(x0 * sx, y0 * sy, x1 * sx, y1 * sy),
                    scale=scale,
                )
            )
        self.last_infer_ms = 1000 * (time.perf_counter() - t0)
        return instances
