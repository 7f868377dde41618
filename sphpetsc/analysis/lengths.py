"""Howell & Ball impact lengths, the reference table, and the ``impact``
measure kind.

The measurement functions are pure numpy on *whole-problem* arrays (gathered,
e.g. read back from a snapshot) and take plain geometric parameters; the
adapter :func:`measure_case` reads those from the resolved case dict stored
in every snapshot (``meta["case"]``), and the kind :class:`Impact` measures
the last snapshot of a run (a case without ``measure.kind`` and without
``measure.flyer``).

Geometry conventions (see docs in :func:`impact_frame`):

- impact direction ``d``: the unit vector of the projectile's initial
  velocity (it moves towards the target);
- axial coordinate ``s = x . d``; lateral coordinate ``q = (x - c) . t`` with
  ``c`` the projectile's initial centre and ``t = (-d_y, d_x)`` in 2D; in 3D
  two perpendicular lateral directions t_1, t_2 (each a cut through the
  impact axis, like the 2D plane, :func:`impact_frame`);
- the target is a rectangle (a box in 3D); its original front (impact) face is
  ``s_front = min(s(corners))`` and its mid-plane is
  ``s_mid = (min(s(corners)) + max(s(corners))) / 2``.

Robustness (the benchmark's lengths must ignore stray particles; docs/VALIDATION.md):
particles are linked into clusters when closer than ``2 h0``
(sphpetsc.analysis.clusters). Target debris = target clusters smaller than
1 % of the target particles; projectile strays = projectile particles outside
its largest cluster. Lengths are returned in cm, as published.

How much of each body was measured (beside the lengths, in :func:`measure`
and so in metrics.json; issue 35):

- ``projectile_cluster_share``: the share of the projectile's particles in
  its largest cluster, the one L_exten and L_proj are measured on
  (``1 - n_projectile_stray / n_projectile``);
- ``target_cluster_share``: the share of the target's particles in its
  clusters of at least 1 % of it, those d_cra is measured on
  (``1 - n_target_debris / n_target``);
- ``projectile_fragments``, ``target_fragments``: the number of the body's
  clusters holding at least 1 % of its particles (at least
  ``ceil(0.01 n)``, the debris threshold above and the particle order's
  pieces, sphpetsc.analysis.clusters.ORDER_MIN_CLUSTER);
- ``projectile_extent_p01_p99_cm``: the projectile's extent along the impact
  direction over *all* its particles, the 99th minus the 1st percentile of
  ``s`` (cm; L_exten's units and direction, but no cluster).

In RZ the shares, the fragments' threshold and the percentiles weigh each
particle by its ring's mass (the per-radian m,
``GeometryMode.material_weights``): counted in particles they would be
shares of the section's area. In plane strain and 3D a body's particles
carry equal masses and are counted.

A share is NaN and a count 0 for a body without particles. A length taken
from a cluster holding less than :data:`MIN_CLUSTER_SHARE` of its body is
marked in the length tables (:func:`share_of`, :func:`marked`).

Body ids: the ``body`` field holds the index of the body in the case's
``bodies`` list (0-based) unless a body dict carries an explicit ``"id"``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping, Sequence

import numpy as np

from sphpetsc.analysis.casedict import CaseView, named_body
from sphpetsc.analysis.clusters import ORDER_MIN_CLUSTER, big_clusters, cluster_labels, largest_cluster
from sphpetsc.analysis.measures import MEASURE_KINDS, MeasureKind, Snapshots, flyer
from sphpetsc.analysis.order import particle_order_of
from sphpetsc.core.geometry import geometry_mode
from sphpetsc.errors import CaseError, fail

__all__ = ["CM", "Reference", "REFERENCE", "HB_CENTRE_PRESSURE_1US_GPA", "THIS_RUN", "format_comparison",
           "impact_frame", "rectangle_s_range", "crater_diameter", "projectile_extent", "fragments",
           "percentile_extent", "LENGTHS", "COVERAGE", "MIN_CLUSTER_SHARE", "SHARE_MARK", "SHARE_NOTE",
           "SHARE_NOTE_DERIVED", "SHARE_NOTE_UNKNOWN", "share_of", "share_text", "below", "marked", "share_note", "measure", "measure_case",
           "Impact"]

CM = 100.0  # m -> cm


# ---------------------------------------------------------------------------
# reference values (Howell & Ball benchmark, Al projectile on Al target, cm;
# docs/VALIDATION.md)
# ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Reference:
    key: str
    method: str
    d_cra_cm: float
    L_exten_cm: float
    L_proj_cm: float


REFERENCE: tuple[Reference, ...] = (
    Reference("HB", "HB (Lagrangian free-Lagrange Godunov)", 1.9, 0.7, 2.0),
    Reference("SPH-projection", "SPH-projection (the method paper)", 1.9, 0.7, 1.9),
    Reference("SAV1", "SPH, standard artificial viscosity (SAV1)", 2.0, 0.7, 1.8),
    Reference("SAV2", "SPH, standard artificial viscosity (SAV2)", 1.9, 0.7, 1.8),
    Reference("BAL", "SPH, Balsara-limited viscosity (BAL)", 2.0, 0.7, 1.8),
    Reference("MON", "SPH, Morris-Monaghan viscosity (MON)", 2.0, 0.8, 2.0),
    Reference("CON", "contact SPH, Riemann-based, no AV (CON)", 2.1, 0.7, 1.9),
)

#: Howell & Ball's pressure at the projectile centre at 1 us, Al on Al [GPa]
HB_CENTRE_PRESSURE_1US_GPA = 18.6
"""Howell & Ball benchmark, aluminium on aluminium at 8 us (docs/VALIDATION.md); HB is the main reference."""

THIS_RUN = "sphpetsc (this run)"


def format_comparison(metrics: dict, title: str | None = None) -> str:
    """Text table (cm) of the reference methods and the measured ``metrics``.

    ``metrics`` has ``d_cra_cm``, ``L_exten_cm``, ``L_proj_cm`` (missing or
    None shown as "-"), optionally ``t_s``. The last row is
    "sphpetsc (this run)", followed by its difference from HB.
    """
    def cell(v: Any) -> str:
        if v is None or (isinstance(v, float) and not np.isfinite(v)):
            return "-"
        return f"{float(v):.2f}"

    keys = ("d_cra_cm", "L_exten_cm", "L_proj_cm")
    rows = [(r.method, *(f"{getattr(r, k):.1f}" for k in keys)) for r in REFERENCE]
    mine = tuple(metrics.get(k) for k in keys)
    rows.append((THIS_RUN, *(cell(v) for v in mine)))
    hb = REFERENCE[0]
    diff = tuple(None if v is None else float(v) - getattr(hb, k) for v, k in zip(mine, keys))
    rows.append(("  difference from HB", *(("-" if v is None or not np.isfinite(v) else f"{v:+.2f}") for v in diff)))
    head = ("method", "d_cra (cm)", "L_exten (cm)", "L_proj (cm)")
    w0 = max(len(head[0]), *(len(r[0]) for r in rows))
    ws = [max(len(head[i]), *(len(r[i]) for r in rows)) for i in (1, 2, 3)]

    def line(r: Sequence[str]) -> str:
        return "  ".join([r[0].ljust(w0)] + [r[i + 1].rjust(ws[i]) for i in range(3)])

    out = []
    t = metrics.get("t_s")
    out.append(title or ("Howell & Ball, Al on Al" + (f", t = {t * 1e6:.3g} us" if t is not None else "")))
    out.append(line(head))
    out.append("  ".join(["-" * w0] + ["-" * w for w in ws]))
    out.extend(line(r) for r in rows[:-2])
    out.append("  ".join(["-" * w0] + ["-" * w for w in ws]))
    out.extend(line(r) for r in rows[-2:])
    extra = [f"{k} = {metrics[k]}" for k in ("n_target_debris", "n_projectile_stray") if k in metrics]
    if extra:
        out.append("ignored: " + ", ".join(extra))
    return "\n".join(out) + "\n"


# ---------------------------------------------------------------------------
# geometry
# ---------------------------------------------------------------------------

def impact_frame(velocity: Sequence[float], centre: Sequence[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(d, t, c): impact direction, the lateral directions, and the origin c.

    ``d`` is the unit vector of the projectile's initial ``velocity``
    (dim components); ``t`` its perpendicular (-d_y, d_x) in 2D, in 3D the
    (2, 3) rows t_1, t_2 completing d to a right-handed orthonormal frame
    (t_1 along the coordinate axis least aligned with d, made normal to it);
    raises CaseError for a zero velocity.
    """
    v = np.asarray(velocity, dtype=float).reshape(-1)
    speed = float(np.linalg.norm(v))
    if not np.isfinite(speed) or speed == 0.0:
        raise CaseError(f"projectile velocity {v.tolist()} has no direction: cannot define the impact axis")
    d = v / speed
    c = np.asarray(centre, dtype=float).reshape(len(v))
    if len(v) == 2:
        return d, np.array([-d[1], d[0]]), c
    e = np.eye(3)[int(np.argmin(np.abs(d)))]
    t1 = e - (e @ d) * d
    t1 /= np.linalg.norm(t1)
    return d, np.stack([t1, np.cross(d, t1)]), c


def rectangle_s_range(lower: Sequence[float], upper: Sequence[float], d: np.ndarray) -> tuple[float, float]:
    """(min, max) of s = x . d over the corners of the rectangle (box) [lower, upper]."""
    lo, up = np.asarray(lower, float), np.asarray(upper, float)
    corners = np.array([[(lo, up)[b >> k & 1][k] for k in range(len(lo))] for b in range(1 << len(lo))])
    s = corners @ d
    return float(s.min()), float(s.max())


# ---------------------------------------------------------------------------
# the three measurements (SI in, metres out)
# ---------------------------------------------------------------------------

#: a snapshot's per-particle mass field (sphpetsc.core.particles.FIELDS)
MASS_FIELD = "m"
#: target clusters below this share of the target's particles are debris (d_cra ignores them)
DEBRIS_SHARE = 0.01


def crater_diameter(
    x_target: np.ndarray,
    d: np.ndarray,
    t: np.ndarray,
    c: np.ndarray,
    s_mid: float,
    h0: float,
    dx: float,
    link: float | None = None,
    min_cluster_fraction: float = DEBRIS_SHARE,
) -> tuple[float, int]:
    """Crater diameter (m) at the plate's original mid-plane, and the debris count.

    Method: link the target particles into clusters (distance < ``link``,
    default 2 h0) and drop clusters with fewer than ``min_cluster_fraction``
    of the target particles (debris). Of the rest, take those in the band
    ``|s - s_mid| < h0``; with lateral coordinate q, the diameter is
    ``min(q | q > 0) - max(q | q < 0)``, the gap between the innermost
    particles on either side of the axis. If a band particle lies within
    ``|q| < dx`` the plate is not perforated there and the result is 0. If one
    side has no band particle at all the result is NaN. In 3D (``t`` (2, 3),
    :func:`impact_frame`) the same in each of the two cuts through the axis,
    the band particles within h0 of the cut's plane, and the mean of the two.
    """
    x_target = np.asarray(x_target, float).reshape(-1, len(d))
    n = x_target.shape[0]
    if n == 0:
        return float("nan"), 0
    link = 2.0 * h0 if link is None else link
    keep = big_clusters(x_target, link, max(1, int(np.ceil(min_cluster_fraction * n))))
    n_debris = int(n - keep.sum())
    xs = x_target[keep]
    s = xs @ d
    band = np.abs(s - s_mid) < h0
    if t.ndim == 1:
        return _gap((xs - c) @ t, band, dx), n_debris
    lateral = (xs - c) @ t.T  # (n, 2): the coordinates along t_1, t_2
    cuts = [_gap(lateral[:, k], band & (np.abs(lateral[:, 1 - k]) < h0), dx) for k in range(2)]
    return float(np.mean(cuts)), n_debris


def _gap(q: np.ndarray, band: np.ndarray, dx: float) -> float:
    """min(q | q > 0) - max(q | q < 0) of the ``band`` particles' lateral
    coordinates ``q`` [m]: 0 with one within dx of the axis, NaN with a side empty."""
    qb = q[band]
    if np.any(np.abs(qb) < dx):
        return 0.0
    pos, neg = qb[qb > 0], qb[qb < 0]
    if pos.size == 0 or neg.size == 0:
        return float("nan")
    return float(pos.min() - neg.max())


def projectile_extent(x_proj: np.ndarray, d: np.ndarray, link: float) -> tuple[float, float, float, int]:
    """(s_min, s_max, length, n_stray) of the projectile's largest connected cluster (m).

    The cluster links projectile particles closer than ``link`` (2 h0 by
    convention); particles outside it are strays, counted and ignored.
    NaNs if there are no projectile particles.
    """
    x_proj = np.asarray(x_proj, float).reshape(-1, len(d))
    if x_proj.shape[0] == 0:
        return float("nan"), float("nan"), float("nan"), 0
    main = largest_cluster(x_proj, link)
    s = x_proj[main] @ d
    lo, hi = float(s.min()), float(s.max())
    return lo, hi, hi - lo, int(x_proj.shape[0] - main.sum())


def fragments(x_body: np.ndarray, link: float, min_fraction: float = ORDER_MIN_CLUSTER,
              weights: np.ndarray | None = None) -> int:
    """The number of clusters (linked closer than ``link``) of one body's
    particles that hold at least ``ceil(min_fraction n)`` of its ``n``
    particles (0 without particles); with ``weights`` (each particle's share
    of the body's material, :meth:`GeometryMode.material_weights`) at least
    ``min_fraction`` of their sum."""
    x_body = np.asarray(x_body, float)
    n = x_body.shape[0]
    if n == 0:
        return 0
    labels = cluster_labels(x_body, link)
    if weights is None:
        return int(np.count_nonzero(np.bincount(labels) >= max(1, int(np.ceil(min_fraction * n)))))
    held = np.bincount(labels, weights=weights)
    return int(np.count_nonzero(held >= min_fraction * held.sum()))


def percentile_extent(x_body: np.ndarray, d: np.ndarray, low: float = 1.0, high: float = 99.0,
                      weights: np.ndarray | None = None) -> float:
    """The extent (m) along ``d`` of all of a body's particles: the ``high``
    minus the ``low`` percentile of ``s = x . d`` (NaN without particles);
    with ``weights`` the percentiles of the material (each particle's weight
    centred on its s, the cumulative share interpolated)."""
    x_body = np.asarray(x_body, float).reshape(-1, len(d))
    if x_body.shape[0] == 0:
        return float("nan")
    s = x_body @ d
    if weights is None:
        lo, hi = np.percentile(s, [low, high])
    else:
        order = np.argsort(s, kind="stable")
        w = np.asarray(weights, float)[order]
        share = (np.cumsum(w) - 0.5 * w) / w.sum()
        lo, hi = np.interp([low / 100.0, high / 100.0], share, s[order])
    return float(hi - lo)


def held_share(keep: np.ndarray, weights: np.ndarray | None) -> float:
    """The share of a body that the particles ``keep`` (a mask) hold: of its
    particles, or with ``weights`` of their sum (NaN without particles)."""
    if keep.size == 0:
        return float("nan")
    if weights is None:
        return float(keep.sum() / keep.size)
    return float(np.sum(weights[keep]) / np.sum(weights))


#: the benchmark lengths of :func:`measure` (cm)
LENGTHS = ("d_cra_cm", "L_exten_cm", "L_proj_cm")
#: how much of each body the lengths were measured on (module docstring)
COVERAGE = ("projectile_cluster_share", "projectile_fragments", "projectile_extent_p01_p99_cm",
            "target_cluster_share", "target_fragments")


def measure(
    x: np.ndarray,
    body: np.ndarray,
    *,
    projectile_id: int,
    target_id: int,
    velocity: Sequence[float],
    centre: Sequence[float],
    target_lower: Sequence[float],
    target_upper: Sequence[float],
    dx: float,
    h0: float,
    weights: np.ndarray | None = None,
) -> dict:
    """d_cra, L_exten, L_proj (cm) of whole-problem arrays ``x`` (N, dim), ``body`` (N,).

    ``velocity`` and ``centre`` are the projectile's *initial* velocity and
    centre, ``target_lower``/``target_upper`` the target rectangle's original
    corners. See :func:`crater_diameter` (d_cra) and :func:`projectile_extent`
    (L_exten = s_max - s_min of the projectile's largest cluster,
    L_proj = its s_max - s_front). Also returns the ignored particle counts
    ``n_target_debris`` and ``n_projectile_stray``, the bodies' particle
    counts, and how much of each body was measured (COVERAGE, see the module
    docstring): shares of the particles, or with ``weights`` (N,) of the
    material they hold (:meth:`GeometryMode.material_weights`, an RZ run's
    per-radian masses).
    """
    x = np.asarray(x, float).reshape(-1, len(velocity))
    body = np.asarray(body).reshape(-1)
    d, t, c = impact_frame(velocity, centre)
    s_lo, s_hi = rectangle_s_range(target_lower, target_upper, d)
    s_front, s_mid = s_lo, 0.5 * (s_lo + s_hi)
    link = 2.0 * h0
    x_target, x_proj = x[body == target_id], x[body == projectile_id]
    d_cra, n_debris = crater_diameter(x_target, d, t, c, s_mid, h0, dx, link=link)
    _, s_max, L_ext, n_stray = projectile_extent(x_proj, d, link)
    n_target, n_proj = len(x_target), len(x_proj)
    w_target, w_proj = (None, None) if weights is None else (weights[body == target_id], weights[body == projectile_id])
    proj_share, target_share = ((n_proj - n_stray) / n_proj if n_proj else float("nan"),
                                (n_target - n_debris) / n_target if n_target else float("nan"))
    if weights is not None:  # the same clusters, weighed by their material
        proj_share = held_share(largest_cluster(x_proj, link) if n_proj else np.zeros(0, bool), w_proj)
        target_share = held_share(big_clusters(x_target, link, max(1, int(np.ceil(DEBRIS_SHARE * n_target))))
                                  if n_target else np.zeros(0, bool), w_target)
    return {
        **dict(zip(LENGTHS, (d_cra * CM, L_ext * CM, (s_max - s_front) * CM))),
        "n_target_debris": n_debris,
        "n_projectile_stray": n_stray,
        "n_target": n_target,
        "n_projectile": n_proj,
        "projectile_cluster_share": proj_share,
        "projectile_fragments": fragments(x_proj, link, weights=w_proj),
        "projectile_extent_p01_p99_cm": percentile_extent(x_proj, d, weights=w_proj) * CM,
        "target_cluster_share": target_share,
        "target_fragments": fragments(x_target, link, weights=w_target),
    }


# ---------------------------------------------------------------------------
# the measured share in the length tables
# ---------------------------------------------------------------------------

#: a length is marked when its cluster holds less than this share of its body
MIN_CLUSTER_SHARE = 0.90
#: the mark of such a length
SHARE_MARK = "\u2020"
#: the footnote under a table with a marked length
SHARE_NOTE = f"{SHARE_MARK} lengths of a cluster holding less than {100 * MIN_CLUSTER_SHARE:.0f} % of its body"
#: the footnote's line when a share was derived from an older record
SHARE_NOTE_DERIVED = "share of a record kept without it: 1 - stray / projectile particles (n_projectile_stray)"
#: the footnote's line when a record keeps neither the share nor the projectile's particle count
SHARE_NOTE_UNKNOWN = "n/a: a record kept without the share and without the projectile's particle count"


def share_of(record: Mapping[str, Any], body: str = "projectile") -> tuple[float | None, bool]:
    """(share, derived): ``<body>_cluster_share`` of a metrics.json or a kept
    summary; for an older record without it, derived from its ignored count
    (``n_projectile_stray`` / ``ignored_stray``, ``n_target_debris`` /
    ``ignored_debris``) and the body's particle count ``n_<body>``
    (derived True); (None, False) when neither is kept."""
    share = record.get(f"{body}_cluster_share")
    if share is not None:
        return float(share), False
    if body not in ("projectile", "target"):
        raise ValueError(f"share_of: body {body!r} is neither 'projectile' nor 'target'")
    ignored = ("n_projectile_stray", "ignored_stray") if body == "projectile" else ("n_target_debris", "ignored_debris")
    lost = next((record[k] for k in ignored if record.get(k) is not None), None)
    n = record.get(f"n_{body}")
    if lost is None or not n:
        return None, False
    return (n - lost) / n, True


def below(share: float | None) -> bool:
    """Whether a share is known and below MIN_CLUSTER_SHARE (its lengths are marked)."""
    return share is not None and bool(np.isfinite(share)) and share < MIN_CLUSTER_SHARE


def marked(record: Mapping[str, Any]) -> bool:
    """Whether the record's lengths come from a projectile cluster holding
    less than MIN_CLUSTER_SHARE of the projectile (False when unknown)."""
    return below(share_of(record)[0])


def share_text(record: Mapping[str, Any]) -> str:
    """The projectile's share as a table cell: "97.6 %", "n/a" when unknown."""
    share, _ = share_of(record)
    return "n/a" if share is None or not np.isfinite(share) else f"{100 * share:.1f} %"


def share_note(shares: Sequence[tuple[float | None, bool]]) -> list[str]:
    """The footnote lines under a length table of records of ``shares``
    (:func:`share_of` of each): SHARE_NOTE when one is marked,
    SHARE_NOTE_DERIVED when a share was derived, SHARE_NOTE_UNKNOWN when one
    is unknown (in this order; none when none applies)."""
    out = []
    if any(below(share) for share, _ in shares):
        out.append(SHARE_NOTE)
    if any(derived for _, derived in shares):
        out.append(SHARE_NOTE_DERIVED)
    if any(share is None for share, _ in shares):
        out.append(SHARE_NOTE_UNKNOWN)
    return out


# ---------------------------------------------------------------------------
# adapters: resolved case dict, run
# ---------------------------------------------------------------------------

def measure_case(fields: dict[str, np.ndarray], case: Mapping[str, Any]) -> dict:
    """:func:`measure` with geometry from the resolved case dict (``meta["case"]``, or its CaseView).

    Uses ``measure.projectile`` / ``measure.target`` (body names), the
    projectile's ``velocity`` and ``centre``, the target's ``lower``/``upper``
    (it must be a rectangle), ``numerics.dx`` and ``numerics.h_over_dx``.
    ``fields`` needs ``x`` and ``body``. An axisymmetric run is measured on
    its meridian plane (the geometry mode's ``meridian``: the section and its
    mirror at -r), so d_cra is twice the hole's radius; the particle counts
    are the section's.
    """
    view = CaseView.of(case)
    pid, proj = named_body(view, view.measure.projectile)
    tid, targ = named_body(view, view.measure.target)
    try:
        target_lower, target_upper = targ.lower, targ.upper
    except CaseError:
        raise CaseError(f"measure: target body {targ.name!r} is not a rectangle (needs lower, upper)") from None
    dx = float(view.numerics.dx)
    mode = geometry_mode(view.numerics.geometry)
    x, copies = mode.meridian(fields["x"])  # axisymmetric: mirrored about r = 0
    masses = fields.get(MASS_FIELD)  # axisymmetric: per-radian masses (a snapshot of a version without m: none)
    weights = None if masses is None else mode.material_weights(masses)
    out = measure(
        x,
        np.tile(fields["body"], copies),
        projectile_id=pid,
        target_id=tid,
        velocity=proj.velocity,
        centre=proj.centre,
        target_lower=target_lower,
        target_upper=target_upper,
        dx=dx,
        h0=float(view.numerics.h_over_dx) * dx,
        weights=None if weights is None else np.tile(weights, copies),
    )
    for count in ("n_target_debris", "n_projectile_stray", "n_target", "n_projectile"):
        out[count] //= copies  # particles, not their images (a ring's fragment counts twice in the meridian)
    return out


@MEASURE_KINDS.register
class Impact(MeasureKind):
    """The Howell & Ball lengths (LENGTHS) and the particle order of the last
    snapshot: a case without ``measure.kind`` and without ``measure.flyer``."""

    name = "impact"
    metrics = LENGTHS
    implicit = True

    @classmethod
    def check_case(cls, bodies: Sequence[Any], walls: Sequence[Any], field: str,
                   measure: dict | None = None) -> None:
        """A planar impact (a ``measure.flyer``) is the ``shock`` kind's."""
        if flyer(measure) is not None:
            raise fail(field, "'impact' measures the impact lengths, not a planar shock; leave out "
                              "measure.flyer or measure 'shock'")

    @classmethod
    def measure(cls, run: Snapshots, case: Mapping[str, Any]) -> dict:
        """:func:`measure_case` and the particle order (order.particle_order_of)
        of the last snapshot, with its time ``t_s`` and file name ``snapshot``."""
        time, fields, _ = run.read(-1)
        out = measure_case(fields, case)
        out.update(particle_order_of(fields, case))
        out["t_s"] = time
        out["snapshot"] = run.paths[-1].name
        return out
