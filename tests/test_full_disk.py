"""A sweep whose ``paths.runs`` fills up: one line, a non-zero exit, valid records, a resume.

The full disk is simulated below ``pipeline`` (no hook in the code under test): a
``sitecustomize.py`` on PYTHONPATH, which every process of the sweep runs at start-up (the
runner and its loky workers), makes the Parquet write after N complete files under
``paths.runs`` write a few bytes and fail with ``OSError(ENOSPC)``, like a full tmpfs.
"""
import errno
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline import store

ROOT = Path(__file__).resolve().parent.parent
SMALL = ["nodes=[7,7,7,3]", "terrain=flat", "method=one_stage"]
FULL_DISK = '''
import errno
import os
from pathlib import Path

import pyarrow.parquet as pq

_ROOT = Path(os.environ["HTO_TEST_FULL_DIR"]).resolve()
_AFTER = int(os.environ["HTO_TEST_FULL_AFTER"])
_write = pq.write_table


def write_table(table, where, *args, **kwargs):
    target = Path(getattr(where, "name", where)).resolve()
    if _ROOT in target.parents:
        complete = sum(1 for _ in _ROOT.rglob("[!.]*.parquet"))  # not temporary dot-files
        if complete >= _AFTER:
            if hasattr(where, "write"):
                where.write(b"PAR1" + bytes(100))  # the start of a file, then the disk is full
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
    return _write(table, where, *args, **kwargs)


pq.write_table = write_table
'''


def _run(args, env=None):
    clean = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    return subprocess.run([sys.executable, "-m", "pipeline.run", *args], cwd=ROOT,
                          capture_output=True, text=True, timeout=600,
                          env={**clean, **(env or {})})


def _check_stored(run_dir: Path, seeds):
    valid, corrupt = store.scan(run_dir)
    assert corrupt == []
    assert sorted(seed for (_, seed) in valid) == list(seeds)
    assert not [p for p in run_dir.rglob(".*") if p.is_file()]  # no temporary file left
    recs = store.load_records(run_dir)
    assert sorted(recs["seed"]) == list(seeds)
    traj = store.load_trajectories(run_dir, "flat")  # the trajectories of the records load
    assert sorted(traj["seed"].unique()) == list(seeds)
    return recs


def test_a_full_disk_stops_the_sweep_with_one_line_and_a_rerun_resumes(tmp_path):
    runs = tmp_path / "runs"
    site = tmp_path / "full_disk"
    site.mkdir()
    (site / "sitecustomize.py").write_text(FULL_DISK)
    # solves stopped after 40 iterations: records and trajectories like any (0.6 s each)
    args = [*SMALL, "solver.max_iter=40", "sweep.name=full", "sweep.seeds=4", "sweep.n_jobs=1",
            f"paths.runs={runs}"]
    # 5 files fit: seeds 0 and 1 (trajectory + record each) and seed 2's trajectory
    out = _run(args, env={"PYTHONPATH": str(site), "HTO_TEST_FULL_DIR": str(runs),
                          "HTO_TEST_FULL_AFTER": "5"})
    assert out.returncode == 1, out.stderr[-3000:]
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, out.stderr[-3000:]  # one line, no traceback
    line = lines[0]
    assert line.startswith("sweep stopped: no space left to store solves under paths.runs=")
    assert f"paths.runs={runs}" in line and "No space left on device" in line
    assert f"2 solves are stored in {runs / 'full'}" in line
    assert "rerun the same command to resume" in line
    first = _check_stored(runs / "full", [0, 1])
    assert not list((runs / "full" / ".inflight").rglob("seed=*"))

    out = _run(args)  # space freed: the same command resumes
    assert out.returncode == 0, out.stderr[-3000:]
    assert "solved    2" in out.stdout and "skipped 2" in out.stdout
    recs = _check_stored(runs / "full", [0, 1, 2, 3]).set_index("seed")
    for seed, stamp in zip(first["seed"], first["finished_at"]):  # not recomputed
        assert recs.loc[seed, "finished_at"] == stamp


def test_a_full_disk_in_process_raises_sweep_stopped(tmp_path, monkeypatch):
    """The same with the sequential backend, in this process: ``run`` raises SweepStopped."""
    import pyarrow.parquet as pq

    from pipeline.compose import compose
    from pipeline.run import SweepStopped, run

    writes = []
    real = pq.write_table

    def write_table(table, where, *args, **kwargs):
        if len(writes) >= 3:  # seed 0 (2 files), seed 1's trajectory; then the disk is full
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        writes.append(where)
        return real(table, where, *args, **kwargs)

    monkeypatch.setattr(pq, "write_table", write_table)
    cfg = compose([*SMALL, "solver.max_iter=40", "sweep.name=seq", "sweep.seeds=3",
                   "sweep.backend=sequential",
                   "sweep.store_trajectories=true", f"paths.runs={tmp_path}"])
    with pytest.raises(SweepStopped, match=r"1 solve is stored .* rerun the same command"):
        run(cfg, progress=False)
    _check_stored(tmp_path / "seq", [0])
    monkeypatch.setattr(pq, "write_table", real)
    summaries = run(cfg, progress=False)
    assert summaries[0].skipped == 1 and summaries[0].done == 2
    _check_stored(tmp_path / "seq", [0, 1, 2])
