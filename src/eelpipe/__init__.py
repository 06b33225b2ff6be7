"""eelpipe: a musculo-skeletal anguilliform swimming simulator (see README.md)."""

from __future__ import annotations

#: the package version, its one source: pyproject.toml reads it from here (hatch's version
#: source), CHANGELOG.md's newest entry and CITATION.cff name it (tests/test_release.py)
__version__ = "0.1.0"

#: bump when a change alters simulated numbers; the workflow reruns simulations when it changes
MODEL_VERSION = "12"
