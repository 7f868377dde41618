#!/usr/bin/env python3
"""Validation figures of finished runs, as Markdown tables.

    python drivers/validation_report.py runs/val/al_al runs/val/steel_al [--save docs/data/validation] [--json]
    python drivers/validation_report.py docs/data/validation          # the tables of docs/VALIDATION.md

Each argument is a run directory (measured from its snapshots, probe file
and metrics.json), a summary JSON file that ``--save`` wrote, or a directory
of such files. Per run: the benchmark lengths at the last snapshot (`sphpetsc
measure`) beside Howell & Ball's, the projectile-centre pressure at 1 us
(the probe particle's, and the mass-weighted mean over the projectile's
core, its material that started within a fifth of its radius of its centre),
the energy budget (kinetic + elastic + plastic work, largest and last over
the start: an impact can only lose it) and the kinetic energy over the
snapshots, how much of each body the lengths were measured on (the
projectile's share of particles in its largest cluster, "†" on the lengths
below 90 %, and its 1st-99th percentile extent along the impact direction
over all its particles; sphpetsc.analysis.lengths), the density drift (|rho/rho0 - 1| median and 99th percentile
over all particles at the last snapshot), the total momentum drift (in RZ of the axial momentum, the conserved one),
particle order (sphpetsc.analysis.order.particle_order: over the particles of clusters
of at least 1 % of their body, the share whose nearest neighbour is closer
than dx/2 and the smallest such distance over dx), the particles
faster than 5x the impact speed at the end (numerical kicks) and the
largest speed; and how each run was made: command, rank count, steps, wall
time, commit and date. ``--save DIR`` keeps each run's summary as
``DIR/<run directory name>.json`` (a few kB), so the tables can be printed
again without the snapshots.
"""
from __future__ import annotations

import datetime
import json
import sys
from pathlib import Path

import numpy as np

from sphpetsc.analysis.lengths import COVERAGE
from sphpetsc.analysis.tables import projection_label
from sphpetsc.cli import report_driver

#: the time of the projectile core's pressure [s] (``p_core_1us_GPa``)
CORE_TIME = 1e-6

SUMMARY_KEYS = ("case", "geometry", "scheme", "projection", "artificial_stress", "h_over_dx", "command", "ranks", "commit", "date_utc", "n_particles", "dx_m", "dt_s", "dt_from",
                "steps", "wall_s", "t_s", "d_cra_cm", "L_exten_cm", "L_proj_cm", "p_center_1us_GPa",
                "p_core_1us_GPa",
                "energy_end_over_start", "energy_max_over_start", "ke_max_over_start", "ke_end_over_start",
                "density_dev_median", "density_dev_p99", "momentum_drift_rel", "min_pair_distance_over_dx",
                "share_nearest_below_half_dx", "ignored_debris", "ignored_stray", "n_projectile", "n_target",
                "projectile_cluster_share", "projectile_fragments", "projectile_extent_p01_p99_cm",
                "target_cluster_share", "target_fragments", "n_faster_than_5x_impact", "max_speed_km_s")


def report(run: Path) -> dict:
    """The summary of a finished run directory (see the module docstring). Serial."""
    from sphpetsc.analysis.measures import measure_run
    from sphpetsc.analysis.order import particle_order_of
    from sphpetsc.io import snapshots as io

    snaps = io.list_snapshots(run)
    _, first, _ = io.read_snapshot(snaps[0])
    t, last, meta = io.read_snapshot(snaps[-1])
    case = meta["case"]
    dx = case["numerics"]["dx"]
    m = measure_run(run)
    metrics_path = run / "metrics.json"
    metrics = json.loads(metrics_path.read_text()) if metrics_path.exists() else {}
    finished = metrics.get("finished_utc") or datetime.datetime.fromtimestamp(
        (metrics_path if metrics_path.exists() else snaps[-1]).stat().st_mtime,
        datetime.timezone.utc).strftime("%Y-%m-%d %H:%M")  # (runs of earlier versions: the file's time)
    rho0 = np.array([mat["rho0"] for mat in case["materials"].values()])[last["mat"]]  # id order
    dev = np.abs(last["rho"] / rho0 - 1.0)
    mom0 = momentum(first, case, dx) if len(first["u"]) == len(last["u"]) else None
    mom = momentum(last, case, dx)
    ke, at_1us = [], None  # every snapshot read once: its kinetic energy, and the one at 1 us kept
    for path in snaps:
        t_snap, fields, _ = io.read_snapshot(path)
        ke.append(kinetic_energy(fields, case, dx))
        if abs(t_snap - CORE_TIME) <= 1e-3 * CORE_TIME:
            at_1us = fields
    impact = max(float(np.linalg.norm(b["velocity"])) for b in case["bodies"])
    speed = np.linalg.norm(last["u"], axis=1)
    probe = io.read_csv(run / "probe.csv")
    p1 = float(np.interp(1e-6, probe["time_s"], probe["p_center_Pa"])) / 1e9 if probe["time_s"][-1] >= 1e-6 else None
    ranks = meta["ranks"]
    command = meta.get("command") or ""
    return {
        "case": case["case"]["name"], "command": (f"mpirun -n {ranks} " if ranks > 1 else "") + command,
        "ranks": ranks, "commit": meta.get("git_revision"), "date_utc": finished,
        "n_particles": len(last["gid"]), "dx_m": dx, "dt_s": case["numerics"]["dt"],
        "dt_from": case["numerics"].get("dt_from", []), "steps": metrics.get("steps"), "wall_s": metrics.get("wall_s"),
        "geometry": case["numerics"].get("geometry", "plane_strain"),
        "scheme": case["numerics"].get("scheme", "projection"), "h_over_dx": case["numerics"]["h_over_dx"],
        "projection": projection_label(case["numerics"]),
        "artificial_stress": case["numerics"].get("artificial_stress", 0.0),
        "t_s": t, "d_cra_cm": m["d_cra_cm"], "L_exten_cm": m["L_exten_cm"], "L_proj_cm": m["L_proj_cm"],
        "p_center_1us_GPa": p1, "p_core_1us_GPa": core_pressure_at(at_1us, first, case),
        "energy_end_over_start": metrics.get("energy_end_over_start"),
        "energy_max_over_start": metrics.get("energy_max_over_start"),
        "ke_max_over_start": max(ke) / ke[0], "ke_end_over_start": ke[-1] / ke[0],
        "density_dev_median": float(np.median(dev)), "density_dev_p99": float(np.percentile(dev, 99)),
        "momentum_drift_rel": (float(np.abs(mom - mom0).max() / np.abs(mom0).max()) if mom0 is not None else None),
        **particle_order_of(last, case),
        "ignored_debris": m.get("n_target_debris"), "ignored_stray": m.get("n_projectile_stray"),
        **{k: m.get(k) for k in ("n_projectile", "n_target", *COVERAGE)},
        "n_faster_than_5x_impact": int(np.count_nonzero(speed > 5 * impact)), "max_speed_km_s": speed.max() / 1e3,
    }


def core_pressure_at(fields: dict | None, first: dict, case: dict) -> float | None:
    """The projectile core's pressure [GPa] (sphpetsc.analysis.probes.core_pressure)
    in the snapshot ``fields`` at CORE_TIME (None without one, or when the
    projectile has no centre and radius: a disk, a sphere or their halves
    have); ``first``: the run's first snapshot. Serial."""
    from sphpetsc.analysis.probes import core_pressure

    name = (case.get("measure") or {}).get("projectile")
    bodies = [b["name"] for b in case["bodies"]]
    if fields is None or name not in bodies or "radius" not in case["bodies"][bodies.index(name)]:
        return None
    body = case["bodies"][bodies.index(name)]
    mine = first["body"] == bodies.index(name)
    gid = first["gid"][mine]
    at = np.searchsorted(fields["gid"], gid)  # both sorted by gid; a particle gone since: left out
    kept = (at < len(fields["gid"])) & (fields["gid"][np.minimum(at, len(fields["gid"]) - 1)] == gid)
    p = core_pressure(first["x"][mine][kept], masses(first, case, case["numerics"]["dx"])[mine][kept],
                      fields["P"][at[kept]], body["centre"], body["radius"])
    return None if p is None else p / 1e9


def masses(fields: dict, case: dict, dx: float) -> np.ndarray:
    """The particles' masses of a snapshot: its stored m (kg per metre in
    plane strain, per radian in RZ, kg in 3D), or rho0 dx^2 (a plane-strain
    snapshot of a version that did not store m)."""
    if "m" in fields:
        return fields["m"]
    return np.array([mat["rho0"] for mat in case["materials"].values()])[fields["mat"]] * dx * dx


def momentum(fields: dict, case: dict, dx: float) -> np.ndarray:
    """The conserved total momentum of a snapshot (per metre, per radian or
    total, as its masses): in RZ only its axial component (the hoop stress
    pushes a section's rings outwards, so the radial sum is not conserved)."""
    total = (masses(fields, case, dx)[:, None] * fields["u"]).sum(0)
    return total[1:] if case["numerics"].get("geometry") == "axisymmetric" else total


def kinetic_energy(fields: dict, case: dict, dx: float) -> float:
    """Kinetic energy of a snapshot (J/m, J/rad or J, as its masses)."""
    return float(0.5 * np.sum(masses(fields, case, dx) * np.einsum("ij,ij->i", fields["u"], fields["u"])))


def _dt(r: dict) -> str:
    """The time step in ns, with its changes (``numerics.dt_from``); an
    explicit scheme's mean step (E37's, numerics.dt its cap)."""
    if r.get("scheme", "projection") != "projection" and r.get("steps"):
        return f"{r['t_s'] / r['steps'] * 1e9:.3g} (E37, mean)"
    text = f"{r['dt_s'] * 1e9:g}"
    return text + "".join(f"; {dt * 1e9:g} from {t * 1e6:g} us" for t, dt in r["dt_from"])


def _cell(value, fmt: str, missing: str = "-") -> str:
    return missing if value is None else format(value, fmt)


def tables(rows: list[tuple[str, dict]], args=None) -> str:
    """The Markdown tables of docs/VALIDATION.md (lengths and pressure;
    conservation and particle order), and how each run was made; with
    ``args.twins`` only the RZ-against-3D table and its runs' energy."""
    if args is not None and args.twins:
        return "\n".join(twins_table(rows)[3:] + twins_conservation(rows))
    from sphpetsc.analysis.lengths import HB_CENTRE_PRESSURE_1US_GPA, REFERENCE, SHARE_MARK, marked, share_note, share_of, \
        share_text

    hb = REFERENCE[0]
    out = ["| run | scheme / projection | dx (mm) | dt (ns) | d_cra (cm) | L_exten (cm) | L_proj (cm) | projectile in cluster "
           "| projectile p1-p99 (cm) | p centre, 1 us (GPa) |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for name, r in rows:
        mark = SHARE_MARK if marked(r) else ""
        out.append(f"| {name} | {method_of(r)} | {r['dx_m'] * 1e3:g} | {_dt(r)} | "
                   f"{_cell(r['d_cra_cm'], '.2f')}{mark} | "
                   f"{_cell(r['L_exten_cm'], '.2f')}{mark} | {_cell(r['L_proj_cm'], '.2f')}{mark} | "
                   f"{share_text(r)} | {_cell(r.get('projectile_extent_p01_p99_cm'), '.2f', 'n/a')} | "
                   f"{_cell(r['p_center_1us_GPa'], '.2f')} |")
    if all(r.get("geometry", "plane_strain") == "plane_strain" for _, r in rows):  # HB's is a plane-strain disk
        out.append(f"| {hb.method} | | | | {hb.d_cra_cm:.1f} | {hb.L_exten_cm:.1f} | {hb.L_proj_cm:.1f} | | | "
                   f"{HB_CENTRE_PRESSURE_1US_GPA:.1f} |")
    notes = share_note([share_of(r) for _, r in rows])
    if notes:
        out += ["", *notes]
    out += ["", "| run | E end / max (E0) | KE end (KE0) | density dev. median / p99 | momentum drift | "
            "min distance (dx) | nearest < dx/2 | > 5x impact speed | max speed (km/s) |",
            "|---|---|---|---|---|---|---|---|---|"]
    for name, r in rows:
        out.append(f"| {name} | {_cell(r['energy_end_over_start'], '.3f')} / {_cell(r['energy_max_over_start'], '.3f')} "
                   f"| {r['ke_end_over_start']:.3f} | {r['density_dev_median']:.1e} / {r['density_dev_p99']:.1e} | "
                   f"{_cell(r['momentum_drift_rel'], '.1e')} | {r['min_pair_distance_over_dx']:.3f} | "
                   f"{100 * r['share_nearest_below_half_dx']:.1f} % | {r['n_faster_than_5x_impact']} | "
                   f"{r['max_speed_km_s']:.1f} |")
    out += ["", "How each run was made (particles, ranks, steps, wall time, commit, finished UTC; command):", ""]
    for name, r in rows:
        wall = "-" if r["wall_s"] is None else f"{r['wall_s'] / 60:.1f} min"
        out.append(f"- {name} ({r['n_particles']} particles, {r['ranks']} rank(s), {r['steps']} steps, {wall}, "
                   f"`{r['commit']}`, {r['date_utc']}): `{r['command']}`")
    out += twins_table(rows)
    return "\n".join(out)


def method_of(r: dict) -> str:
    """The scheme of a summary, or its projection (the projection scheme's, or a record older than "scheme"),
    and Monaghan's artificial stress when the run had it (E31's epsilon; a record older than the key had none)."""
    scheme = r.get("scheme", "projection")
    method = r.get("projection", "incompressible") if scheme == "projection" else scheme
    epsilon = r.get("artificial_stress") or 0.0
    return f"{method} + E31 {epsilon:g}" if epsilon > 0.0 else method


#: the geometry modes' case-name suffixes of a twin pair (the same impact in RZ and in 3D)
TWIN_SUFFIXES = ("_rz", "_3d")


def twins(rows: list[tuple[str, dict]]) -> list[tuple[str, dict, dict]]:
    """(case stem, RZ summary, 3D summary) of the runs of one case in RZ
    (its name ending TWIN_SUFFIXES[0]) and in 3D (ending TWIN_SUFFIXES[1])
    at the same dx and the same scheme."""
    found: dict[tuple, dict[str, dict]] = {}
    for _, r in rows:
        for suffix in TWIN_SUFFIXES:
            if r.get("case", "").endswith(suffix):
                found.setdefault((r["case"][:-len(suffix)], r["dx_m"], method_of(r)), {})[suffix] = r
    return [(stem, pair[TWIN_SUFFIXES[0]], pair[TWIN_SUFFIXES[1]]) for (stem, _, _), pair in sorted(found.items())
            if len(pair) == 2]


def twins_table(rows: list[tuple[str, dict]]) -> list[str]:
    """The lines of the RZ-against-3D tables (empty without twins): each
    length of both runs, their difference and 2 h0 = 2 h_over_dx dx; then
    how much of the projectile the lengths describe (its largest cluster's
    share and its whole extent, both of its material: an RZ run's weigh the
    rings' masses) and the projectile-centre pressure at 1 us: the probe
    particle's and its core's (:func:`core_pressure_at`)."""
    pairs = twins(rows)
    if not pairs:
        return []
    out = ["", "The same impact in RZ and in 3D at the same dx (difference against 2 h0):", "",
           "| case | method | dx (mm) | d_cra RZ / 3D (cm) | L_exten RZ / 3D (cm) | L_proj RZ / 3D (cm) | largest difference "
           "(cm) | 2 h0 (cm) |", "|---|---|---|---|---|---|---|---|"]
    for stem, rz, d3 in pairs:
        keys = ("d_cra_cm", "L_exten_cm", "L_proj_cm")
        diff = max(abs(rz[k] - d3[k]) for k in keys)
        two_h = 2 * rz.get("h_over_dx", 1.5) * rz["dx_m"] * 100
        out.append(f"| {stem} | {method_of(rz)} | {rz['dx_m'] * 1e3:g} | "
                   + " | ".join(f"{rz[k]:.2f} / {d3[k]:.2f}" for k in keys)
                   + f" | {diff:.2f} | {two_h:.2f} |")
    out += ["", "| case | method | dx (mm) | projectile in its largest cluster RZ / 3D | projectile fragments RZ / 3D | "
            "projectile p1-p99 RZ / 3D (cm) | p centre, 1 us RZ / 3D (GPa) | p core, 1 us RZ / 3D (GPa) |",
            "|---|---|---|---|---|---|---|---|"]
    cells = (("projectile_cluster_share", lambda v: f"{100 * v:.1f} %"), ("projectile_fragments", str),
             ("projectile_extent_p01_p99_cm", lambda v: f"{v:.2f}"), ("p_center_1us_GPa", lambda v: f"{v:.2f}"),
             ("p_core_1us_GPa", lambda v: f"{v:.2f}"))
    for stem, rz, d3 in pairs:  # a record kept without a figure: n/a
        out.append(f"| {stem} | {method_of(rz)} | {rz['dx_m'] * 1e3:g} | " + " | ".join(
            " / ".join("n/a" if r.get(key) is None else form(r[key]) for r in (rz, d3)) for key, form in cells) + " |")
    return out


def twins_conservation(rows: list[tuple[str, dict]]) -> list[str]:
    """The lines of the twins' energy (largest over the start) and
    momentum drift, RZ / 3D, a row per twin pair."""
    out = ["", "| case | method | dx (mm) | E max RZ / 3D (E0) | momentum drift RZ / 3D | particles RZ / 3D | "
           "wall RZ / 3D (min) |", "|---|---|---|---|---|---|---|"]
    for stem, rz, d3 in twins(rows):
        out.append(f"| {stem} | {method_of(rz)} | {rz['dx_m'] * 1e3:g} | {rz['energy_max_over_start']:.3f} / "
                   f"{d3['energy_max_over_start']:.3f} | {rz['momentum_drift_rel']:.1e} / {d3['momentum_drift_rel']:.1e} | "
                   f"{rz['n_particles']} / {d3['n_particles']} | {rz['wall_s'] / 60:.1f} / {d3['wall_s'] / 60:.1f} |")
    return out


def options(ap) -> None:
    """``--twins``: only the RZ-against-3D tables (docs/VALIDATION.md's)."""
    ap.add_argument("--twins", action="store_true",
                    help="print only the RZ-against-3D tables of the runs' twin pairs (the same case in RZ and 3D)")


def main(argv: list[str] | None = None) -> int:
    return report_driver(__doc__, lambda run, args: report(run), tables, argv, SUMMARY_KEYS, options)


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
