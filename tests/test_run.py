"""The sweep runner for real: subprocesses, kill -9, crashing workers, dask, submitit.

A crashing or hanging solve is injected from outside the code under test (the fixture
``faults_env``, tests/faults/sitecustomize.py). A real dask scheduler and workers started
from the command line, and a full disk, are in tests/test_cluster.py and
tests/test_full_disk.py."""
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hydra.errors import ConfigCompositionException

from pipeline import store
from pipeline.compose import compose
from pipeline.provenance import config_hash, solve_config_yaml

from presets import SMALL

ROOT = Path(__file__).resolve().parent.parent
# For tests of the runner's mechanics, not of the gait: every solve stops after 40 iterations
# (0.6 s instead of 2-4 s; a failed solve is a record like any other)
QUICK = "solver.max_iter=40"


def _cmd(*args):
    flags = [a for a in args if a.startswith("--")]  # Hydra flags before the overrides
    return [sys.executable, "-m", "pipeline.run", *flags, *SMALL,
            *[a for a in args if not a.startswith("--")]]


def _run(*args, env=None, timeout=600):
    return subprocess.run(_cmd(*args), cwd=ROOT, capture_output=True, text=True,
                          timeout=timeout, env={**os.environ, **(env or {})})


def test_resume_after_kill_9(tmp_path):
    # quick solves, 8 seeds: the kill still lands mid-solve, with 2-6 records to go
    args = [QUICK, "sweep.name=k9", "sweep.seeds=8", "sweep.n_jobs=2", f"paths.runs={tmp_path}"]
    run_dir = tmp_path / "k9"
    proc = subprocess.Popen(_cmd(*args), cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 300
    while time.time() < deadline:
        if len(list((run_dir / "records").glob("terrain=flat/seed=*.parquet"))) >= 2:
            break
        time.sleep(0.2)
    else:
        os.killpg(proc.pid, signal.SIGKILL)
        pytest.fail("the sweep wrote no records in time")
    os.killpg(proc.pid, signal.SIGKILL)  # parent and workers, mid-solve
    proc.wait()
    valid, corrupt = store.scan(run_dir)
    assert corrupt == []  # a killed write never leaves a file the loader accepts as valid
    first = store.load_records(run_dir)
    assert 2 <= len(first) < 8
    stamps = dict(zip(first["seed"], first["finished_at"]))
    out = _run(*args)
    assert out.returncode == 0, out.stderr
    recs = store.load_records(run_dir)
    assert sorted(recs["seed"].tolist()) == list(range(8))  # exactly once each
    assert recs["seed"].is_unique
    for seed, stamp in stamps.items():  # finished seeds were skipped, not recomputed
        assert recs.loc[recs["seed"] == seed, "finished_at"].item() == stamp
    assert f"skipped {len(stamps)}" in out.stdout
    # more seeds: only the new one runs
    out = _run(*[a for a in args if not a.startswith("sweep.seeds")], "sweep.seeds=9")
    assert "solved    1" in out.stdout and "skipped 8" in out.stdout


def test_seed_blocks_advance_every_terrain_together(tmp_path):
    """``sweep.seed_block``: seed 0 of both terrains is stored before seeds 1-2 start."""
    args = [QUICK, "sweep.name=blk", "sweep.seed_block=1", "sweep.n_jobs=2",
            "sweep.terrains=[flat,ramp_up_0.1]", f"paths.runs={tmp_path}"]
    out = _run(*args, "sweep.seeds=2")
    assert out.returncode == 0, out.stderr
    recs = store.load_records(tmp_path / "blk")
    assert sorted(recs.groupby("terrain").size()) == [2, 2]
    first, later = recs[recs["seed"] < 1], recs[recs["seed"] >= 1]
    assert first["finished_at"].max() <= later["started_at"].min()
    assert out.stdout.count("solved    2") == 2 and out.stdout.count("skipped 0") == 2
    out = _run(*args, "sweep.seeds=3")  # resume: one new seed per terrain, two skipped
    assert out.returncode == 0, out.stderr
    assert out.stdout.count("solved    1") == 2 and out.stdout.count("skipped 2") == 2
    study = out.stdout.split("over every run of this sweep:")[1]  # both runs together
    assert study.count("stored    3/3") == 2 and "stored    6/6    verified" in study
    assert "0 to go" in study


def test_each_worker_builds_the_problem_once(tmp_path):
    """Under ``python -m pipeline.run`` a task function pickled by value would bring an empty
    problem cache with every seed and rebuild the problem (3 s a seed at full size)."""
    out = _run(QUICK, "sweep.name=cache", "sweep.seeds=6", "sweep.n_jobs=2",
               f"paths.runs={tmp_path}")
    assert out.returncode == 0, out.stderr
    recs = store.load_records(tmp_path / "cache")
    assert len(recs) == 6
    built = recs[recs["build_s"] > 0]
    assert len(built) <= recs["worker_pid"].nunique() <= 3, recs[["seed", "worker_pid", "build_s"]]
    assert len(built) < len(recs)
    assert set(recs["variant"]) == {""}  # a plain sweep: no variant (tests/test_variants.py)


def test_a_corrupt_record_is_recomputed_and_a_folder_holds_one_configuration(tmp_path):
    args = [QUICK, "sweep.name=cor", "sweep.seeds=2", "sweep.n_jobs=1", f"paths.runs={tmp_path}"]
    assert _run(*args).returncode == 0
    path = store.record_path(tmp_path / "cor", "flat", 1)
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.warns(RuntimeWarning):
        assert len(store.load_records(tmp_path / "cor")) == 1
    out = _run(*args)
    assert "corrupt" in out.stderr
    assert sorted(store.load_records(tmp_path / "cor")["seed"]) == [0, 1]
    assert list((tmp_path / "cor" / "records" / "terrain=flat").glob("*.corrupt"))
    # another configuration in the same folder is refused, naming the key to change
    first = set(store.load_records(tmp_path / "cor")["config_hash"])
    out = _run(*args, "formulation.d_min=0.25")
    assert out.returncode == 2
    assert "another configuration" in out.stderr and "sweep.name" in out.stderr
    out = _run(*args, "formulation.d_min=0.25", "sweep.force=true")
    assert out.returncode == 0, out.stderr
    recs = store.load_records(tmp_path / "cor")
    assert len(recs) == 2 and recs["config_hash"].nunique() == 1
    assert set(recs["config_hash"]).isdisjoint(first)


def test_sweep_keys_are_not_hashed():
    """Every sweep key leaves the config hash alone; the config has no test-only keys."""
    plain = compose(SMALL)
    other = compose(SMALL + ["sweep.seeds=7", "sweep.dask_timeout_s=5", "sweep.watchdog_s=9",
                             "sweep.n_jobs=1", "sweep.store_trajectories=false"])
    assert other.sweep.seeds == 7
    assert config_hash(plain) == config_hash(other)
    assert "sweep" not in solve_config_yaml(other)
    assert config_hash(plain) != config_hash(compose(SMALL + ["formulation.d_min=0.25"]))
    with pytest.raises(ConfigCompositionException, match="debug_crash_seeds"):  # tests/faults/
        compose(SMALL + ["sweep.debug_crash_seeds=[1]"])


@pytest.mark.parametrize("jobs", [1, 2])
def test_a_crashing_worker_becomes_a_record(tmp_path, jobs, faults_env):
    out = _run(QUICK, "sweep.name=crash", "sweep.seeds=3", f"sweep.n_jobs={jobs}",
               f"paths.runs={tmp_path}", env=faults_env(crash=[1]))
    assert out.returncode == 0, out.stderr
    recs = store.load_records(tmp_path / "crash").set_index("seed")
    assert sorted(recs.index) == [0, 1, 2]
    assert recs.loc[1, "status"] == "crashed"
    assert not recs.loc[1, "verified"]
    assert set(recs.loc[[0, 2], "status"]) <= {"Solve_Succeeded", "Infeasible_Problem_Detected",
                                               "Maximum_Iterations_Exceeded",
                                               "Restoration_Failed"}


@pytest.mark.parametrize("overrides, limit", [
    (["method=one_stage"], 100),  # the first stage alone
    ([], 200),  # the defaults: explore and polish
    (["method.stages=[{name: a, start: guess}, {name: b}, {name: c, solver: {max_wall_time: 30}}]"],
     230),  # three stages, the last with its own limit
])
def test_the_watchdog_gives_each_stage_its_wall_time(overrides, limit):
    """A slow stage 1 must not leave its polish to the watchdog: IPOPT's limit is per stage."""
    from pipeline.backends import solve_time_limit

    cfg = compose(overrides + ["solver.max_wall_time=100", "sweep.watchdog_s=7"])
    assert solve_time_limit(cfg) == limit + 7


def test_a_hanging_solve_is_stopped_by_the_watchdog(tmp_path, faults_env):
    t0 = time.time()
    # watchdog 3 + 9 s: a normal solve (worker start and problem build included) must finish
    # within it also on a slow, loaded machine (with 3 + 5 s seed 0 was once killed too; a
    # 40-iteration solve takes 0.6 s); the hung seed waits for it twice (pool, then alone)
    out = _run(QUICK, "sweep.name=hang", "sweep.seeds=2", "sweep.n_jobs=2",
               "solver.max_wall_time=3", "sweep.watchdog_s=9", f"paths.runs={tmp_path}",
               env=faults_env(hang=[1]))
    assert out.returncode == 0, out.stderr
    recs = store.load_records(tmp_path / "hang").set_index("seed")
    assert recs.loc[1, "status"] == "timeout"
    assert recs.loc[0, "status"] != "timeout"
    assert time.time() - t0 < 120


@pytest.mark.parametrize("rejects, kept", [
    ("trajectory", "scalars"),  # the trajectory table is rejected: the record keeps the solve
    ("solution", "seed"),  # any record with a COT is rejected: only the seed and the error
])
def test_a_result_the_store_rejects_becomes_a_record(tmp_path, monkeypatch, rejects, kept):
    """A value the store cannot write ends one solve as ``store_error``, not the sweep."""
    import math

    from pipeline import run as runner
    from pipeline.provenance import provenance

    cfg = compose(SMALL + ["sweep.name=st", f"paths.runs={tmp_path}"])
    real = store.write_result

    def picky(run_dir, result, prov, cfg):
        if rejects == "trajectory" and result.trajectory is not None:
            real(run_dir, result, prov, cfg)  # written, then an error: a half-stored solve
            raise ValueError("column 'q' has the wrong shape")
        if rejects == "solution" and math.isfinite(result.cot):
            raise ValueError("column 'q' has the wrong shape")
        return real(run_dir, result, prov, cfg)

    monkeypatch.setattr(store, "write_result", picky)
    out = runner.solve_task(cfg, 0, str(tmp_path / "st"), dict(provenance(cfg), variant=""))
    rec = store.load_records(tmp_path / "st").iloc[0]
    assert out["status"] == rec["status"] == "store_error" and not rec["verified"]
    assert "wrong shape" in rec["message"]
    assert (rec["iterations"] > 0 and rec["cot"] > 0) == (kept == "scalars"), rec
    assert not list((tmp_path / "st").glob("trajectories/**/*.parquet"))  # none half-stored
    assert not list((tmp_path / "st").glob(".inflight/**/seed=*"))


def test_a_full_disk_while_storing_is_not_a_store_error(tmp_path, monkeypatch):
    import errno

    from pipeline import run as runner
    from pipeline.provenance import provenance

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(store, "write_result", full)
    cfg = compose(SMALL + ["sweep.name=full", f"paths.runs={tmp_path}"])
    with pytest.raises(OSError, match="No space"):
        runner.solve_task(cfg, 0, str(tmp_path / "full"), dict(provenance(cfg), variant=""))


def test_dask_backend_with_a_local_cluster(tmp_path):
    distributed = pytest.importorskip("distributed")
    from pipeline.run import run

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        cfg = compose(SMALL + [QUICK, "sweep.name=dask", "sweep.seeds=2", "sweep.backend=dask",
                               f"sweep.dask_address={cluster.scheduler_address}",
                               f"paths.runs={tmp_path}"])
        summaries = run(cfg, progress=False)
    recs = store.load_records(tmp_path / "dask")
    assert sorted(recs["seed"]) == [0, 1]
    assert summaries[0].done == 2
    assert (recs["wall_s"] > 0).all()


def test_submitit_local_multirun_over_terrains(tmp_path):
    pytest.importorskip("hydra_plugins.hydra_submitit_launcher")
    out = _run("--multirun", "hydra/launcher=submitit_local", "terrain=flat,ramp_up_0.1",
               QUICK, "sweep.name=sub", "sweep.seeds=1", "sweep.n_jobs=1", f"paths.runs={tmp_path}",
               timeout=900)
    assert out.returncode == 0, out.stderr[-2000:]
    recs = store.load_records(tmp_path / "sub")
    assert sorted(recs["terrain"]) == ["flat", "ramp_up_0.1"]


@pytest.mark.parametrize("args, words", [
    (["terrain=nope"], "terrain"),  # Hydra's own errors
    (["sweep.bogus=1"], "bogus"),
    (["paths.runs=/etc/passwd/runs"], "paths.runs"),  # ours, printed by the command line
    (["solver=ipopt_ma57"], "could not use 'ma57'"),
])
def test_bad_input_fails_before_any_solve(tmp_path, args, words):
    runs = [] if any(a.startswith("paths.runs") for a in args) else [f"paths.runs={tmp_path}"]
    out = _run(*args, *runs, timeout=120)
    assert out.returncode != 0
    assert words in out.stderr, out.stderr[-1500:]
    assert not list(tmp_path.rglob("*.parquet"))


# The command line prints these ConfigErrors as the paths.runs case above (one interpreter
# per case cost 3 s each): raised by compose() or run(), before any solve.
@pytest.mark.parametrize("args, words", [
    (["sweep.terrains=[flat,moon]"], "unknown terrain 'moon'"),
    (["sweep.seeds=0"], "sweep.seeds"),
    (["sweep.seeds=-3"], "sweep.seeds"),
    (["sweep.seed_block=-1"], "sweep.seed_block"),
    (["nodes=[11,10,11,5]"], "odd node count"),
    (["formulation.dt_bounds=[0.04,0.005]"], "reversed bounds"),
    (["guess.u=[20,-20]"], "guess.u"),
    (["sweep.backend=mpi"], "sweep.backend"),
    (["sweep.backend=dask"], "sweep.dask_address"),
    (["sweep.dask_timeout_s=0"], "sweep.dask_timeout_s"),
])
def test_a_bad_config_is_refused_before_any_solve(tmp_path, args, words):
    from pipeline.config import ConfigError
    from pipeline.run import run

    with pytest.raises(ConfigError, match=re.escape(words)):
        run(compose([*SMALL, *args, f"paths.runs={tmp_path}"]), progress=False)
    assert not list(tmp_path.rglob("*.parquet"))
