"""A run folder as one file and back (pipeline.store.bundle): the same records, exact
trajectories, and a sweep that resumes on the imported folder."""
import numpy as np
import pandas as pd

from pipeline import store
from pipeline.run import provenance
from pipeline.solve import solve
from pipeline.store.atomic import read_table, sha256
from pipeline.store.bundle import export_run, import_run, main
from pipeline.verify import verify_trajectory


def test_a_run_exported_and_imported_is_the_same_run(tmp_path, small, first_verified, capsys):
    cfg, prob, solver = small
    res, _ = first_verified
    run = tmp_path / "study"
    store.write_result(run, res, provenance(cfg), cfg)
    # a solve that errors before any solution: fewer columns, no trajectory
    err = solve(cfg, seed=99, prob=prob, solver=solver, x0=np.zeros(3))
    store.write_result(run, err, provenance(cfg), cfg)
    assert export_run(run, tmp_path / "study.parquet") == {"records": 2, "trajectories": 1}
    back = tmp_path / "elsewhere" / "study"
    assert import_run(tmp_path / "study.parquet", back)["records"] == 2
    pd.testing.assert_frame_equal(store.load_records(run), store.load_records(back))
    for seed in (res.seed, 99):  # each record file keeps its own columns and types
        a, b = (read_table(store.record_path(r, "flat", seed)) for r in (run, back))
        assert a.schema == b.schema and a.to_pandas().equals(b.to_pandas())
    # the trajectory's exact bytes: the record's SHA-256 holds, and it re-verifies
    path = store.trajectory_path(back, "flat", res.seed)
    assert sha256(path) == store.load_records(back).set_index("seed").loc[
        res.seed, "trajectory_sha256"]
    arrays = store.trajectory_arrays(store.load_trajectories(back, "flat", [res.seed]))
    assert verify_trajectory(cfg, arrays).verified
    # a sweep resumed there skips both seeds: same seeds, same configuration
    assert store.finished_seeds(back, "flat") == {res.seed, 99}
    assert store.config_hashes(p for p in (back / store.RECORDS).rglob("*.parquet")) == \
        store.config_hashes(p for p in (run / store.RECORDS).rglob("*.parquet"))
    # importing again keeps what is there; the command line says what it did
    assert main(["import", str(tmp_path / "study.parquet"), str(back)]) == 0
    assert "records 0, trajectories 0, kept 2" in capsys.readouterr().out
    assert main(["export", str(tmp_path / "empty"), str(tmp_path / "x.parquet")]) == 2
    assert "no valid record" in capsys.readouterr().err


def test_a_bundle_carries_the_stage_cache_when_asked(tmp_path, small, first_verified):
    """The stage cache goes with ``--stage-cache`` and serves the same entry after import;
    without it a bundle has none (the docs/data bundles stay small)."""
    from pipeline.store import StageCache
    cfg, _, _ = small
    res, _ = first_verified
    run = tmp_path / "study"
    store.write_result(run, res, provenance(cfg), cfg)
    start = np.linspace(0.0, 1.0, 5)
    StageCache(run, "flat", 1e-6).put(1, start, seed=3, result={"cot": 0.5}, solution=[1.0])
    assert "stage_cache" not in export_run(run, tmp_path / "plain.parquet")
    counts = export_run(run, tmp_path / "carry.parquet", stage_cache=True)
    assert counts == {"records": 1, "trajectories": 1, "stage_cache": 1}
    back = tmp_path / "elsewhere"
    assert import_run(tmp_path / "carry.parquet", back)["stage_cache"] == 1
    assert StageCache(back, "flat", 1e-6).get(1, start + 5e-7) == (3, {"cot": 0.5}, [1.0])
    assert StageCache(back, "flat", 1e-6).get(1, start + 2e-6) is None
    assert "stage_cache" not in import_run(tmp_path / "plain.parquet", tmp_path / "p")
