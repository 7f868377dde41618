#!/usr/bin/env python3
"""Validation figures of finished runs, as a Markdown table.

    python drivers/validation_report.py runs/val/al_al runs/val/steel_al [--json]

Per run: the benchmark lengths at the last snapshot (`sphpetsc measure`),
the projectile-centre pressure at 1 us, the density drift (|rho/rho0 - 1|
median and 99th percentile over all particles at the last snapshot), total
momentum drift, clumping (the smallest particle distance over dx and the
share of particles whose nearest neighbour is closer than dx/2), and the
kinetic energy over the snapshots (largest and last, over the first: an
impact can only lose it) with the particles faster than 5x the impact speed
at the end (numerical kicks) and the largest speed.
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from sphpetsc import diagnostics, io


def report(run: Path) -> dict:
    snaps = io.list_snapshots(run)
    t0, first, _ = io.read_snapshot(snaps[0])
    t, last, meta = io.read_snapshot(snaps[-1])
    dx = meta["case"]["numerics"]["dx"]
    m = diagnostics.measure_run(run)
    metrics = json.loads((run / "metrics.json").read_text()) if (run / "metrics.json").exists() else {}
    rho0 = np.array([mat["rho0"] for mat in meta["case"]["materials"].values()])[last["mat"]]  # id order
    dev = np.abs(last["rho"] / rho0 - 1.0)
    mass = rho0 * dx * dx  # per particle, 2D, as in geometry.lattice
    mom0 = (mass[:, None] * first["u"]).sum(0) if len(first["u"]) == len(mass) else None
    mom = (mass[:, None] * last["u"]).sum(0)
    d, _ = cKDTree(last["x"]).query(last["x"], k=2)
    nearest = d[:, 1] / dx
    ke = [kinetic_energy(io.read_snapshot(f)[1], meta, dx) for f in snaps]
    impact = max(float(np.hypot(*b["velocity"])) for b in meta["case"]["bodies"])
    speed = np.hypot(last["u"][:, 0], last["u"][:, 1])
    probe = io.read_csv(run / "probe.csv")
    p1 = float(np.interp(1e-6, probe["time_s"], probe["p_center_Pa"])) / 1e9 if probe["time_s"][-1] >= 1e-6 else None
    return {
        "run": str(run), "t_s": t, "n_particles": len(last["gid"]), "ranks": meta["ranks"],
        "dt_s": meta["case"]["numerics"]["dt"], "dx_m": dx,
        "steps": metrics.get("steps"), "wall_s": metrics.get("wall_s"),
        "d_cra_cm": m["d_cra_cm"], "L_exten_cm": m["L_exten_cm"], "L_proj_cm": m["L_proj_cm"],
        "p_center_1us_GPa": p1,
        "density_dev_median": float(np.median(dev)), "density_dev_p99": float(np.percentile(dev, 99)),
        "momentum_drift_rel": (float(np.abs(mom - mom0).max() / np.abs(mom0).max()) if mom0 is not None else None),
        "min_distance_over_dx": float(nearest.min()), "share_nearest_below_half_dx": float(np.mean(nearest < 0.5)),
        "ignored_debris": m.get("n_target_debris"), "ignored_stray": m.get("n_projectile_stray"),
        "ke_max_over_start": max(ke) / ke[0], "ke_end_over_start": ke[-1] / ke[0],
        "n_faster_than_5x_impact": int(np.count_nonzero(speed > 5 * impact)), "max_speed_km_s": speed.max() / 1e3,
    }


def kinetic_energy(fields: dict, meta: dict, dx: float) -> float:
    """Kinetic energy [J/m] of a snapshot (particle mass rho0 dx^2, as in geometry.lattice)."""
    rho0 = np.array([mat["rho0"] for mat in meta["case"]["materials"].values()])[fields["mat"]]
    return float(0.5 * np.sum(rho0 * dx * dx * np.einsum("ij,ij->i", fields["u"], fields["u"])))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    rows = [report(r) for r in args.runs]
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    cols = ["run", "n_particles", "ranks", "dt_s", "steps", "wall_s", "d_cra_cm", "L_exten_cm", "L_proj_cm",
            "p_center_1us_GPa", "density_dev_median", "density_dev_p99", "momentum_drift_rel",
            "min_distance_over_dx", "share_nearest_below_half_dx", "ke_max_over_start", "ke_end_over_start",
            "n_faster_than_5x_impact", "max_speed_km_s"]
    print("| " + " | ".join(cols) + " |")
    print("|" + "---|" * len(cols))
    for r in rows:
        cells = []
        for c in cols:
            v = r[c]
            cells.append(f"{v:.3g}" if isinstance(v, float) else str(v))
        print("| " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
