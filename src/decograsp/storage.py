"""Atomic file writes: a temp file in the same folder, fsync, then ``os.replace``.

A reader (or a resumed job) therefore sees either the old file or the complete new one,
never a half-written one, even if the process is killed mid-write.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from PIL import Image


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically, creating parent folders; return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        # mkstemp makes the file private (0600); give it the usual umask-based mode.
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as indented JSON atomically."""
    return atomic_write_bytes(path, (json.dumps(obj, indent=2, sort_keys=True) + "\n").encode())


def atomic_write_image(path: str | os.PathLike[str], image: Image.Image) -> Path:
    """Write a PIL image atomically; the format follows the file extension."""
    buf = io.BytesIO()
    fmt = Image.registered_extensions().get(Path(path).suffix.lower(), "PNG")
    image.save(buf, format=fmt)
    return atomic_write_bytes(path, buf.getvalue())


def read_rgb(path: str | os.PathLike[str]) -> Any:
    """An image file as an (H, W, 3) uint8 array, fully decoded (a truncated file fails).

    Raises:
        ConfigError: a missing, unreadable or truncated image.
    """
    import numpy as np

    from decograsp.errors import ConfigError

    try:
        with Image.open(path) as im:
            im.load()
            return np.array(im.convert("RGB"))
    except (OSError, Image.UnidentifiedImageError) as e:
        raise ConfigError(f"cannot read image {path}: {e}") from None


def atomic_write_gif(
    path: str | os.PathLike[str],
    frames: list[Image.Image],
    frame_seconds: float = 0.1,
    colours: int = 48,
) -> Path:
    """Write an animated GIF of ``frames`` atomically (looping forever).

    Every frame shares the first frame's palette of ``colours`` colours, undithered:
    renders of the cell have few colours, and a shared palette keeps a GIF of hundreds
    of frames small enough to commit.
    """
    if not frames:
        raise ValueError("a GIF needs at least one frame")
    palette = frames[0].convert("RGB").quantize(colors=colours, method=Image.Quantize.MEDIANCUT)
    q = [f.convert("RGB").quantize(palette=palette, dither=Image.Dither.NONE) for f in frames]
    buf = io.BytesIO()
    q[0].save(
        buf,
        format="GIF",
        save_all=True,
        append_images=q[1:],
        duration=round(frame_seconds * 1000),
        loop=0,
        optimize=True,
    )
    return atomic_write_bytes(path, buf.getvalue())


def sha256_file(path: str | os.PathLike[str]) -> str:
    """Hex SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with Path(path).open("rb") as f:
        for chunk in iter(lambda: f.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def read_manifest(path: str | os.PathLike[str], kind: str) -> dict[str, Any]:
    """Read a model folder's JSON manifest and check its ``kind``.

    Raises:
        CheckpointError: missing file, invalid JSON, or another kind of model.
    """
    from decograsp.errors import CheckpointError

    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path} not found: not a {kind} folder")
    try:
        manifest = json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise CheckpointError(f"{path} is not valid JSON: {e}") from None
    if not isinstance(manifest, dict) or manifest.get("kind") != kind:
        raise CheckpointError(f"{path} does not describe a {kind}")
    return manifest


# The shipped models, by the names that run records keep (see :func:`model_folder`).
SHIPPED_PERCEPTION = "models/perception"
SHIPPED_POLICY = "models/policy"


def model_folder(path: str | os.PathLike[str]) -> Path:
    """Where a model folder named ``path`` is.

    A path that exists as given (absolute, or relative to the working directory) is that
    folder. A relative one that does not is looked up under the decograsp checkout (or
    ``$DECOGRASP_HOME``), where ``models/`` holds the shipped models: so
    :data:`SHIPPED_POLICY` is the shipped policy from any working directory.

    Raises:
        CheckpointError: neither place holds it.
    """
    from decograsp.errors import CheckpointError

    given = Path(path)
    if given.exists() or given.is_absolute():
        return given
    home = Path(os.environ.get("DECOGRASP_HOME") or Path(__file__).resolve().parents[2])
    if (home / given).exists():
        return home / given
    raise CheckpointError(f"no model folder {given} (looked in {Path.cwd()} and {home})")
