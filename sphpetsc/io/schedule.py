"""The ``[output]`` section: where a run writes, and when (snapshots,
progress lines, checkpoints)."""
from __future__ import annotations

from typing import Any, Mapping

from sphpetsc.errors import quote
from sphpetsc.settings import Setting, declare


def _printable_path(directory: str, values: Mapping[str, Any]) -> str | None:
    if not directory.strip() or any(not ch.isprintable() for ch in directory):
        return f"must be a non-empty printable path (got {quote(directory)}); give the output directory"
    return None


def _times_within_run(times: tuple[float, ...], values: Mapping[str, Any]) -> str | None:
    """Snapshot times ascending in (0, t_end], not with ``every``."""
    t_end = values["t_end"]
    for k, tk in enumerate(times):
        if not 0 < tk <= t_end:
            return f"times[{k}] = {tk!r} is not in (0, numerics.t_end = {t_end!r}]; give snapshot times within the run"
        if k and not tk > times[k - 1]:
            return (f"must be strictly ascending (got {tk!r} after {times[k - 1]!r}); sort the snapshot times "
                    f"and drop duplicates")
    return None


def _one_schedule(every: float, values: Mapping[str, Any]) -> str | None:
    if values["times"] and every > 0:
        return "give either output.times or output.every, not both; remove one"
    return None


declare(
    "output",
    Setting("directory", "str", "the run's output directory", default="runs/ + the case name",
            check=_printable_path, default_from=lambda v: f"runs/{v['case_name']}"),
    Setting("times", "floats", "the snapshot times", unit="s", default=(), example="[2e-6, 4e-6]",
            check=_times_within_run),
    Setting("every", "float", "the interval between snapshots (0: none)", unit="s", default=0.0, low=0.0,
            check=_one_schedule),
    Setting("progress_every", "float", "the wall-clock time between progress lines", unit="s", default=2.0,
            low=0.0, low_open=True),
    Setting("vtu", "bool", "whether VTU files are written beside the HDF5 snapshots", default=False),
    Setting("checkpoint_every", "int", "the checkpoint interval in steps (0: none)", default=0, low=0),
)
