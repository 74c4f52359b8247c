"""Results of a run, simulated or on the rig: dataset, metrics, summary, results folder.

One module for both jobs: ``electrolocation run`` and ``electrolocation rig run`` build their
``summary.json``, ``trajectories.nc`` and metrics here, from plain
:class:`~electrolocation.navigate.Trajectories`. The folder writer (:mod:`.folder`) checks
``--out`` before any work, writes every file atomically and the manifest last.
"""

from .dataset import trajectories_dataset
from .folder import (
    MANIFEST,
    ResultsFolder,
    atomic_path,
    atomic_write_bytes,
    atomic_write_text,
    prepare_output,
    read_manifest,
    verify_manifest,
    write_manifest,
)
from .metrics import (
    HEADING_TOLERANCE,
    LATERAL_TOLERANCE,
    metrics_with_convergence,
    trajectory_metrics,
)
from .summary import build_summary, plain, summary_table, warning_summary

__all__ = [
    "HEADING_TOLERANCE",
    "LATERAL_TOLERANCE",
    "MANIFEST",
    "ResultsFolder",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_text",
    "build_summary",
    "metrics_with_convergence",
    "plain",
    "prepare_output",
    "read_manifest",
    "summary_table",
    "trajectories_dataset",
    "trajectory_metrics",
    "verify_manifest",
    "warning_summary",
    "write_manifest",
]
