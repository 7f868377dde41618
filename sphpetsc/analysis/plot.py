"""Figures of a run directory in the style of the method paper (serial, rank 0).

- ``frame_{t}us.png`` for each requested time the run reached: the snapshot nearest to it,
  two panels side by side: particles coloured by body/material (projectile
  steel grey, target light blue, more bodies from a fixed palette) and by
  pressure in GPa (MPa or kPa for softer bodies; diverging colormap centred
  at 0, symmetric limits at the 99.5th percentile of |p|). Equal aspect, axes in mm, marker diameter = dx.
  The plane drawn is the run's (sphpetsc.analysis.section): a 2D run's (x, y),
  an axisymmetric run's (r, z) mirrored about its axis, a 3D run's cut through the
  impact axis (the particles within dx of it), the walls where they cross it.
- ``pressure_center.png`` from ``probe.csv`` (step, time_s, p_center_Pa):
  pressure at the projectile centre (GPa) against time (us).
- for a case whose ``measure.kind`` is set (a rebound, a Taylor impact:
  sphpetsc.analysis.motion) the frames are at a quarter, half, three quarters and
  the end of the run unless times are asked for, the Taylor bar's second
  panel is its plastic strain, rigid walls are drawn as lines, and
  ``energy.png`` from ``probe.csv`` replaces the centre pressure: kinetic,
  elastic, plastic and total energy (J/m) against time (us).
- for several runs (:func:`plot_runs`, e.g. one case at two resolutions):
  ``compare_frames.png``, one row of frames per run at the same times and in
  the same window, coloured by body, and ``compare_pressure_center.png``,
  the runs' centre-pressure histories on one axis.
- :func:`plot_phases`: the seconds per step by phase of benchmark
  configurations, one stacked bar each (drivers/bench_summary.py --plot).

Only the object-oriented matplotlib API with the Agg canvas is used, so
importing this module never changes the global pyplot backend.
"""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

from sphpetsc.analysis.casedict import CaseView
from sphpetsc.analysis.measures import MeasureKind, measure_kind
from sphpetsc.analysis.section import Section, projectile, section_of
from sphpetsc.errors import CaseError
from sphpetsc.io.snapshots import list_snapshots, read_csv, read_snapshot, snapshot_times, to_json

#: the frame times [us] of an impact (the benchmark's)
IMPACT_TIMES_US = (2.0, 4.0, 6.0, 8.0)
PALETTE = ("#7a8591", "#9ecae1", "#e6a157", "#74c476", "#b39ddb", "#f08080")
"""Body colours: body 0 ... (the projectile is drawn steel grey when known)."""


def _new_figure(width_in: float, height_in: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=150)
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path, meta: dict | None = None) -> Path:
    tmp = path.with_name(path.name + ".tmp")
    # The run's resolved case, rank count and version go into the PNG's text chunk.
    info = {"Software": "sphpetsc", "Description": to_json(meta)} if meta else {"Software": "sphpetsc"}
    fig.savefig(tmp, format="png", metadata=info)
    tmp.replace(path)
    return path


def _spacing(case: dict | None, x: np.ndarray) -> float:
    """Particle spacing dx (m): from the case, else the median nearest-neighbour distance."""
    try:
        return float(CaseView(case).numerics.dx)
    except (CaseError, TypeError, ValueError):
        pass
    if x.shape[0] < 2:
        return 1e-4
    from scipy.spatial import cKDTree

    dist, _ = cKDTree(x).query(x, k=2)
    return float(np.median(dist[:, 1]))


def _body_labels(case: dict | None, body_ids: np.ndarray) -> tuple[dict[int, str], dict[int, str]]:
    """Label ("name (material)") and colour of each body id present."""
    names, colours = {}, {}
    view = CaseView(case or {})
    bodies = view.get("bodies") or ()
    proj = projectile(view)
    by_id = {int(b.get("id", i)): b for i, b in enumerate(bodies) if isinstance(b, CaseView)}
    others = iter(PALETTE[1:] * 4)
    for bid in sorted(int(b) for b in body_ids):
        b = by_id.get(bid)
        if b is None:
            names[bid] = f"body {bid}"
        else:
            names[bid] = f"{b.name} ({b.material})"
        is_proj = b is not None and proj is not None and b.name == proj
        colours[bid] = PALETTE[0] if is_proj else next(others)
    if proj is None and colours:  # no measure table: the first body is grey
        first = min(colours)
        colours = {k: (PALETTE[0] if k == first else PALETTE[1 + (i % (len(PALETTE) - 1))]) for i, k in enumerate(sorted(colours))}
    return names, colours


def _kind(case: CaseView) -> type[MeasureKind]:
    """The measure kind of a stored case (sphpetsc.analysis.measures.measure_kind;
    a case with no measure table: the impact)."""
    return measure_kind(case.get("measure") or {})


def _in_section(fields: dict, case: dict | None) -> tuple[Section, dict, float]:
    """The figure's plane of a snapshot (sphpetsc.analysis.section), the
    fields of its particles with ``x`` their positions on it, and dx [m]."""
    x = np.asarray(fields["x"], float)
    dx = _spacing(case, x)
    section = section_of(case, fields, dx)
    keep = section.select(x)
    shown = {k: np.asarray(v)[keep] for k, v in fields.items() if np.ndim(v) and len(v) == len(x)}
    shown["x"] = section.coordinates(x[keep])
    if section.axis:  # RZ: the section and its mirror image across the axis, the body's whole meridian plane
        shown = {k: np.concatenate([v, v]) for k, v in shown.items()}
        shown["x"][len(shown["x"]) // 2:, 0] *= -1.0
    return section, shown, dx


def plot_frame(path: Path | str, out: Path | str, title: str | None = None) -> Path:
    """Two-panel PNG (body/material with the failed particles, D = 1, in
    black; pressure in GPa or, for a Taylor impact, the plastic strain) of
    one snapshot file, with its case's walls: :func:`frame_figure`, saved."""
    fig, meta = frame_figure(path, title)
    return _save(fig, Path(out), meta if isinstance(meta, dict) else None)


def frame_figure(path: Path | str, title: str | None = None):
    """The figure of :func:`plot_frame` and the snapshot's metadata: the
    particles of the run's plane (sphpetsc.analysis.section: a 2D run's
    own, a 3D run's cut through the impact axis), each panel one scatter of
    them first (then the failed ones, on the first panel)."""
    from matplotlib.colors import ListedColormap, Normalize

    time, fields, meta = read_snapshot(path)
    case = meta.get("case") if isinstance(meta, dict) else None
    view = CaseView(case or {})
    section, fields, dx = _in_section(fields, case)
    x_mm = np.asarray(fields["x"], float) * 1e3
    n = x_mm.shape[0]
    body = np.asarray(fields.get("body", fields.get("mat", np.zeros(n, int))))
    p_gpa = np.asarray(fields.get("P", np.zeros(n)), float) / 1e9
    dx_mm = dx * 1e3

    if n:
        lo, hi = x_mm.min(axis=0), x_mm.max(axis=0)
    else:
        lo, hi = np.zeros(2), np.ones(2)
    pad = 0.03 * max(float(np.max(hi - lo)), 10 * dx_mm)
    lo, hi = lo - pad, hi + pad
    span = hi - lo
    # figure of two panels whose boxes roughly match the data aspect
    panel_w = 5.0
    panel_h = float(np.clip(panel_w * span[1] / span[0], 1.5, 8.0))
    fig = _new_figure(2 * panel_w + 1.6, panel_h + 1.2)
    axes = fig.subplots(1, 2)

    ids = np.unique(body)
    labels, colours = _body_labels(case, ids)
    idx = np.searchsorted(ids, body)
    cmap_b = ListedColormap([colours[int(b)] for b in ids] or [PALETTE[0]])
    sc_b = axes[0].scatter(x_mm[:, 0], x_mm[:, 1], c=idx, cmap=cmap_b, vmin=-0.5, vmax=max(len(ids), 1) - 0.5,
                           s=1.0, marker="o", linewidths=0)
    failed = np.asarray(fields.get("D", np.zeros(n)), float) >= 1.0  # damage: the failed particles in black
    sc_f = axes[0].scatter(x_mm[failed, 0], x_mm[failed, 1], color="k", s=1.0, marker="o", linewidths=0)
    for b in ids:  # legend proxies
        axes[0].scatter([], [], color=colours[int(b)], s=20, label=labels[int(b)])
    if failed.any():
        axes[0].scatter([], [], color="k", s=20, label="failed (D = 1)")
    if len(ids):
        axes[0].legend(loc="best", fontsize=7, frameon=False, markerscale=1.0)
    axes[0].set_title("material")

    if _kind(view).strain_frames:
        eps = np.asarray(fields.get("eps_p", np.zeros(n)), float)
        sc_p = axes[1].scatter(x_mm[:, 0], x_mm[:, 1], c=eps, cmap="viridis", vmin=0.0,
                               vmax=max(float(eps.max(initial=0.0)), 1e-12), s=1.0, marker="o", linewidths=0)
        label, panel = "plastic strain (-)", "plastic strain"
    else:
        a = float(np.percentile(np.abs(p_gpa), 99.5)) if n else 0.0
        a = a if a > 0 and np.isfinite(a) else 1.0
        unit, scale = next(((u, f) for u, f in (("GPa", 1.0), ("MPa", 1e3), ("kPa", 1e6)) if a * f >= 0.1),
                           ("kPa", 1e6))  # the unit that shows the pressures as numbers of at least 0.1
        sc_p = axes[1].scatter(x_mm[:, 0], x_mm[:, 1], c=p_gpa * scale, cmap="RdBu_r",
                               norm=Normalize(-a * scale, a * scale), s=1.0, marker="o", linewidths=0)
        label, panel = f"p ({unit})", "pressure"
    cb = fig.colorbar(sc_p, ax=axes[1], fraction=0.046, pad=0.03)
    cb.set_label(label)
    axes[1].set_title(panel)

    lines = [section.wall_line(wall.point, wall.normal) for wall in view.get("walls", ())]
    for ax in axes:
        for (px, py), (nx, ny) in (line for line in lines if line is not None):  # the line through p, along the wall
            reach = 2.0 * float(np.hypot(*span)) + float(np.hypot(px * 1e3 - lo[0], py * 1e3 - lo[1]))
            ax.plot([px * 1e3 - ny * reach, px * 1e3 + ny * reach], [py * 1e3 + nx * reach, py * 1e3 - nx * reach],
                    color="k", lw=1.5)
        if section.axis:  # the axis r = 0 (the run's mirror)
            ax.axvline(0.0, color="k", lw=0.8, ls="-.")
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel(f"{section.labels[0]} (mm)")
        ax.set_ylabel(f"{section.labels[1]} (mm)")
    cut = "" if section.half_width is None else \
        f", the cut {section.labels[0]}-{section.labels[1]} through the impact axis (within dx = {dx_mm:g} mm)"
    fig.suptitle(title or f"t = {time * 1e6:.2f} us{cut}")
    fig.tight_layout()

    # marker diameter = dx in points, from the drawn axes box
    fig.canvas.draw()
    bbox = axes[0].get_window_extent()
    pts_per_mm = bbox.width * 72.0 / fig.dpi / (hi[0] - lo[0])
    size = max((dx_mm * pts_per_mm) ** 2, 0.05)
    for drawn in (sc_b, sc_f, sc_p):
        drawn.set_sizes([size])
    return fig, meta


def _time_label(t_us: float) -> str:
    return f"{t_us:g}"


def plot_pressure_probe(csv_path: Path | str, out: Path | str, meta: dict | None = None) -> Path:
    """Pressure at the projectile centre (GPa) vs time (us) from a probe CSV."""
    return plot_pressure_histories([csv_path], [None], out, meta)


def plot_pressure_histories(csv_paths: Sequence[Path | str], labels: Sequence[str | None], out: Path | str,
                            meta: dict | None = None, reference: tuple[float, float, str] | None = None) -> Path:
    """Centre-pressure histories (GPa vs us) of probe CSVs on one axis, each
    with its label (None: no legend) and its value at 1 us marked; a
    ``reference`` (time [us], pressure [GPa], whose) drawn beside them as a
    star (e.g. HB's 18.6 GPa at 1 us)."""
    fig = _new_figure(6.0, 4.0)
    ax = fig.subplots()
    colours = ("k", "tab:orange", "tab:blue", "tab:green")
    lows, highs = [], []
    for k, (csv_path, label) in enumerate(zip(csv_paths, labels)):
        cols = read_csv(csv_path)
        if "time_s" not in cols or "p_center_Pa" not in cols:
            raise CaseError(f"{csv_path}: expected columns time_s, p_center_Pa, got {sorted(cols)}")
        t_us, p = cols["time_s"] * 1e6, cols["p_center_Pa"] / 1e9
        colour = colours[k % len(colours)]
        ax.plot(t_us, p, lw=1.2 if k == 0 else 0.9, color=colour, label=label, zorder=3 - k)
        if p.size > 100:  # single-step impulses (collisions) would flatten the history
            lo, hi = np.percentile(p, [1, 99])
            lows.append(lo)
            highs.append(hi)
        if t_us.size and t_us.min() <= 1.0 <= t_us.max():
            p1 = float(np.interp(1.0, t_us, p))
            ax.plot([1.0], [p1], "o", color="tab:red" if len(csv_paths) == 1 else colour, ms=4, zorder=4)
            ax.annotate(f"{p1:.2f} GPa at 1 us", (1.0, p1), textcoords="offset points",
                        xytext=(8, 8 - 14 * k), fontsize=8, color="k" if len(csv_paths) == 1 else colour)
    ax.axhline(0.0, color="0.6", lw=0.6)
    if reference is not None:
        t_ref, p_ref, whose = reference
        ax.plot([t_ref], [p_ref], "*", color="tab:red", ms=10, zorder=5, label=f"{whose} {p_ref:g} GPa at {t_ref:g} us")
        lows.append(p_ref)
        highs.append(p_ref)
    if lows:
        lo, hi = min(lows), max(highs)
        pad = 0.1 * (hi - lo) + 1e-9
        ax.set_ylim(lo - pad, hi + pad)
        ax.text(0.99, 0.02, "axis: 1st-99th percentile", transform=ax.transAxes, ha="right", fontsize=7)
    if reference is not None or any(label is not None for label in labels):
        ax.legend(loc="upper right", fontsize=8, frameon=False)
    return _save_history(fig, ax, "p at projectile centre (GPa)", "pressure at the projectile centre", out, meta)


def _save_history(fig, ax, ylabel: str, title: str, out: Path | str, meta: dict | None) -> Path:
    """Label a history's axes (time in us) and save its figure."""
    ax.set_xlabel("t (us)")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    fig.tight_layout()
    return _save(fig, Path(out), meta)


def _nearest_snapshots(outdir: Path, times_us: Sequence[float]) -> list[tuple[float, Path]]:
    """(requested time [us], nearest snapshot) for each time the run reached
    (its last snapshot's time, to a relative 1e-6); a run that reached none:
    its last snapshot, at its own time. Raises CaseError without a snapshot."""
    snaps = list_snapshots(outdir)
    if not snaps:
        raise CaseError(f"{outdir}: no snapshot (snap_*.h5) to plot")
    times = snapshot_times(snaps) * 1e6
    reached = [float(t) for t in times_us if float(t) <= times[-1] * (1 + 1e-6)] or [times[-1]]
    return [(t, snaps[int(np.argmin(np.abs(times - t)))]) for t in reached]


def _window(points: Sequence[np.ndarray], dx_mm: float) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corner [mm] of a view that holds all but the 0.2 %
    farthest particles of every frame on each side (debris flies far), padded."""
    allx = np.concatenate(points)
    lo, hi = np.percentile(allx, 0.2, axis=0), np.percentile(allx, 99.8, axis=0)
    pad = 0.05 * max(float(np.max(hi - lo)), 10 * dx_mm)
    return lo - pad, hi + pad


def plot_runs(outdirs: Sequence[Path | str], out: Path | str, times_us: Sequence[float] | None = None,
              labels: Sequence[str] | None = None, reference: tuple[float, float, str] | None = None) -> list[Path]:
    """Several runs side by side (serial): ``out/compare_frames.png``, a row
    of frames per run at ``times_us`` (None: IMPACT_TIMES_US) in one common window, coloured by body,
    and ``out/compare_pressure_center.png`` from the runs' probe files (when
    every run has one), with the centre pressure's ``reference``
    (:func:`plot_pressure_histories`). ``labels`` name the rows (default:
    each run's dx). Returns the written paths."""
    from matplotlib.colors import ListedColormap

    outdirs, out = [Path(d) for d in outdirs], Path(out)
    times_us = IMPACT_TIMES_US if times_us is None else times_us
    rows = []  # per run: label, [(time, fields, case)], dx [mm]
    for k, outdir in enumerate(outdirs):
        frames = []
        for t, snap in _nearest_snapshots(outdir, times_us):
            _, fields, meta = read_snapshot(snap)
            case = meta.get("case") if isinstance(meta, dict) else None
            section, fields, dx = _in_section(fields, case)
            frames.append((t, fields, case))
        dx_mm = dx * 1e3
        label = labels[k] if labels else f"{outdir.name}, dx = {dx_mm:g} mm"
        rows.append((label, frames, dx_mm))
        names = section.labels  # (the runs compared are of one geometry)
    lo, hi = _window([np.asarray(f["x"], float) * 1e3 for _, frames, _ in rows for _, f, _ in frames],
                     min(r[2] for r in rows))
    span = hi - lo
    ncol = max(len(frames) for _, frames, _ in rows)
    panel_w = 2.6
    panel_h = float(np.clip(panel_w * span[1] / span[0], 1.0, 6.0))
    fig = _new_figure(ncol * panel_w + 0.6, len(rows) * (panel_h + 0.5) + 0.4)
    axes = np.atleast_2d(fig.subplots(len(rows), ncol, squeeze=False))
    scatters = []
    for r, (label, frames, dx_mm) in enumerate(rows):
        for c in range(ncol):
            ax = axes[r, c]
            if c >= len(frames):
                ax.set_axis_off()
                continue
            t, fields, case = frames[c]
            x_mm = np.asarray(fields["x"], float) * 1e3
            body = np.asarray(fields.get("body", fields.get("mat", np.zeros(len(x_mm), int))))
            ids = np.unique(body)
            _, colours = _body_labels(case, ids)
            cmap = ListedColormap([colours[int(b)] for b in ids] or [PALETTE[0]])
            sc = ax.scatter(x_mm[:, 0], x_mm[:, 1], c=np.searchsorted(ids, body), cmap=cmap, vmin=-0.5,
                            vmax=max(len(ids), 1) - 0.5, s=1.0, marker="o", linewidths=0)
            scatters.append((sc, dx_mm))
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_aspect("equal", adjustable="box")
            ax.tick_params(labelsize=6)
            ax.set_title(f"t = {t:g} us", fontsize=8)
            if c == 0:
                ax.set_ylabel(f"{label}\n{names[1]} (mm)", fontsize=7)
            if r == len(rows) - 1:
                ax.set_xlabel(f"{names[0]} (mm)", fontsize=7)
    fig.tight_layout()
    # marker diameter = each run's dx in points, from the drawn axes box
    fig.canvas.draw()
    pts_per_mm = axes[0, 0].get_window_extent().width * 72.0 / fig.dpi / (hi[0] - lo[0])
    for sc, dx_mm in scatters:
        sc.set_sizes([max((dx_mm * pts_per_mm) ** 2, 0.02)])
    out.mkdir(parents=True, exist_ok=True)
    written = [_save(fig, out / "compare_frames.png")]
    probes = [d / "probe.csv" for d in outdirs]
    if all(p.exists() for p in probes):
        written.append(plot_pressure_histories(probes, [label for label, _, _ in rows],
                                               out / "compare_pressure_center.png", reference=reference))
    return written


def plot_run(outdir: Path | str, times_us: Sequence[float] | None = None) -> list[Path]:
    """Frames at ``times_us`` (nearest snapshot each) and the probe plot. Serial.

    Writes ``outdir/frame_{t}us.png`` per time the run reached (the last
    snapshot's time, to a relative 1e-6; a run that reached none gets one
    frame of its last snapshot, labelled with its time) and ``outdir/pressure_center.png``
    (or, for a ``measure.kind`` case, ``outdir/energy.png``) if
    ``outdir/probe.csv`` exists; returns the written paths. ``times_us``
    None: IMPACT_TIMES_US, or for a ``measure.kind`` case the quarters of the
    run. Raises CaseError if the directory has no snapshot.
    """
    outdir = Path(outdir)
    snaps = list_snapshots(outdir)
    meta = read_snapshot(snaps[-1])[2] if snaps else None
    kind = _kind(CaseView((meta or {}).get("case") or {}))
    if times_us is None:
        times_us = IMPACT_TIMES_US if kind.implicit or not snaps else \
            tuple(float(q * snapshot_times(snaps)[-1] * 1e6) for q in (0.25, 0.5, 0.75, 1.0))
    written = [plot_frame(snap, outdir / f"frame_{_time_label(t)}us.png")
               for t, snap in (_nearest_snapshots(outdir, times_us) if times_us else [])]
    probe = outdir / "probe.csv"
    if probe.exists():
        written.append(plot_pressure_probe(probe, outdir / "pressure_center.png", meta) if kind.implicit else
                       plot_energy(probe, outdir / "energy.png", meta))
    return written


def plot_energy(csv_path: Path | str, out: Path | str, meta: dict | None = None) -> Path:
    """Kinetic, elastic, plastic and total energy (J/m) vs time (us) from a probe CSV."""
    cols = read_csv(csv_path)
    fig = _new_figure(6.0, 4.0)
    ax = fig.subplots()
    t_us = cols["time_s"] * 1e6
    parts = {"kinetic": "kinetic_J_per_m", "elastic": "elastic_J_per_m", "plastic work": "plastic_work_J_per_m"}
    for label, key in parts.items():
        ax.plot(t_us, cols[key], lw=1.0, label=label)
    ax.plot(t_us, sum(cols[key] for key in parts.values()), "k", lw=1.4, label="total")
    ax.legend(loc="best", fontsize=8, frameon=False)
    return _save_history(fig, ax, "energy (J/m)", "energy", out, meta)


def plot_phases(columns: dict[str, dict[str, float]], out: Path | str) -> Path:
    """One horizontal stacked bar per configuration (label -> phase ->
    seconds per step), in ms per step, the phases in the order given and the
    PPE's set-up and solve hatched; the total at the end of each bar."""
    from matplotlib import colormaps

    fig = _new_figure(8.0, 2.0 + 0.4 * len(columns))
    ax = fig.subplots()
    labels = list(columns)
    phases = list(columns[labels[0]])
    colours = [colormaps["tab20"](k % 20) for k in range(len(phases))]
    left = np.zeros(len(labels))
    for phase, colour in zip(phases, colours):
        ms = np.array([1e3 * columns[label].get(phase, 0.0) for label in labels])
        ax.barh(labels, ms, left=left, color=colour, label=phase, hatch="//" if phase.startswith("PPE s") else None,
                edgecolor="white", linewidth=0.5)
        left += ms
    for k, total in enumerate(left):
        ax.text(total, k, f" {total:.1f}", va="center", fontsize=8)
    ax.invert_yaxis()
    ax.set_xlim(0, 1.12 * left.max())
    ax.set_xlabel("wall time per step (ms): the phases' medians")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.3), ncol=5, fontsize=7, frameon=False)
    fig.tight_layout()
    return _save(fig, Path(out))
