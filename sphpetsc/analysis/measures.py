"""The measure kinds: what a run reports, chosen by the case's ``[measure]`` table.

:data:`MEASURE_KINDS` is the family's :class:`~sphpetsc.registry.Registry`.
Each kind is a :class:`MeasureKind` subclass registered by its own module:

- ``impact`` (sphpetsc.analysis.lengths): the Howell & Ball lengths
  (crater diameter, extension, penetration) of the last snapshot;
- ``shock`` (sphpetsc.analysis.shock): a planar impact's plateau pressure
  and shock speed;
- ``rebound`` and ``taylor`` (sphpetsc.analysis.motion): the figures of
  bodies in motion over the snapshot series.

``measure.kind`` names one; without it the kind is ``shock`` when the table
names a ``measure.flyer`` and ``impact`` otherwise (:func:`measure_kind`).
Importing the package ``sphpetsc.analysis`` registers all of them, so the
registry is full whichever analysis module is imported first.

A kind declares its metric keys (``metrics``: the keys of metrics.json, None
when the run could not be measured, with the reason under ``reason``), how
it measures a run (:meth:`MeasureKind.measure`, from the run's
:class:`Snapshots` and the resolved case dict) and what it needs of the
case's bodies and walls (:meth:`MeasureKind.check_case`, called by the case
parser). :func:`measure_run` measures a run directory by the kind of the case
it stores, :func:`measured_keys` says what a case's run reports.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from sphpetsc.analysis.casedict import CaseView
from sphpetsc.errors import CaseError
from sphpetsc.io.snapshots import list_snapshots, read_snapshot, snapshot_times
from sphpetsc.registry import Registry

__all__ = ["MEASURE_KINDS", "MeasureKind", "Snapshots", "measure_kind", "flyer", "measured_keys", "measure_run"]


class Snapshots:
    """The snapshot files of a run (sorted by time), each read once, when first asked for."""

    def __init__(self, paths: Sequence[Path]) -> None:
        self.paths = list(paths)
        self._read: dict[int, tuple[float, dict[str, np.ndarray], dict]] = {}

    @classmethod
    def of_run(cls, outdir: Path | str) -> "Snapshots":
        """The snapshots of run directory ``outdir``; CaseError if it has none."""
        paths = list_snapshots(outdir)
        if not paths:
            raise CaseError(f"{outdir}: no snapshot (snap_*.h5) to measure")
        return cls(paths)

    def __len__(self) -> int:
        return len(self.paths)

    def read(self, k: int) -> tuple[float, dict[str, np.ndarray], dict]:
        """(time, fields, meta) of snapshot ``k`` (negative: from the last)."""
        k = range(len(self.paths))[k]
        if k not in self._read:
            self._read[k] = read_snapshot(self.paths[k])
        return self._read[k]

    def series(self) -> list[tuple[float, dict[str, np.ndarray]]]:
        """(time, fields) of every snapshot, in time order."""
        return [self.read(k)[:2] for k in range(len(self.paths))]

    def times(self) -> np.ndarray:
        """The snapshots' times [s] (from their attributes; no data read)."""
        return snapshot_times(self.paths)

    def case(self) -> CaseView:
        """The resolved case dict stored in the last snapshot's meta, as a
        CaseView (a missing entry's message names the entry alone: it is the
        reason metrics.json keeps for a run that could not be measured)."""
        case = self.read(-1)[2].get("case")
        if not isinstance(case, dict):
            raise CaseError(f"{self.paths[-1]}: meta has no 'case' (the resolved case dict)")
        return CaseView(case)


class MeasureKind:
    """One kind of measurement (a class, never instantiated).

    ``name`` is its value of ``measure.kind``; ``metrics`` the keys of its
    figures in metrics.json (None when not measured, with the reason under
    ``reason``); ``implicit`` says that a case chooses it without naming it
    (``impact``, and ``shock`` by a ``measure.flyer``); ``strain_frames``
    that the run's frames show the plastic strain beside the bodies, not
    the pressure (sphpetsc.analysis.plot)."""

    name: str = ""
    metrics: tuple[str, ...] = ()
    reason: str = "not_measured"
    implicit: bool = False
    strain_frames: bool = False

    @classmethod
    def check_case(cls, bodies: Sequence[Any], walls: Sequence[Any], field: str,
                   measure: Mapping[str, Any] | None = None) -> None:
        """CaseError (one line, naming ``field``) if the case cannot be
        measured so: ``bodies`` are the case's bodies (with a ``velocity``),
        ``walls`` its walls, ``measure`` the measure table's body names
        (projectile, target, flyer). Nothing by default."""

    @classmethod
    def measure(cls, run: Snapshots, case: Mapping[str, Any]) -> dict:
        """The figures (``metrics`` and more) of the run's snapshots ``run``
        of the resolved ``case`` dict (or its CaseView). Serial."""
        raise NotImplementedError


#: the measure kinds by name (``measure.kind``); the first, the default, is ``impact``
MEASURE_KINDS: Registry[type[MeasureKind]] = Registry("measure kind", "measure.kind")


def flyer(measure: Mapping[str, Any] | None) -> str | None:
    """The body name of the (resolved) measure table's ``flyer``, the plate
    of a planar impact; None without one (the resolved case leaves it out)."""
    return (measure or {}).get("flyer")


def measure_kind(measure: Mapping[str, Any]) -> type[MeasureKind]:
    """The kind of the (resolved) measure table ``measure``: its ``kind``,
    else ``shock`` with a :func:`flyer` and ``impact`` without; CaseError
    naming the registered kinds for an unknown one."""
    kind = measure.get("kind")
    if kind is None:
        kind = "shock" if flyer(measure) is not None else "impact"
    return MEASURE_KINDS.get(kind)


def measured_keys(measure: Mapping[str, Any]) -> tuple[tuple[str, ...], str]:
    """The figures a run of the resolved ``measure`` table reports (its
    kind's metrics: the lengths, a planar shock's, or those of measure.kind),
    and the key that says why, when they could not be measured. CaseError
    naming the registered kinds for an unknown ``measure.kind``."""
    kind = measure_kind(measure)
    return kind.metrics, kind.reason


def measure_run(outdir: Path | str) -> dict:
    """The figures of a run directory by the measure kind of the case its
    last snapshot stores (:func:`measure_kind`): the lengths of the last
    snapshot (Impact, which adds ``t_s``, the snapshot time, and
    ``snapshot``, its file name), a planar impact's shock (``measure.flyer``:
    Shock), or those of a ``measure.kind`` (a rebound, a Taylor impact: the
    motion module). Serial.

    Raises CaseError if the directory has no snapshot or no case in its meta,
    or the case's kind is unknown.
    """
    run = Snapshots.of_run(outdir)
    case = run.case()
    return measure_kind(case.get("measure", {})).measure(run, case)
