"""Numerical studies that test claims of the reference text with the package's solvers.

Each study is a function returning a frozen dataclass of arrays (no I/O, no plotting); figures
from them live in :mod:`electrolocation.plots`, and the write-ups in ``docs/``.

* :mod:`.mixed` — mixed conductive / non-conductive environments (§3.6.2, §4.3.1.3, §4.3.2.3,
  §5.5.1.3, §5.5.2.3): runs and tabulates its two parts,

  * :mod:`.offset` — the settled offset in a tunnel against the wall-conductivity contrast;
  * :mod:`.pair` — the electric image of a juxtaposed conductor–insulator pair;

  with the helpers they share in ``_common``.
"""

from .mixed import MixedStudy, run_mixed_study

__all__ = ["MixedStudy", "run_mixed_study"]
