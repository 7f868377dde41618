"""drivers/bitwise_check.py: its comparison of digest sets (equal, a field
different, bad flags) and of final-state files, on small synthetic data
without running a simulation; and the kept reference lists the whole set."""
from __future__ import annotations

import copy
import importlib.util
import json
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
REFERENCE = REPO / "docs" / "data" / "bitwise" / "reference.json"


def _load_driver():
    spec = importlib.util.spec_from_file_location("bitwise_check", REPO / "drivers" / "bitwise_check.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # (its dataclass looks its module up)
    spec.loader.exec_module(module)
    return module


bitwise = _load_driver()


def _record(seed: int = 0) -> dict:
    """One run's record as run_one writes it, of small synthetic arrays."""
    rng = np.random.default_rng(seed)
    arrays = {"gid": np.arange(5, dtype=np.int64), "x": rng.normal(size=(5, 2)), "P": rng.normal(size=5)}
    return {"case": "cases/x.toml", "case_sha256": "0" * 64, "settings": ["numerics.t_end=1e-08"],
            "expected_steps": 4, "file": "checkpoint_000000004.h5", "source": "checkpoint", "t": 1e-8, "step": 4,
            "n_particles": 5, "fields": {k: bitwise.digest(v) for k, v in arrays.items()}}


def _digests(runs: dict, ranks: int = 2) -> dict:
    return {"format": bitwise.FORMAT, "code": "worktree of the commit", "code_commit": "f" * 40, "ranks": ranks,
            "runs": runs}


def _write(path: Path, data: dict) -> Path:
    path.write_text(json.dumps(data))
    return path


def test_equal_digests_exit_0(tmp_path, capsys):
    a = _write(tmp_path / "a.json", _digests({"one": _record(), "two": _record(1)}))
    b = _write(tmp_path / "b.json", _digests({"one": _record(), "two": _record(1)}))
    assert bitwise.main(["--digests", str(a), "--reference", str(b)]) == 0
    out = capsys.readouterr().out
    assert "| one | 3 + t, step | equal |" in out and "| two | 3 + t, step | equal |" in out
    assert "2 of 2 runs bitwise equal" in out


def test_one_field_different_exit_1_names_it(tmp_path, capsys):
    other = _record()
    other["fields"]["P"] = bitwise.digest(np.arange(5.0))
    a = _write(tmp_path / "a.json", _digests({"one": _record(), "two": _record(1)}))
    b = _write(tmp_path / "b.json", _digests({"one": other, "two": _record(1)}))
    assert bitwise.main(["--digests", str(a), "--reference", str(b)]) == 1
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.startswith("| one |"))
    assert "different" in row and "fields P (max abs diff >=" in row and " x (" not in row
    assert "| two | 3 + t, step | equal |" in out and "different: one" in out


def test_step_time_and_missing_runs_or_fields_are_differences_new_fields_are_not(tmp_path):
    late = _record()
    late["step"], late["t"] = 5, 1.0000000000000002e-8
    fewer = copy.deepcopy(_record())
    del fewer["fields"]["P"]
    rows = bitwise.compare(_digests({"a": _record(), "b": fewer, "c": _record(), "d": _record()}),
                           _digests({"a": late, "b": _record(), "d": fewer}), ["a", "b", "c", "d"])
    details = {name: (equal, text) for name, _, equal, text in rows}
    assert not details["a"][0] and "step 4 vs 5" in details["a"][1]
    assert "t 1e-08 vs 1.0000000000000002e-08" in details["a"][1]
    assert not details["b"][0] and "only in B: P" in details["b"][1]
    assert not details["c"][0] and "no such run in B" in details["c"][1]
    # a field only the code under test has is a new output: listed, not a difference
    assert details["d"] == (True, "new in A: P")
    failed = dict(_record(), error="exit 3: run stopped")
    (_, _, equal, text), = bitwise.compare(_digests({"a": failed}), _digests({"a": _record()}), ["a"])
    assert not equal and "failed on A: exit 3" in text


@pytest.mark.parametrize("argv, flag", [
    (["--bogus"], "--bogus"),
    (["--ranks", "two", "--save", "x.json"], "--ranks"),
])
def test_bad_flag_exit_2_in_one_line(argv, flag, capsys):
    with pytest.raises(SystemExit) as stop:
        bitwise.main(argv)
    assert stop.value.code == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and flag in err


def test_bad_input_exit_2_names_the_flag(tmp_path, capsys):
    a = _write(tmp_path / "a.json", _digests({"one": _record()}))
    one_rank = _write(tmp_path / "one_rank.json", _digests({"one": _record()}, ranks=1))
    cases = [
        ([], "give --against COMMIT, --reference FILE or --save FILE"),
        (["--against", "HEAD", "--reference", str(a)], "--against and --reference"),
        (["--reference", str(tmp_path / "none.json")], "--reference"),
        (["--reference", str(_write(tmp_path / "bad.json", {"runs": {}}))], "not a digest file"),
        (["--digests", str(a), "--reference", str(one_rank)], "--digests 2"),
        (["--runs", "nope", "--save", str(tmp_path / "s.json")], "--runs nope"),
        (["--ranks", "0", "--save", str(tmp_path / "s.json")], "--ranks 0"),
        (["--save", str(tmp_path)], "--save"),  # a folder
        (["--against", "no-such-commit-anywhere"], "--against no-such-commit-anywhere"),
    ]
    for argv, said in cases:
        assert bitwise.main(argv) == 2, argv
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and said in err, (argv, err)


def _state_file(path: Path, gid, x, step: int = 4, checkpoint: bool = True) -> None:
    import h5py

    with h5py.File(path, "w") as f:
        f.create_dataset("gid", data=np.asarray(gid, dtype=np.int64))
        f.create_dataset("x", data=x)
        f.create_dataset("boxes_lower", data=np.zeros((2, 2)))
        if checkpoint:
            f.attrs["state"] = json.dumps({"t": 1e-8, "step": step})
        else:
            f.attrs["time"], f.attrs["step"] = 1e-8, step


def test_final_states_sorted_by_gid_and_differences_measured(tmp_path):
    x = np.arange(8.0).reshape(4, 2)
    a, b = tmp_path / "A" / "r", tmp_path / "B" / "r"
    a.mkdir(parents=True), b.mkdir(parents=True)
    _state_file(a / "snap_00001.h5", [0, 1, 2, 3], x, checkpoint=False)
    _state_file(a / "checkpoint_000000004.h5", [0, 1, 2, 3], x)
    # B: the same particles in another order (digests equal once sorted by gid) ...
    _state_file(b / "snap_00001.h5", [3, 1, 2, 0], x[[3, 1, 2, 0]], checkpoint=False)
    # ... its checkpoint is of an earlier step, so the last snapshot is the final state
    _state_file(b / "checkpoint_000000002.h5", [0, 1, 2, 3], x + 1, step=2)
    da, db = bitwise.digest_run(a), bitwise.digest_run(b)
    assert (da["source"], db["source"]) == ("checkpoint", "snapshot")
    assert set(da["fields"]) == {"gid", "x"} and da["fields"] == db["fields"]  # not the boxes
    assert da["step"] == db["step"] == 4 and da["n_particles"] == 4
    # one value changed by 0.5: named with the largest difference of the arrays
    moved = x.copy()
    moved[2, 1] += 0.5
    _state_file(b / "snap_00001.h5", [0, 1, 2, 3], moved, checkpoint=False)
    runs = ({"r": dict(da, settings=[])}, {"r": dict(bitwise.digest_run(b), settings=[])})
    (_, compared, equal, text), = bitwise.compare(_digests(runs[0]), _digests(runs[1]), ["r"],
                                                  (tmp_path / "A", tmp_path / "B"))
    assert not equal and "fields x (max abs diff 5.000e-01)" in text
    assert compared == "2 + t, step (checkpoint vs snapshot)"


def test_reference_lists_the_whole_set():
    ref = json.loads(REFERENCE.read_text())
    assert ref["format"] == bitwise.FORMAT and ref["code_commit"].startswith("ed00a2c") and ref["ranks"] == 2
    names = [run.name for run in bitwise.RUNS]
    assert len(names) == 10 and list(ref["runs"]) == names
    for name, run in zip(names, bitwise.RUNS):
        record = ref["runs"][name]
        assert "error" not in record and record["step"] == run.steps == 200, name
        assert record["source"] == "checkpoint" and len(record["fields"]) >= 13, name
        assert record["settings"] == bitwise.overrides(run), name  # the set the driver runs today
