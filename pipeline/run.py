"""Sweeps: many seeded random-guess solves per terrain, in parallel, stored per solve.

    python -m pipeline.run terrain=ramp_up_0.1 sweep.seeds=50 sweep.n_jobs=2
    python -m pipeline.run experiment=table2            # the paper's study (make sweep)
    python -m pipeline.run --multirun terrain=flat,ramp_up_0.1 sweep.seeds=20
    python -m pipeline.run experiment=speed            # named variants, one sub-run each

Each solve is a pure function of (config, seed). Worker processes build the CasADi/IPOPT
problem of a terrain once and reuse it for every seed they get (CasADi objects are never
pickled); every finished solve is written at once as its own Parquet file, so a sweep that is
killed loses at most the solves in flight, and running the same command again resumes.
A worker that dies (segfault, out of memory) or hangs past the watchdog turns into a record
with status ``crashed`` / ``timeout`` for that seed, and a result the store cannot write
into one with status ``store_error``; the sweep goes on. A disk under
``paths.runs`` that fills up stops the sweep with one line (what is stored, how to resume) and
exit code 1. Where the solves run (loky, dask, sequential) and the dask cluster's environment
check are in :mod:`pipeline.backends`; the provenance columns in :mod:`pipeline.provenance`.

An experiment may list named variants (``sweep.variants``: a name and Hydra overrides each):
every variant's config is composed from the same overrides plus its own, and all of them are
checked before the first solve; each then runs as a sweep of its own in
``<paths.runs>/<sweep.name>/<variant>/`` (records carry a ``variant`` column).
"""
from __future__ import annotations

import os

# one BLAS/OpenMP thread per worker process: two solves per two cores, no oversubscription
for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import dataclasses  # noqa: E402
import errno  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from datetime import datetime, timezone  # noqa: E402
from pathlib import Path  # noqa: E402
from typing import Dict, List, Mapping, Optional, Sequence  # noqa: E402

from pipeline import backends, store  # noqa: E402
from pipeline.compose import to_object  # noqa: E402
from pipeline.config import Config, ConfigError, _require  # noqa: E402
from pipeline.guess import check_source  # noqa: E402
from pipeline.provenance import provenance  # noqa: E402
from pipeline.solve import SolveResult  # noqa: E402
from pipeline.summary import (TerrainSummary, merge_summaries, print_study,  # noqa: E402
                              print_summaries, seed_blocks)
from pipeline.variants import (check_solver, compose_variants,  # noqa: E402
                               one_configuration, terrains_of)

INFLIGHT = ".inflight"
# a full file system, or the user's quota on it: the sweep stops, the stored solves stay
DISK_FULL = (errno.ENOSPC, errno.EDQUOT)


class SweepStopped(Exception):
    """The sweep cannot go on (the disk under ``paths.runs`` is full); rerunning resumes."""


# ------------------------------------------------------------------------- the worker
# config hash -> (problem, solver, build seconds, stage cache or None): per process
_CACHE: Dict[str, tuple] = {}


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def solve_task(cfg: Config, seed: int, run_dir: str, prov: Dict[str, str]) -> Dict:
    """Solve one seed in a worker process and store it; returns a short summary."""
    from pipeline.nlp import build_problem
    from pipeline.solve import build_solver, solve

    marker = _marker(run_dir, cfg.terrain.name, seed)
    marker.parent.mkdir(parents=True, exist_ok=True)
    marker.write_text(f"{os.getpid()} {time.time()}")  # before the build: it may crash too
    key = prov["config_hash"]
    built_here = False
    if key not in _CACHE:
        _CACHE.clear()  # one terrain at a time per worker: drop the previous problem
        t0 = time.perf_counter()
        prob = build_problem(cfg)
        solver = build_solver(prob)
        tol = cfg.sweep.stage_cache_tol
        cache = store.StageCache(run_dir, cfg.terrain.name, tol) if tol > 0 else None
        _CACHE[key] = (prob, solver, time.perf_counter() - t0, cache)
        built_here = True
    prob, solver, build_s, cache = _CACHE[key]
    started = _now()
    res = solve(cfg, seed=seed, prob=prob, solver=solver, cache=cache)
    res.build_s = build_s if built_here else 0.0
    meta = dict(prov, started_at=started, finished_at=_now(), worker_pid=str(os.getpid()),
                worker_build_s=f"{build_s:.6g}")
    if not cfg.sweep.store_trajectories:
        res.trajectory = None
    res = _store(cfg, Path(run_dir), res, meta)
    marker.unlink(missing_ok=True)
    return {"terrain": res.terrain, "seed": seed, "status": res.status,
            "verified": res.verified, "cot": res.cot, "wall_s": res.wall_s,
            "build_s": res.build_s}


def _store(cfg: Config, run_dir: Path, res: SolveResult, meta: Dict[str, str]) -> SolveResult:
    """Store a solve and return what was stored: a solve the store rejects is stored as a
    ``store_error`` value.

    The fallback keeps the solve's scalar columns without its trajectory (not verified: no
    gait to analyse), or else only the seed and the error. A full disk is not caught: it
    stops the sweep (:class:`SweepStopped`), which resumes once there is room.
    """
    try:
        store.write_result(run_dir, res, meta, cfg)
        return res
    except Exception as exc:  # a bad value in one result must not end a 1,400-solve sweep
        if _is_disk_full(exc):
            raise
        message = f"store: {type(exc).__name__}: {exc}"[:500]
    store.trajectory_path(run_dir, res.terrain, res.seed).unlink(missing_ok=True)  # half-stored
    kept = dataclasses.replace(res, status="store_error", verified=False, message=message,
                               trajectory=None)
    try:
        store.write_result(run_dir, kept, meta, cfg)
        return kept
    except Exception as exc:
        if _is_disk_full(exc):
            raise
        return _failure_record(cfg, res.seed, "store_error", message, run_dir, meta)


def _task():
    """``solve_task`` as the importable ``pipeline.run.solve_task``.

    Under ``python -m pipeline.run`` this module is ``__main__``, and cloudpickle ships
    functions of ``__main__`` *by value*, with a fresh copy of their globals: every task
    would then see an empty ``_CACHE`` and rebuild the problem (3 s per solve, measured).
    The importable module's function is pickled by reference, so a worker keeps its cache.
    """
    from pipeline import run as importable

    return importable.solve_task


def _marker(run_dir, terrain: str, seed: int) -> Path:
    return Path(run_dir) / INFLIGHT / f"terrain={terrain}" / f"seed={seed}"


def _in_flight(run_dir: Path, terrain: str) -> List[int]:
    """Seeds whose worker started but never stored them (clears their markers)."""
    finished = store.finished_seeds(run_dir, terrain)
    seeds = []
    for marker in sorted((run_dir / INFLIGHT / f"terrain={terrain}").glob("seed=*")):
        seed = int(marker.name.split("=")[1])
        marker.unlink(missing_ok=True)
        if seed not in finished:
            seeds.append(seed)
    return sorted(seeds)


def _failure_record(cfg: Config, seed: int, status: str, message: str, run_dir: Path,
                    prov: Dict[str, str]) -> SolveResult:
    res = SolveResult(terrain=cfg.terrain.name, formulation=cfg.formulation.name, seed=seed,
                      status=status, success=False, verified=False, message=message)
    store.write_result(run_dir, res, dict(prov, started_at="", finished_at=_now(),
                                          worker_pid="", worker_build_s="nan"), cfg)
    return res


# ------------------------------------------------------------------------- the parent
def _check_writable(run_dir: Path) -> None:
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
        probe = run_dir / f".write-probe-{os.getpid()}"
        probe.write_text("ok")
        probe.unlink()
    except OSError as exc:
        raise ConfigError(f"paths.runs: cannot write to {run_dir} ({exc.strerror or exc}); "
                          "choose a writable folder with paths.runs=...") from exc


def _is_disk_full(exc: BaseException) -> bool:
    return isinstance(exc, OSError) and exc.errno in DISK_FULL


def _to_do(cfg: Config, run_dir: Path, config_hash: str, first_seed: int = 0) -> List[int]:
    """The seeds of this terrain from ``first_seed`` below ``sweep.seeds`` still to solve
    (quarantines corrupt files, applies force)."""
    s = cfg.sweep
    name = cfg.terrain.name
    valid, corrupt = store.scan(run_dir, name)  # this terrain's files only
    if corrupt:
        print(f"[{name}] {len(corrupt)} corrupt file(s) found, recomputing: "
              + ", ".join(str(p.name) for p in corrupt), file=sys.stderr)
        store.quarantine(corrupt)
    done = {seed for (t, seed) in valid if t == name}
    if done and not s.force:
        one_configuration(run_dir, name, config_hash, valid)
    todo = [k for k in range(first_seed, s.seeds) if s.force or k not in done]
    if s.force:  # replaced, not mixed: old files of the seeds to recompute go first
        for k in todo:
            store.record_path(run_dir, name, k).unlink(missing_ok=True)
            store.trajectory_path(run_dir, name, k).unlink(missing_ok=True)
    return todo


def _isolate(cfg: Config, run_dir: Path, prov: Dict[str, str], suspects: Sequence[int],
             summary: TerrainSummary, bar) -> None:
    """Re-run the seeds that were in flight when a worker died, each alone in a fresh worker.

    A seed that fails again is the culprit and is stored as ``crashed`` / ``timeout``; the
    others were merely in flight beside it.
    """
    for seed in suspects:
        try:
            summary.add(backends.isolated(_task(), cfg, seed, str(run_dir), prov))
        except Exception as again:
            if _is_disk_full(again):
                raise
            _in_flight(run_dir, cfg.terrain.name)  # clears the marker
            status = "timeout" if backends.is_timeout(again) else "crashed"
            _failure_record(cfg, seed, status, f"{type(again).__name__}: {again}"[:500],
                            run_dir, prov)
            summary.crashed += 1
            summary.done += 1
        bar.update(1)


def run_terrain(cfg: Config, run_dir: Path, progress: bool = True, client=None,
                variant: str = "", first_seed: int = 0) -> TerrainSummary:
    """Run (or resume) every missing seed of one terrain from ``first_seed`` below
    ``sweep.seeds`` (``client``: a checked dask client)."""
    from tqdm import tqdm

    s = cfg.sweep
    name = cfg.terrain.name
    summary = TerrainSummary(name)
    prov = dict(provenance(cfg), variant=variant)  # "" outside a variant experiment
    todo = _to_do(cfg, run_dir, prov["config_hash"], first_seed)  # skipped: merge_summaries
    if not todo:
        what = f"seeds {first_seed}..{s.seeds - 1}" if first_seed else f"all {s.seeds} seeds"
        print(f"[{name}] {what} already stored in {run_dir}")
        return summary
    t0 = time.perf_counter()
    bar = tqdm(total=len(todo), desc=name, unit="solve", disable=not progress,
               dynamic_ncols=True)
    pending = list(todo)
    while pending:
        try:
            for out in backends.run_tasks(_task(), cfg, pending, str(run_dir), prov,
                                          client=client):
                summary.add(out)
                bar.update(1)
                bar.set_postfix_str(summary.postfix())
            pending = []
        except Exception as exc:  # a worker died or hung: find the seed, go on
            if not backends.is_worker_failure(exc):
                raise
            suspects = _in_flight(run_dir, name)
            if not suspects:
                raise
            print(f"[{name}] worker failure ({type(exc).__name__}); re-running seeds "
                  f"{suspects} one at a time to isolate it", file=sys.stderr)
            _isolate(cfg, run_dir, prov, suspects, summary, bar)
            finished = store.finished_seeds(run_dir, name)
            pending = [k for k in pending if k not in finished]
    bar.close()
    summary.wall_total = time.perf_counter() - t0
    return summary


def _disk_full_message(cfg: Config, run_dir: Path, exc: OSError) -> str:
    """One line for a sweep stopped by a full disk: what, where, what is stored, what next."""
    try:
        n = len(store.scan(run_dir)[0])
        stored = f"{n} solve{'' if n == 1 else 's'} {'is' if n == 1 else 'are'} stored"
    except OSError:
        stored = "the solves written so far are stored"
    return (f"sweep stopped: no space left to store solves under paths.runs={cfg.paths.runs} "
            f"({exc.strerror or exc}); {stored} in {run_dir}, each complete; free space and "
            "rerun the same command to resume")


def run(cfg: Config, progress: bool = True, variant: str = "") -> List[TerrainSummary]:
    """Run a sweep over ``sweep.terrains`` (or the selected terrain).

    Terrain by terrain, or with ``sweep.seed_block`` = b > 0 in blocks of seeds: seeds
    0..b-1 of every terrain, then b..2b-1, ...; a sweep stopped early then holds the same
    seeds on every terrain. Returns one summary per terrain.

    ``variant`` (set by :func:`run_variants`): the sub-run ``<sweep.name>/<variant>/``.

    Raises
    ------
    ConfigError
        Bad input, an unwritable ``paths.runs``, or (``sweep.backend=dask``) a cluster that
        cannot run the tasks: nothing is solved. Also a config with ``sweep.variants``
        (those run with :func:`run_variants`).
    SweepStopped
        The disk under ``paths.runs`` filled up; the solves stored so far are complete.
    """
    _require(not cfg.sweep.variants, "sweep.variants", "an experiment with variants runs "
             "with run_variants(overrides), one sub-run per variant")
    run_dir = Path(cfg.paths.runs) / cfg.sweep.name / variant
    _check_writable(run_dir)
    terrains = terrains_of(cfg)
    check_source(cfg, [t.name for t in terrains])  # guess=perturbed: its gaits exist
    summaries = []
    with backends.dask_client(cfg) as client:
        try:
            blocks = seed_blocks(cfg.sweep.seeds, cfg.sweep.seed_block)
            for lower, upper in zip([0] + blocks[:-1], blocks):
                sweep = dataclasses.replace(cfg.sweep, seeds=upper)
                for terrain in terrains:
                    tcfg = dataclasses.replace(cfg, terrain=terrain, sweep=sweep)
                    summaries.append(run_terrain(tcfg, run_dir, progress, client, variant,
                                                 first_seed=lower))
        except OSError as exc:
            if not _is_disk_full(exc):
                raise
            for terrain in terrains:
                _in_flight(run_dir, terrain.name)  # the markers of the seeds it stopped
            raise SweepStopped(_disk_full_message(cfg, run_dir, exc)) from exc
    summaries = merge_summaries(summaries, cfg.sweep.seeds)
    print_summaries(cfg, run_dir, summaries)
    print_study(run_dir, store.load_records(run_dir), [t.name for t in terrains],
                cfg.sweep.seeds)
    return summaries


# ------------------------------------------------------------------------- variants
def run_variants(overrides: Sequence[str], progress: bool = True,
                 variants: Optional[Sequence[Mapping]] = None) -> Dict[str, List[TerrainSummary]]:
    """Run every variant of an experiment (:mod:`pipeline.variants`), each as its own sweep.

    Every variant is composed and checked first, its folder ``<sweep.name>/<name>/`` too
    (:func:`pipeline.variants.compose_variants`): a bad variant raises :class:`ConfigError`
    naming it and nothing is solved. Returns the terrain summaries per variant, in order.
    """
    base, chosen = compose_variants(overrides, variants)
    root = Path(base.paths.runs) / base.sweep.name
    out = {}
    for i, v in enumerate(chosen, 1):
        print(f"\n[variant {i}/{len(chosen)}] {v.name}: {' '.join(v.overrides) or '-'}")
        out[v.name] = run(v.cfg, progress, variant=v.name)
    print(f"\nexperiment {base.sweep.name!r}: {len(chosen)} variants in {root}:")
    for name, summaries in out.items():
        for s in summaries:
            print(f"  {name:12s} {s.line()}")
    return out


def _main(dcfg) -> None:
    try:
        cfg = to_object(dcfg)
        check_solver(cfg)
        progress = sys.stderr.isatty() or os.environ.get("HTO_PROGRESS") == "1"
        if cfg.sweep.variants:
            from hydra.core.hydra_config import HydraConfig

            run_variants(list(HydraConfig.get().overrides.task), progress)
        else:
            run(cfg, progress)
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        sys.exit(2)
    except SweepStopped as exc:
        print(exc, file=sys.stderr)
        sys.exit(1)


def main() -> None:
    import hydra

    from pipeline.config import CONF_DIR

    hydra.main(config_path=str(CONF_DIR), config_name="config", version_base=None)(_main)()


if __name__ == "__main__":
    main()
