"""The compressible projection's shock dissipation (numerics.shock_viscosity,
E38 in the provisional acceleration, docs/METHOD.md 5.5): refused where it
has no meaning, and, in a planar impact, it removes the pressure overshoot
behind the shock while the plateau stays the material's Rankine-Hugoniot
pressure and the energy never rises."""
import pytest

from sph_setup import REPO, planar_run, ppe_options
from sphpetsc.errors import CaseError
from sphpetsc.io.snapshots import list_snapshots, read_snapshot
from sphpetsc.setup.case import load_case

RHO0, C0, S = 2785.0, 5328.0, 1.338  # the built-in aluminium (its Hugoniot U_s = c0 + s u_p)


@pytest.fixture(autouse=True)
def _ppe_defaults():
    with ppe_options([("ppe_ksp_rtol", "1e-8")]):
        yield


def test_shock_viscosity_is_refused_by_the_incompressible_projection():
    with pytest.raises(CaseError, match=r"numerics.shock_viscosity: applies to the compressible projection only"):
        load_case(REPO / "cases" / "howell_ball_al_al_coarse.toml", ["numerics.shock_viscosity=[1.0, 1.5]"])
    with pytest.raises(CaseError, match=r"numerics.shock_viscosity: alpha and beta must be >= 0"):
        load_case(REPO / "cases" / "planar_impact.toml", ["numerics.shock_viscosity=[-1.0, 1.5]"])


def _planar(comm, factory, sets):
    """:func:`planar_run`'s metrics with the largest pressure in the target at the end [GPa]."""
    metrics, out = planar_run(comm, factory, sets)
    if comm.rank == 0:
        _, f, _ = read_snapshot(list_snapshots(out)[-1])
        metrics = {**metrics, "p_max_GPa": float(f["P"][f["body"] == 0].max()) / 1e9}
    return comm.bcast(metrics if comm.rank == 0 else None)


@pytest.mark.slow
def test_shock_viscosity_removes_the_overshoot_and_keeps_the_hugoniot_plateau(comm, tmp_path_factory):
    # Aluminium on aluminium at 1 km/s: u_p = 500 m/s, the material's
    # Rankine-Hugoniot pressure rho0 (c0 + s u_p) u_p = 8.35 GPa. The damped
    # run is the case's own (the compressible projection's defaults: the
    # Hugoniot relation and [1.0, 1.5]), test_shock's al_al_1 run.
    p_rh = RHO0 * (C0 + S * 500.0) * 500.0 / 1e9
    bare = _planar(comm, tmp_path_factory, ["numerics.shock_viscosity=[0.0, 0.0]"])
    damped = _planar(comm, tmp_path_factory, [])
    numerics = damped["case"]["numerics"]
    assert numerics["pressure_density"] == "hugoniot" and list(numerics["shock_viscosity"]) == [1.0, 1.5]
    print(f"planar Al-Al 1 km/s: plateau {bare['p_plateau_GPa']:.2f} / {damped['p_plateau_GPa']:.2f} GPa, "
          f"peak {bare['p_max_GPa']:.2f} / {damped['p_max_GPa']:.2f} GPa (RH {p_rh:.2f})")
    assert damped["p_plateau_GPa"] == pytest.approx(p_rh, rel=0.05)
    assert damped["shock_speed_m_s"] == pytest.approx(C0 + S * 500.0, rel=0.05)
    overshoot_bare, overshoot_damped = bare["p_max_GPa"] / p_rh - 1.0, damped["p_max_GPa"] / p_rh - 1.0
    assert overshoot_damped < 0.5 * overshoot_bare
    assert damped["energy_max_over_start"] <= 1.0 + 1e-9
