#!/usr/bin/env python3
"""The projectile-centre pressure history of finished runs: its front and its value at 1 us, as a Markdown table.

    python drivers/centre_pressure_report.py RUN [RUN ...] [--until 2e-6] [--every 4] [--save DIR] [--json]
    python drivers/centre_pressure_report.py docs/data/centre_pressure     # the kept histories (docs/VALIDATION.md)

The history is the run's ``probe.csv``: the pressure of the projectile
particle nearest the disk's centre after every step. Per run, up to
``--until`` [s] (2 us by default, past the front and its release): the
pressure at 1 us (linear between the two steps around it), the peak and
its time, the time the front first passes half the peak, the run's
projection (sphpetsc.analysis.tables.projection_label), its command and
commit; ``--save DIR`` keeps each summary as ``DIR/<run directory>.json``
with the history every ``--every``-th step (the figure of docs/VALIDATION.md:
``sphpetsc plot RUN ... --reference 1 18.6 HB``). An argument is a run
directory, a kept summary or a directory of them.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from sphpetsc.analysis.tables import projection_label
from sphpetsc.cli import report_driver

#: [s] the instant of HB's reported centre pressure
AT = 1e-6


def probe_header(path: Path) -> dict:
    """The JSON of a ``probe.csv``'s first ('#') line: the run's case, ranks, commit and command."""
    with open(path, encoding="utf-8") as f:
        first = f.readline()
    return json.loads(first[1:]) if first.startswith("#") else {}


def front(time: np.ndarray, pressure: np.ndarray) -> dict:
    """The front of a centre-pressure history (``time`` [s], ``pressure``
    [Pa]): its value at AT, its peak and the peak's time, the first time it
    passes half the peak (GPa, us; None at AT when the history ends before)."""
    k = int(np.argmax(pressure))
    half = int(np.argmax(pressure >= 0.5 * pressure[k]))
    at = float(np.interp(AT, time, pressure)) / 1e9 if time[-1] >= AT else None
    return {"p_center_1us_GPa": at, "p_center_peak_GPa": float(pressure[k]) / 1e9, "t_peak_us": float(time[k]) * 1e6,
            "t_half_peak_us": float(time[half]) * 1e6}


def summary(run: Path, args) -> dict:
    """The kept summary of one run directory (module docstring) to
    ``args.until`` [s], every ``args.every``-th step. Serial."""
    from sphpetsc.errors import CaseError
    from sphpetsc.io.snapshots import read_csv

    path = run / "probe.csv"
    if not path.is_file():
        raise CaseError(f"{run}: no probe.csv (a finished run of an impact case)")
    head, probe = probe_header(path), read_csv(path)
    until, every = args.until, args.every
    keep = probe["time_s"] <= until
    time, pressure = probe["time_s"][keep], probe["p_center_Pa"][keep]
    ranks = head.get("ranks", 1)
    return {"what": f"the pressure of the projectile particle nearest the disk's centre (probe.csv) to "
                    f"{until * 1e6:g} us, every {every}th step",
            "command": (f"mpirun -n {ranks} " if ranks > 1 else "") + head.get("command", "-"),
            "git_revision": head.get("git_revision"), "relation": projection_label(head["case"]["numerics"]),
            "dx_m": head["case"]["numerics"]["dx"], **front(time, pressure),
            "time_us": [round(t * 1e6, 6) for t in time[::every]],
            "p_center_GPa": [round(p / 1e9, 4) for p in pressure[::every]]}


def table(rows: list[tuple[str, dict]], args=None) -> str:
    """One row per run: its projection, dx, the front and the value at 1 us;
    then the commands (``args``, the history's options, change no column)."""
    out = ["| run | projection | dx (mm) | front at half its peak (us) | peak (GPa) | peak at (us) | at 1 us (GPa) |",
           "|---" * 7 + "|"]
    for name, r in rows:
        at = "-" if r["p_center_1us_GPa"] is None else f"{r['p_center_1us_GPa']:.2f}"
        dx = f"{r['dx_m'] * 1e3:g}" if "dx_m" in r else "-"
        out.append(f"| {name} | {r['relation']} | {dx} | {r['t_half_peak_us']:.3f} | {r['p_center_peak_GPa']:.2f} | "
                   f"{r['t_peak_us']:.3f} | {at} |")
    return "\n".join(out + ["", "Commands:", "", *(f"- {name}: `{r['command']}`" for name, r in rows)])


def options(ap) -> None:
    """The history's extent and sampling (module docstring)."""
    ap.add_argument("--until", type=float, default=2e-6, help="[s] the end of the history kept (2e-6)")
    ap.add_argument("--every", type=int, default=4, help="keep every N-th step of the history (4)")


def main(argv: list[str] | None = None) -> int:
    return report_driver(__doc__, summary, table, argv, options=options)


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
