"""Parquet storage of real reduced solves: layout, dtypes, round trips, corrupt files."""
import dataclasses
import math
import os
import types
import warnings

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from omegaconf import OmegaConf

from pipeline import store
from pipeline.store import atomic
from pipeline.compose import compose
from pipeline.solve import solve
from pipeline.verify import verify_trajectory

from presets import SMALL

PROVENANCE = {"config_hash": "abc123", "config_yaml": "terrain: flat\n", "git_commit": None,
              "hostname": "test-host", "started_at": "2024-01-01T00:00:00+00:00",
              "ipopt_options": {"ipopt.tol": 1e-8, "ipopt.max_iter": 3000}}


@pytest.fixture(scope="module")
def solved(first_verified):
    return first_verified


def _errored(small, seed):
    """A real solve that errors before any solution exists (wrong guess size)."""
    cfg, prob, solver = small
    res = solve(cfg, seed=seed, prob=prob, solver=solver, x0=np.zeros(3))
    assert res.status == "error" and res.trajectory is None
    return res


def _same(a, b):
    if isinstance(a, float) and math.isnan(a):
        return isinstance(b, float) and math.isnan(b)
    return a == b and type(a) is type(b)


def _dotfiles(root):
    return [p for p in root.rglob(".*")]


def test_record_round_trip_with_dtypes(tmp_path, small, solved):
    cfg, _, _ = small
    res, _ = solved
    run = tmp_path / "sweepA"
    path = store.write_result(run, res, PROVENANCE, cfg)
    assert path == run / "records" / "terrain=flat" / f"seed={res.seed}.parquet"
    assert path == store.record_path(run, "flat", res.seed)
    assert store.trajectory_path(run, "flat", res.seed).is_file()
    df = store.load_records(run)
    assert len(df) == 1
    assert not isinstance(df["terrain"].dtype, pd.CategoricalDtype)
    for col in ("terrain", "formulation", "status", "message", "failed_checks", "sweep"):
        assert pd.api.types.is_string_dtype(df[col].dtype), (col, df[col].dtype)
    assert df["seed"].dtype == np.int64
    assert df["verified"].dtype == bool and df["has_trajectory"].dtype == bool
    assert df["cot"].dtype == np.float64 and df["n_variables"].dtype == np.int64
    row = {k: (v.item() if hasattr(v, "item") else v) for k, v in df.iloc[0].items()}
    rec = res.record()
    for k, v in rec.items():
        assert _same(row[k], v), (k, row[k], v)
    assert row["verified"] is True and row["cot"] == rec["cot"] > 0
    assert row["sweep"] == "sweepA" and row["schema_version"] == 1
    assert row["has_trajectory"] is True
    assert row["config_hash"] == "abc123" and row["hostname"] == "test-host"
    assert row["ipopt_options"] == '{"ipopt.max_iter": 3000, "ipopt.tol": 1e-08}'
    assert row["git_commit"] is None or pd.isna(row["git_commit"])
    assert _dotfiles(run) == []
    with pytest.raises(ValueError, match="overwrite"):
        store.write_result(run, res, {"cot": 1.0}, cfg)


def test_trajectory_round_trip_reverifies(tmp_path, small, solved):
    cfg, _, _ = small
    res, _ = solved
    run = tmp_path / "sweepA"
    store.write_result(run, res, PROVENANCE, cfg)
    df = store.load_trajectories(run, terrain="flat", seeds=[res.seed])
    orig = res.trajectory
    n_nodes = orig["q"].shape[0]
    assert len(df) == n_nodes == 24
    assert list(df.columns[:6]) == ["terrain", "seed", "domain", "domain_name", "node", "time"]
    assert not isinstance(df["terrain"].dtype, pd.CategoricalDtype)
    assert df["seed"].dtype == np.int64
    assert df["domain"].dtype == np.int32 and df["node"].dtype == np.int32
    assert df["q_knee_A"].dtype == np.float64
    assert {"u_hip_A", "u_ankle_B", "lam_t_A_toe", "imp_n_B_heel", "pow_neg_knee_B",
            "dt", "step_length"} <= set(df.columns)
    assert "u_x" not in df.columns and len([c for c in df.columns if c.startswith("u_")]) == 6
    assert df["domain_name"].tolist()[:8] == ["flat_foot"] * 7 + ["heel_off"]
    # derived and boundary columns
    assert np.array_equal(df["lam_t_B_toe"], orig["lam_tp"][:, 3] - orig["lam_tm"][:, 3])
    first = df["node"] == 0
    assert first.sum() == 4
    assert df.loc[~first, "imp_n_A_heel"].isna().all()
    assert np.array_equal(df.loc[first, "imp_n_A_heel"], orig["imp_n"][0])
    assert np.array_equal(df.loc[df["domain"] == 2, "dt"].unique(), orig["dt"][0, 2:3])
    back = store.trajectory_arrays(df)
    assert set(back) == set(orig)
    for k in orig:
        assert back[k].shape == orig[k].shape, k
        assert np.array_equal(back[k], orig[k], equal_nan=orig[k].dtype.kind == "f"), k
    check = verify_trajectory(cfg, back)
    assert check.verified, check.failed_families
    assert check.metrics["cot_integrated"] == pytest.approx(res.cot_integrated, rel=1e-12)


def test_several_terrains_seeds_and_failures(tmp_path, small, solved):
    cfg, prob, _ = small
    res, earlier = solved
    run = tmp_path / "sweepB"
    ramp_cfg = compose(SMALL + ["terrain=ramp_up_0.1"])
    ramp = solve(ramp_cfg, seed=0)  # any status: only storage is under test
    failed_cfg = compose(SMALL + ["solver.max_iter=3"])
    failed = solve(failed_cfg, seed=7, prob=prob)
    assert failed.status == "Maximum_Iterations_Exceeded" and not failed.verified
    errored = _errored(small, seed=2 if res.seed != 2 else 3)
    # written out of order
    store.write_result(run, ramp, PROVENANCE, ramp_cfg)
    store.write_result(run, failed, PROVENANCE, failed_cfg)
    store.write_result(run, res, PROVENANCE, cfg)
    store.write_result(run, errored, PROVENANCE, cfg)
    with pytest.raises(ValueError, match="terrain"):
        store.write_result(run, ramp, PROVENANCE, cfg)
    df = store.load_records(run)
    keys = list(zip(df["terrain"], df["seed"]))
    assert keys == sorted(keys) and len(keys) == 4
    assert keys[-1] == ("ramp_up_0.1", 0)
    assert store.finished_seeds(run, "flat") == {res.seed, errored.seed, 7}
    assert store.finished_seeds(run, "ramp_up_0.1") == {0}
    assert store.finished_seeds(run, "stair_up") == set()
    by = df.set_index(["terrain", "seed"])
    assert by.loc[("flat", 7), "status"] == "Maximum_Iterations_Exceeded"
    assert by.loc[("flat", 7), "iterations"] == failed.iterations
    assert not by.loc[("flat", 7), "verified"] and by.loc[("flat", 7), "has_trajectory"]
    assert by.loc[("flat", errored.seed), "status"] == "error"
    assert not by.loc[("flat", errored.seed), "has_trajectory"]
    assert math.isnan(by.loc[("flat", errored.seed), "cot"])  # no dt_*/metrics: NaN
    assert by.loc[("ramp_up_0.1", 0), "status"] == ramp.status
    assert df["verified"].dtype == bool and df["seed"].dtype == np.int64
    assert not isinstance(df["terrain"].dtype, pd.CategoricalDtype)
    assert not store.trajectory_path(run, "flat", errored.seed).exists()
    # trajectories: the errored solve has none; filters select
    tr = store.load_trajectories(run)
    assert sorted(set(zip(tr["terrain"], tr["seed"]))) == [
        ("flat", res.seed), ("flat", 7), ("ramp_up_0.1", 0)]
    assert len(tr) == 3 * 24
    only = store.load_trajectories(run, terrain="flat", seeds=[7, errored.seed])
    assert set(only["seed"]) == {7}
    assert np.array_equal(store.trajectory_arrays(only)["q"], failed.trajectory["q"])
    with pytest.raises(ValueError, match="3 solves"):
        store.trajectory_arrays(tr)
    # an earlier solve rewritten in place replaces the record (no duplicate row)
    store.write_result(run, failed, {**PROVENANCE, "hostname": "other"}, failed_cfg)
    df2 = store.load_records(run)
    assert len(df2) == 4
    assert df2.set_index(["terrain", "seed"]).loc[("flat", 7), "hostname"] == "other"


def test_empty_run_dir(tmp_path):
    df = store.load_records(tmp_path / "nothing")
    assert df.empty and {"terrain", "seed", "status", "verified"} <= set(df.columns)
    assert store.load_trajectories(tmp_path / "nothing").empty
    assert store.scan(tmp_path / "nothing") == ({}, [])
    assert store.finished_seeds(tmp_path / "nothing", "flat") == set()


def test_corrupt_files_are_detected_skipped_and_quarantined(tmp_path, small, solved):
    cfg, _, _ = small
    res, _ = solved
    run = tmp_path / "sweepC"
    good = store.write_result(run, res, PROVENANCE, cfg)
    truncated = store.write_result(run, _errored(small, seed=11), PROVENANCE, cfg)
    size = truncated.stat().st_size
    with open(truncated, "r+b") as fh:
        fh.truncate(size // 2)
    d = good.parent
    garbage = d / "seed=12.parquet"
    garbage.write_bytes(b"this is not parquet" * 10)
    mismatch = d / "seed=13.parquet"  # a copy of seed res.seed's record
    mismatch.write_bytes(good.read_bytes())
    two_rows = d / "seed=14.parquet"
    pq.write_table(pa.table({"terrain": ["flat"] * 2, "seed": [14, 14],
                             "status": ["x"] * 2, "verified": [True] * 2}), two_rows)
    no_cols = d / "seed=15.parquet"
    pq.write_table(pa.table({"terrain": ["flat"], "seed": [15]}), no_cols)
    leftover = d / ".seed=16.parquet.tmp-4242"  # a write killed half way
    leftover.write_bytes(good.read_bytes()[:100])
    bad = {truncated, garbage, mismatch, two_rows, no_cols}

    valid, corrupt = store.scan(run)
    assert valid == {("flat", res.seed): good}
    assert set(corrupt) == bad
    assert store.scan(run, "flat") == (valid, corrupt)  # a resume reads its terrain only
    assert store.scan(run, "ramp_up_0.1") == ({}, [])
    with pytest.warns(RuntimeWarning) as caught:
        df = store.load_records(run)
    message = str(caught[0].message)
    assert "5 corrupt" in message
    for p in bad:
        assert str(p) in message
    assert df["seed"].tolist() == [res.seed]
    assert store.finished_seeds(run, "flat") == {res.seed}

    moved = store.quarantine(corrupt)
    assert sorted(moved) == sorted(p.with_name(p.name + ".corrupt") for p in bad)
    assert all(p.is_file() for p in moved) and not any(p.exists() for p in bad)
    assert moved[0].stat().st_size > 0  # kept for inspection
    assert store.scan(run) == ({("flat", res.seed): good}, [])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert len(store.load_records(run)) == 1
    assert leftover.exists()  # ignored, not touched
    # a second corrupt file of the same name does not overwrite the first quarantined one
    garbage.write_bytes(b"again")
    assert store.quarantine([garbage]) == [garbage.with_name("seed=12.parquet.corrupt.1")]


def test_damaged_trajectory_is_not_returned(tmp_path, small, solved):
    cfg, _, _ = small
    res, _ = solved
    run = tmp_path / "sweepD"
    store.write_result(run, res, PROVENANCE, cfg)
    tpath = store.trajectory_path(run, "flat", res.seed)
    data = bytearray(tpath.read_bytes())
    data[len(data) // 3] ^= 0xFF
    tpath.write_bytes(bytes(data))
    with pytest.warns(RuntimeWarning, match="SHA-256"):
        assert store.load_trajectories(run).empty


def test_writes_are_atomic(tmp_path, small, solved, monkeypatch):
    cfg, _, _ = small
    res, _ = solved
    run = tmp_path / "sweepE"
    calls = []
    real_replace, real_fsync = os.replace, os.fsync
    fsynced = []

    def spy_replace(src, dst):
        calls.append((os.fspath(src), os.fspath(dst)))
        return real_replace(src, dst)

    def spy_fsync(fd):
        fsynced.append(fd)
        return real_fsync(fd)

    monkeypatch.setattr(atomic.os, "replace", spy_replace)
    monkeypatch.setattr(atomic.os, "fsync", spy_fsync)
    store.write_result(run, res, PROVENANCE, cfg)
    assert [os.path.basename(d) for _, d in calls] == [f"seed={res.seed}.parquet"] * 2
    assert "trajectories" in calls[0][1] and "records" in calls[1][1]  # record last
    for src, dst in calls:
        assert os.path.dirname(src) == os.path.dirname(dst)
        assert os.path.basename(src).startswith(f".seed={res.seed}.parquet.tmp-{os.getpid()}")
        assert not os.path.exists(src)
    assert len(fsynced) >= 2
    assert _dotfiles(run) == []

    # a crash between the trajectory and the record: no record, no usable result
    run2 = tmp_path / "sweepF"

    def crash_on_record(src, dst):
        if "records" in os.fspath(dst):
            raise OSError("simulated crash")
        return real_replace(src, dst)

    monkeypatch.setattr(atomic.os, "replace", crash_on_record)
    with pytest.raises(OSError, match="simulated"):
        store.write_result(run2, res, PROVENANCE, cfg)
    assert store.trajectory_path(run2, "flat", res.seed).exists()  # orphan trajectory
    assert _dotfiles(run2) == []  # the temporary was cleaned up
    assert store.scan(run2) == ({}, [])
    assert store.finished_seeds(run2, "flat") == set()
    assert store.load_trajectories(run2).empty


# ------------------------------------------------------------------------ stored configs
def _stored_yaml(cfg):
    """A record's ``config_yaml`` as the runner writes it (the keys that change a solve)."""
    node = OmegaConf.to_container(OmegaConf.structured(cfg), enum_to_str=True)
    for key in ("seed", "sweep", "paths", "output"):
        node.pop(key, None)
    return OmegaConf.to_yaml(OmegaConf.create(node), sort_keys=True)


def test_record_config_reads_old_guess_key_names(tmp_path, small, solved):
    """A record written by the old code (guess keys joint_velocity, torque, ...) still
    rebuilds its own configuration, not conf/'s."""
    cfg, _, _ = small
    res, _ = solved
    fields = {f.name for f in dataclasses.fields(cfg.guess)}
    torque = "u" if "u" in fields else "torque"  # whichever spelling the schema has now
    want = dataclasses.replace(cfg, guess=dataclasses.replace(cfg.guess, **{torque: [-7.0, 7.0]}))
    node = OmegaConf.to_container(OmegaConf.create(_stored_yaml(want)))
    # the fixture of /work/ref_runs/smoke's records: the guess group under its old names
    old_names = {new: old for old, new in store.GUESS_ALIASES.items()}
    node["guess"] = {old_names.get(k, k): v for k, v in node["guess"].items()}
    assert {"joint_velocity", "torque", "normal_force", "step_length"} <= set(node["guess"])
    assert node["robot"]["joint_velocity"] == cfg.robot.joint_velocity  # not a guess key
    old_yaml = OmegaConf.to_yaml(OmegaConf.create(node), sort_keys=True)
    run = tmp_path / "sweepG"
    store.write_result(run, res, {**PROVENANCE, "config_yaml": old_yaml}, cfg)
    rec = store.load_records(run).iloc[0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no fallback to conf/
        got = store.record_config(rec)
    assert getattr(got.guess, torque) == [-7.0, 7.0]
    assert _stored_yaml(got) == _stored_yaml(want)
    # only the guess group is translated, and only old names the schema lacks
    out = store.translate_aliases(OmegaConf.create(
        {"guess": {"torque": [1.0, 2.0], "dt": [0.01, 0.02]}, "robot": {"joint_velocity": 9.0}}))
    assert OmegaConf.to_container(out) == {"guess": {torque: [1.0, 2.0], "dt": [0.01, 0.02]},
                                           "robot": {"joint_velocity": 9.0}}
    # a config_yaml that does not load at all still falls back to conf/, with a warning
    bad = rec.copy()
    bad["config_yaml"] = "guess:\n  no_such_key: [0, 1]\n"
    with pytest.warns(RuntimeWarning, match="does not load"):
        fallback = store.record_config(bad)
    assert fallback.terrain.name == "flat"


def test_write_result_takes_any_result_like_object(tmp_path, small, solved):
    """write_result is duck-typed (StorableResult): the same files from a plain namespace."""
    cfg, _, _ = small
    res, _ = solved
    plain = types.SimpleNamespace(terrain=res.terrain, seed=res.seed,
                                  trajectory=res.trajectory, record=res.record)
    a = store.write_result(tmp_path / "a" / "sweep", res, PROVENANCE, cfg)
    b = store.write_result(tmp_path / "b" / "sweep", plain, PROVENANCE, cfg)
    assert a.read_bytes() == b.read_bytes()
    ta = store.trajectory_path(tmp_path / "a" / "sweep", res.terrain, res.seed)
    tb = store.trajectory_path(tmp_path / "b" / "sweep", res.terrain, res.seed)
    assert ta.read_bytes() == tb.read_bytes()
