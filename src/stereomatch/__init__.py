"""stereomatch — classic stereo matching algorithms compared as in Fsian et al.

Public entry point: :func:`stereomatch.match` with ``method`` in :data:`METHODS` and ``cost`` in
:data:`COSTS` (both discovered from the ``stereomatch.methods`` / ``stereomatch.costs``
entry points, :mod:`stereomatch.registry`). Submodules: ``io`` (file formats), ``datasets``
(scene sources), ``preprocess``, ``metrics``, ``costs`` (one module per cost and the shared
cost-volume code), ``methods`` (one module per method), ``aggregation`` and ``refinement`` (the
steps every method can take), ``spec`` (what a plugin declares).
"""

from importlib.metadata import PackageNotFoundError, version

from .registry import MatchResult, match, match_result, method_options

try:  # one source: pyproject.toml's version, as installed
    __version__ = version("stereomatch")
except PackageNotFoundError:  # a source tree on sys.path without an install
    __version__ = "0+unknown"
__all__ = ["match", "match_result", "MatchResult", "METHODS", "COSTS", "PAPER_METHODS", "PAPER_COSTS",
           "method_options", "__version__"]  # fmt: skip


def __getattr__(name: str):
    if name in ("METHODS", "COSTS", "PAPER_METHODS", "PAPER_COSTS"):
        from . import registry

        return getattr(registry, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
