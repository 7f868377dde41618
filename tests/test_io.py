"""Snapshot output on 1 and N ranks: HDF5 round trip by gid, XDMF index, atomicity."""
from __future__ import annotations

import json
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

from sphpetsc.io import snapshots as io


def _global_fields(n: int, seed: int) -> dict[str, np.ndarray]:
    """Whole-problem fields (as the solver would have them), gids shuffled and sparse."""
    rng = np.random.default_rng(seed)
    gid = rng.permutation(np.arange(n, dtype=np.int64) * 3 + 7)
    return {
        "gid": gid,
        "x": rng.normal(size=(n, 2)),
        "u": rng.normal(size=(n, 2)) * 1e3,
        "P": rng.normal(size=n) * 1e9,
        "S": rng.normal(size=(n, 3)) * 1e8,
        "von_mises": rng.random(n) * 3e8,
        "eps_p": rng.random(n),
        "rho": 2785.0 + rng.random(n),
        "mat": rng.integers(0, 2, n).astype(np.int32),
        "body": rng.integers(0, 2, n).astype(np.int32),
        "h": np.full(n, 1.5e-4),
    }


def _my_share(fields: dict[str, np.ndarray], comm, k: int) -> dict[str, np.ndarray]:
    """An uneven split that changes with k; on > 1 ranks rank 0 owns nothing at k = 0."""
    n = len(fields["gid"])
    size, rank = comm.size, comm.rank
    weights = np.arange(size, dtype=float) + k  # k = 0: 0, 1, ...; k = 1: 1, 2, ...
    if k == 2:
        weights = weights[::-1]
    if weights.sum() == 0:
        weights = np.ones(size)
    cuts = np.concatenate(([0], np.round(np.cumsum(weights) / weights.sum() * n))).astype(int)
    sl = slice(cuts[rank], cuts[rank + 1])
    return {k: v[sl].copy() for k, v in fields.items()}


def _sorted(fields):
    order = np.argsort(fields["gid"])
    return {k: v[order] for k, v in fields.items()}


META = {"case": {"name": "unit", "numerics": {"dx": 1e-4}}, "ranks": None, "version": "0.1.0", "git": "abc123"}


def _write_three(comm, outdir, vtu=False):
    meta = dict(META, ranks=comm.size)
    w = io.SnapshotWriter(comm, outdir, meta, vtu=vtu)
    written, paths = [], []
    for k, (n, t) in enumerate([(40, 0.0), (40, 2e-6), (37, 4e-6)]):  # the count changes at k = 2
        g = _global_fields(n, seed=k)
        paths.append(w.write(step=10 * k, time=t, fields=_my_share(g, comm, k)))
        written.append((t, _sorted(g)))
    return meta, written, paths


def test_roundtrip_by_gid(comm, mpi_tmp_path):
    meta, written, paths = _write_three(comm, mpi_tmp_path)
    assert [p.name for p in paths] == ["snap_00000.h5", "snap_00001.h5", "snap_00002.h5"]
    assert io.list_snapshots(mpi_tmp_path) == paths
    for p, (t, ref) in zip(paths, written):
        time, fields, got_meta = io.read_snapshot(p)
        assert time == t
        assert got_meta == meta
        assert set(fields) == set(ref)
        for k in ref:
            assert fields[k].shape == ref[k].shape, k
            assert fields[k].dtype == ref[k].dtype, k
            np.testing.assert_array_equal(fields[k], ref[k], err_msg=k)
    with h5py.File(paths[1], "r") as f:
        assert f.attrs["step"] == 10
        assert f["P"].compression is None
        assert json.loads(f.attrs["meta"])["ranks"] == comm.size


def test_xdmf_index(comm, mpi_tmp_path):
    _, written, paths = _write_three(comm, mpi_tmp_path)
    xdmf = mpi_tmp_path / "particles.xdmf"
    root = ET.parse(xdmf).getroot()
    colls = [g for g in root.iter("Grid") if g.get("GridType") == "Collection"]
    assert len(colls) == 1 and colls[0].get("CollectionType") == "Temporal"
    grids = colls[0].findall("Grid")
    assert len(grids) == 3
    for grid, (t, ref), p in zip(grids, written, paths):
        n = len(ref["gid"])
        assert grid.get("GridType") == "Uniform"
        assert float(grid.find("Time").get("Value")) == t
        topo = grid.find("Topology")
        assert topo.get("TopologyType") == "Polyvertex"
        assert int(topo.get("NumberOfElements")) == n
        assert topo.find("DataItem") is not None  # explicit connectivity
        assert grid.find("Geometry").get("GeometryType") == "XY"
        names = {a.get("Name"): a for a in grid.findall("Attribute")}
        assert {"u3", "P", "Sxx", "Syy", "Sxy", "gid", "mat", "body", "von_mises"} <= set(names)
        assert names["u3"].get("AttributeType") == "Vector"
        assert names["P"].find("DataItem").text.endswith(":/P")  # scalars are not copied
        items = list(grid.iter("DataItem"))
        assert len(items) == 2 + len(names)
        with h5py.File(xdmf.parent / items[0].text.split(":")[0], "r") as f:
            for item in items:
                fname, dset = item.text.strip().split(":")
                assert fname == p.name
                shape = tuple(int(s) for s in item.get("Dimensions").split())
                assert f[dset].shape == shape, dset
                assert f[dset].shape[0] == n
            np.testing.assert_array_equal(f["/xdmf/connectivity"][()], np.arange(n))
            np.testing.assert_array_equal(f["/xdmf/u3"][:, :2], ref["u"])
            np.testing.assert_array_equal(f["/xdmf/u3"][:, 2], 0.0)
            np.testing.assert_array_equal(f["/xdmf/Sxy"][()], ref["S"][:, 2])


def test_no_tmp_files_and_fresh_start(comm, mpi_tmp_path):
    # a stale index from an "earlier run" is replaced, not appended to
    if comm.rank == 0:
        (mpi_tmp_path / "particles.xdmf").write_text("<Xdmf><Domain/></Xdmf>")
    comm.Barrier()
    _write_three(comm, mpi_tmp_path)
    comm.Barrier()
    assert not list(mpi_tmp_path.glob("*.tmp"))
    grids = [g for g in ET.parse(mpi_tmp_path / "particles.xdmf").getroot().iter("Grid") if g.get("GridType") == "Uniform"]
    assert len(grids) == 3


def test_vtu_export(comm, mpi_tmp_path):
    meshio = pytest.importorskip("meshio")
    _, written, _ = _write_three(comm, mpi_tmp_path, vtu=True)
    m = meshio.read(mpi_tmp_path / "snap_00002.vtu")
    ref = written[2][1]
    np.testing.assert_array_equal(m.points[:, :2], ref["x"])
    np.testing.assert_array_equal(m.point_data["P"], ref["P"])
    np.testing.assert_array_equal(m.point_data["Syy"], ref["S"][:, 1])
    assert m.cells[0].type == "vertex" and len(m.cells[0].data) == len(ref["gid"])
    assert not list(mpi_tmp_path.glob("*.tmp"))


def test_all_ranks_empty(comm, mpi_tmp_path):
    w = io.SnapshotWriter(comm, mpi_tmp_path, {})
    p = w.write(0, 0.0, {"gid": np.zeros(0, np.int64), "x": np.zeros((0, 2)), "P": np.zeros(0)})
    t, fields, meta = io.read_snapshot(p)
    assert fields["x"].shape == (0, 2) and meta == {}


def test_inconsistent_fields_fail_on_every_rank(comm, mpi_tmp_path):
    w = io.SnapshotWriter(comm, mpi_tmp_path, {})
    n = 3
    fields = {"gid": np.arange(n, dtype=np.int64) + n * comm.rank, "x": np.zeros((n, 2))}
    if comm.rank == comm.size - 1:
        fields["P"] = np.zeros(n)  # one rank has an extra field (or, serially, a bad shape)
        if comm.size == 1:
            fields["P"] = np.zeros(n + 1)
    with pytest.raises(ValueError):
        w.write(0, 0.0, fields)
    dup = {"gid": np.zeros(2, dtype=np.int64), "x": np.zeros((2, 2))}  # duplicate gids
    with pytest.raises(ValueError, match="duplicate"):
        w.write(0, 0.0, dup)


def test_json_and_probe(comm, mpi_tmp_path):
    if comm.rank == 0:
        p = io.write_json_atomic(mpi_tmp_path / "summary.json", {"a": np.float64(1.5), "b": np.arange(3)})
        assert json.loads(p.read_text()) == {"a": 1.5, "b": [0, 1, 2]}
    csv_path = mpi_tmp_path / "probe.csv"
    with io.ProbeWriter(comm, csv_path, ["step", "time_s", "p_center_Pa"]) as pw:
        pw.write(0, 0.0, 1.0e9)
        pw.write(1, 1.0e-10, np.float64(-2.5e8))
        if comm.rank == 0:  # flushed row by row: readable while the run goes on
            assert csv_path.read_text().count("\n") == 3
    comm.Barrier()
    cols = io.read_csv(csv_path)
    np.testing.assert_array_equal(cols["p_center_Pa"], [1.0e9, -2.5e8])
    np.testing.assert_array_equal(cols["time_s"], [0.0, 1.0e-10])
    comm.Barrier()
    if comm.rank == 0:
        io.truncate_csv(csv_path, "step", 0)  # a restart from step 0 keeps row 0 only
        assert io.read_csv(csv_path)["p_center_Pa"].tolist() == [1.0e9]
        assert not list(mpi_tmp_path.glob("*.tmp"))
