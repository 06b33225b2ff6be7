"""eelpipe: a musculo-skeletal anguilliform swimming simulator (see README.md)."""

from __future__ import annotations

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("eelpipe")
except PackageNotFoundError:  # pragma: no cover - running from a source tree
    __version__ = "0+unknown"

#: bump when a change alters simulated numbers; the workflow reruns simulations when it changes
MODEL_VERSION = "8"
