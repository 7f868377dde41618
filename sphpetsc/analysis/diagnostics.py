"""What a run measures: :func:`measure_run` of a run directory and
:func:`measured_keys` of a case, by the case's measure kind; and, in one
namespace, the measurements of the analysis modules below it.

The analysis layer, from the bottom up (each module imports only those
above it in this list):

- :mod:`.casedict`: reading the resolved case dict of a snapshot;
- :mod:`.clusters`: linked clusters of particles, a body's pieces;
- :mod:`.measures`: the measure kinds' registry (MEASURE_KINDS), their
  interface and a run's snapshots;
- :mod:`.order`: the particle order (clumping) and the close pairs;
- :mod:`.lengths`: the Howell & Ball lengths and references (kind ``impact``);
- :mod:`.shock`: a planar impact's shock (kind ``shock``);
- :mod:`.motion`: a rebound and a Taylor impact (kinds ``rebound``, ``taylor``);
- :mod:`.probes`: the pressure probe;
- this module; :mod:`.plot` and :mod:`.collapse` stand apart.

The mass, momentum and energy sums (:func:`totals`) are
sphpetsc.core.budget's (the schemes count them too). Everything here is
serial except :func:`totals` and the ``comm`` form of
:func:`pressure_probe_gid`, which work on owned arrays and are collective.
"""
from __future__ import annotations

from pathlib import Path

from sphpetsc.analysis.clusters import (  # noqa: F401  (the namespace of the measurements)
    ORDER_MIN_CLUSTER, big_clusters, body_pieces, cluster_labels, counted_particles, largest_cluster)
from sphpetsc.analysis.lengths import (  # noqa: F401
    CM, HB_CENTRE_PRESSURE_1US_GPA, LENGTHS, REFERENCE, THIS_RUN, Impact, Reference, crater_diameter,
    format_comparison, impact_frame, measure, measure_case, projectile_extent, rectangle_s_range)
from sphpetsc.analysis.measures import MEASURE_KINDS, MeasureKind, Snapshots, measure_kind  # noqa: F401
from sphpetsc.analysis.motion import (  # noqa: F401
    REBOUND_METRICS, TAYLOR_METRICS, Rebound, Taylor, measure_motion_run, measure_rebound, measure_taylor)
from sphpetsc.analysis.order import (  # noqa: F401
    ORDER_METRICS, ROW_CLASSES, STRAIN_BINS, pairing_by_row, pairing_by_strain, particle_order,
    particle_order_history, particle_order_of)
from sphpetsc.analysis.probes import pressure_probe_gid  # noqa: F401
from sphpetsc.analysis.shock import (  # noqa: F401
    SHOCK_BAND, SHOCK_MARGIN, SHOCK_METRICS, Shock, axis_depths, measure_shock, measure_shock_run, shock_front,
    shock_state)
from sphpetsc.core.budget import totals  # noqa: F401


def measured_keys(measure: dict) -> tuple[tuple[str, ...], str]:
    """The figures a run of the resolved ``measure`` table reports (its
    kind's metrics: the lengths, a planar shock's, or those of measure.kind),
    and the key that says why, when they could not be measured. CaseError
    naming the registered kinds for an unknown ``measure.kind``."""
    kind = measure_kind(measure)
    return kind.metrics, kind.reason


def measure_run(outdir: Path | str) -> dict:
    """The figures of a run directory by the measure kind of the case its
    last snapshot stores (:func:`~sphpetsc.analysis.measures.measure_kind`):
    the lengths of the last snapshot (Impact, which adds ``t_s``, the
    snapshot time, and ``snapshot``, its file name), a planar impact's shock
    (``measure.flyer``: Shock), or those of a ``measure.kind`` (a rebound, a
    Taylor impact: the motion module). Serial.

    Raises CaseError if the directory has no snapshot or no case in its meta,
    or the case's kind is unknown.
    """
    run = Snapshots.of_run(outdir)
    case = run.case()
    return measure_kind(case.get("measure", {})).measure(run, case)
