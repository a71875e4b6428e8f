"""The context-manager protocol shared by every device-like object (cameras, robots)."""

from __future__ import annotations

from types import TracebackType
from typing import Self


class Closing:
    """``with obj: ...`` calls ``obj.close()`` on the way out, even after an error."""

    def close(self) -> None:
        """Release what the object holds; the default has nothing to release."""

    def __enter__(self) -> Self:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
