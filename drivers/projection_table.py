#!/usr/bin/env python3
"""The two projections side by side on the same runs, as one Markdown table.

    python drivers/projection_table.py docs/data        # the table of docs/VALIDATION.md

DATA is laid out as ``drivers/run_validation.sh`` keeps it:

- ``validation/<run>.json`` (``validation_report.py --save``) for the
  Howell-Ball runs: ``<run>`` with the incompressible projection and
  ``<run>_compressible`` with the compressible one (its relation in the
  runs column), for ``al_al``, ``steel_al`` (0.1 mm) and ``al_al_coarse``
  (0.25 mm);
- ``planar/al_al_1/incompressible_0.25`` and ``planar/al_al_1/projection_0.25``
  (``metrics.json``, ``drivers/shock_report.py``'s layout) for the planar
  impact, beside the material's Hugoniot (analysis.shock.material_hugoniot);
- ``dt_study/dt_*`` and ``dt_study_compressible/dt_*`` (``metrics.json``)
  for the coarse Al-Al time-step studies (``dt_study.py``).

Per quantity: the incompressible value, the compressible one, the reference
(Howell & Ball, the material's Hugoniot) where there is one, and the runs it comes
from (their commands are listed under the validation and planar tables). Beside
each impact's lengths: the share of the projectile's particles in the
cluster they were measured on, the lengths marked "†" below 90 % (a footnote
says so; sphpetsc.analysis.lengths.share_of).
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

from sphpetsc.analysis.shock import material_hugoniot
from sphpetsc.analysis.tables import dt_study_table, projection_label
from sphpetsc.cli import driver_parser

#: the planar runs (Al on Al, 1 km/s, 0.25 mm) under DATA/planar: incompressible, compressible
PLANAR = ("al_al_1/incompressible_0.25", "al_al_1/projection_0.25")
IMPACTS = (("al_al", "Al-Al 0.1 mm"), ("steel_al", "steel-Al 0.1 mm"), ("al_al_coarse", "Al-Al 0.25 mm"))
PROJECTIONS = ("", "_compressible")


def _lengths(r: dict) -> str:
    from sphpetsc.analysis.lengths import SHARE_MARK, marked

    mark = SHARE_MARK if marked(r) else ""
    return " / ".join(f"{r[k]:.2f}{mark}" for k in ("d_cra_cm", "L_exten_cm", "L_proj_cm"))


def _share(r: dict) -> str:
    from sphpetsc.analysis.lengths import share_text

    return share_text(r)


def _energy(r: dict) -> str:
    return f"{r['energy_end_over_start']:.3f} / {r['energy_max_over_start']:.3f}"


def _wall(r: dict) -> str:
    return f"{r['wall_s'] / 60:.1f} ({r['ranks']})"


def _pressure(r: dict) -> str:
    return f"{r['p_center_1us_GPa']:.2f}"


def _largest_dt(runs: list[Path]) -> str:
    """The largest fixed dt within 0.05 cm of the smallest one's lengths, with
    the dt values run."""
    result = dt_study_table(runs, 0.05)
    tried = ", ".join(f"{r['dt_s'] * 1e9:g}" for r in result["rows"])
    return f"{result['largest_matching_dt_s'] * 1e9:g} ns (of {tried})"


def _iterations(runs: list[Path]) -> str:
    """Mean CG iterations per step of the study's run at 0.25 ns."""
    for run in runs:
        m = json.loads((run / "metrics.json").read_text())
        if m["case"]["numerics"]["dt"] == 2.5e-10 and not m["case"]["numerics"].get("dt_from"):
            return f"{m['ppe_iterations_mean']:.2f}"
    return "-"


def _relation(metrics: dict) -> str:
    """The compressible run's relation and dissipation of a metrics.json (its stored case)."""
    return projection_label(metrics["case"]["numerics"]).partition("(")[2].rstrip(")")


def table(data: Path) -> str:
    """The side-by-side table of the data directory (see the module docstring)."""
    from sphpetsc.analysis.lengths import HB_CENTRE_PRESSURE_1US_GPA, REFERENCE, share_note, share_of

    hb = REFERENCE[0]
    out = ["| quantity | incompressible | compressible | reference | runs: the compressible one's relation |",
           "|---|---|---|---|---|"]
    shares = []
    for run, label in IMPACTS:
        pair = [json.loads((data / "validation" / f"{run}{suffix}.json").read_text()) for suffix in PROJECTIONS]
        shares += [share_of(r) for r in pair]
        names = f"{run}, {run}_compressible: {pair[1]['projection'].partition('(')[2].rstrip(')')}"
        al_al = run.startswith("al_al")
        for quantity, cell, reference in (
                ("d_cra / L_exten / L_proj (cm)", _lengths,
                 f"HB {hb.d_cra_cm:.1f} / {hb.L_exten_cm:.1f} / {hb.L_proj_cm:.1f}" if al_al else "-"),
                ("projectile in its measured cluster", _share, "-"),
                ("p centre, 1 us (GPa)", _pressure, f"HB {HB_CENTRE_PRESSURE_1US_GPA:.1f}" if al_al else "kept back"),
                ("E end / max (E0)", _energy, "max 1"),
                ("wall (min, ranks)", _wall, "-")):
            out.append(f"| {label}: {quantity} | {cell(pair[0])} | {cell(pair[1])} | {reference} | {names} |")
    planar = [json.loads((data / "planar" / name / "metrics.json").read_text()) for name in PLANAR]
    p_h, speed_h = material_hugoniot(planar[1]["case"])
    names = f"{', '.join(f'planar/{name}' for name in PLANAR)}: {_relation(planar[1])}"
    out.append(f"| planar Al-Al 1 km/s, 0.25 mm: plateau (GPa) | {planar[0]['p_plateau_GPa']:.3g} | "
               f"{planar[1]['p_plateau_GPa']:.4g} | Hugoniot {p_h / 1e9:.4g} | {names} |")
    out.append(f"| planar Al-Al 1 km/s, 0.25 mm: shock speed (m/s) | {planar[0]['shock_speed_m_s']:.0f} | "
               f"{planar[1]['shock_speed_m_s']:.0f} | Hugoniot {speed_h:.0f} | {names} |")
    studies = [sorted((data / study).glob("dt_*")) for study in ("dt_study", "dt_study_compressible")]
    names = f"dt_study, dt_study_compressible: {_relation(json.loads((studies[1][0] / 'metrics.json').read_text()))}"
    out.append(f"| Al-Al 0.25 mm: largest dt within 0.05 cm of the smallest | {_largest_dt(studies[0])} | "
               f"{_largest_dt(studies[1])} | - | {names} |")
    out.append(f"| Al-Al 0.25 mm: CG iterations per step at 0.25 ns | {_iterations(studies[0])} | "
               f"{_iterations(studies[1])} | - | {names} |")
    notes = share_note(shares)
    return "\n".join(out + ([""] + notes if notes else []))


def main(argv: list[str] | None = None) -> int:
    ap = driver_parser(__doc__)
    ap.add_argument("data", type=Path, help="the kept data directory (docs/data)")
    args = ap.parse_args(argv)
    print(table(args.data))
    return 0


if __name__ == "__main__":
    from sphpetsc.cli import run_driver

    sys.exit(run_driver(main))
