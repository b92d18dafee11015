"""One solve: IPOPT on the NLP of eq. 12 from a random guess, verified independently.

``solve`` never raises for a failed solve: the failure is a value (status, message,
timings) in the returned :class:`SolveResult`. Command line::

    python -m pipeline.solve terrain=flat seed=3 [formulation=paper] [output=json]
"""
from __future__ import annotations

import dataclasses
import json
import math
import time
import traceback
from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional, Protocol, Tuple

import casadi as ca
import numpy as np

from pipeline.active import active_labels
from pipeline.config import Config, ConfigError, OutputFormat
from pipeline.guess import guess_source, random_guess
from pipeline.ipopt import build_solver, check_linear_solver, solver_rows
from pipeline.method import resolve_stage
from pipeline.nlp import Problem, build_problem
from pipeline.schedule import trajectory_node_counts
from pipeline.verify import FAMILIES, verify_trajectory
from pipeline.warmstart import (remesh_primal, transfer_bound_duals, transfer_primal,
                                transfer_row_duals)

EVAL_KEYS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l", "nlp_grad")


@dataclass
class SolveResult:
    """Everything one solve produced. ``record()`` is the flat row stored per solve."""

    terrain: str
    formulation: str
    seed: int
    status: str
    success: bool  # IPOPT's word
    verified: bool  # IPOPT's word and our independent check
    message: str = ""
    iterations: int = 0
    build_s: float = 0.0
    wall_s: float = 0.0
    eval_s: float = 0.0  # IPOPT's time in function/derivative evaluations
    objective: float = math.nan
    cot: float = math.nan  # objective's COT without the regulariser (eq. 11)
    cot_integrated: float = math.nan  # |power| integrated on the interpolants
    reg_share: float = math.nan  # regulariser / objective
    cot_consistent: bool = False
    step_time: float = math.nan
    step_length: float = math.nan
    speed: float = math.nan
    dt: list = field(default_factory=list)
    residuals: Dict[str, float] = field(default_factory=dict)
    failed_checks: list = field(default_factory=list)
    active_bounds: Optional[List[str]] = None  # labels of pipeline.active; None: no solution
    method: str = ""  # method.name: the stages the solve ran (conf/method/)
    # the later stages (method.stages[1:]): "off" (none), "polished", "failed: <IPOPT
    # status>", "rejected: <failed checks>" (the last two keep stage 1's gait)
    polish_status: str = "off"
    stage1_cot: float = math.nan
    stage1_iterations: int = 0
    stage1_wall_s: float = 0.0
    polish_iterations: int = 0
    polish_wall_s: float = 0.0
    # "": the later stages ran in this solve; "seed=<k>": served by the stage cache from
    # seed k's, computed from a first-stage solution within sweep.stage_cache_tol of this one
    polish_source: str = ""
    guess_source: str = ""  # guess=perturbed: <run folder>:<terrain>:seed=<seed> of its gait
    metrics: Dict[str, float] = field(default_factory=dict)
    problem_size: Dict[str, int] = field(default_factory=dict)
    trajectory: Optional[Dict[str, np.ndarray]] = None

    @property
    def eval_share(self) -> float:
        return self.eval_s / self.wall_s if self.wall_s > 0 else math.nan

    def record(self) -> Dict[str, Any]:
        rec = {k: getattr(self, k) for k in (
            "terrain", "formulation", "seed", "status", "success", "verified", "message",
            "iterations", "build_s", "wall_s", "eval_s", "objective", "cot", "cot_integrated",
            "reg_share", "cot_consistent", "step_time", "step_length", "speed", "method",
            "polish_status", "stage1_cot", "stage1_iterations", "stage1_wall_s",
            "polish_iterations", "polish_wall_s", "polish_source", "guess_source")}
        rec["eval_share"] = self.eval_share
        # the stored trajectory's mesh (JSON text): the polish's where it was kept
        rec["trajectory_nodes"] = (None if self.trajectory is None else json.dumps(
            trajectory_node_counts(self.trajectory["domain"])))
        for n in range(len(self.dt)):
            rec[f"dt_{n + 1}"] = float(self.dt[n])
        for k in FAMILIES:
            rec[f"res_{k}"] = float(self.residuals.get(k, math.nan))
        rec["failed_checks"] = ",".join(self.failed_checks)
        # JSON text (a sorted list of labels); null when the solve produced no solution
        rec["active_bounds"] = (None if self.active_bounds is None
                                else json.dumps(self.active_bounds))
        for k, v in self.metrics.items():
            rec[k] = float(v)
        for k, v in self.problem_size.items():
            rec[k] = int(v)
        return rec


def solve(cfg: Config, seed: Optional[int] = None, prob: Optional[Problem] = None,
          solver: Optional[ca.Function] = None, x0: Optional[np.ndarray] = None,
          cache: Optional["StageCache"] = None) -> SolveResult:
    """Solve one replicate: every stage of ``cfg.method`` in order (:func:`_later_stages`).
    Build the first stage's problem and solver unless given (to reuse them); ``cache``: the
    later stages' results of other solves of the same configuration (:class:`StageCache`)."""
    seed = cfg.seed if seed is None else seed
    result = SolveResult(terrain=cfg.terrain.name, formulation=cfg.formulation.name, seed=seed,
                         status="not_started", success=False, verified=False,
                         method=cfg.method.name)
    try:
        t0 = time.perf_counter()
        if prob is None:
            prob = build_problem(cfg, 0)
        if solver is None:  # cfg's options, also on a problem built from another config
            solver = build_solver(prob, resolve_stage(cfg, 0))
        result.build_s = time.perf_counter() - t0
        result.problem_size = dict(prob.info)
        if x0 is None:
            x0 = random_guess(prob, cfg.guess, cfg.base_seed, cfg.terrain.name, seed)
            result.guess_source = guess_source(prob, cfg.guess)[1]
        sol = _run(result, prob, solver, {"x0": x0})
        if result.success and len(cfg.method.stages) > 1:
            _later_stages(result, cfg, prob, sol, cache=cache)
    except Exception as exc:  # a failed solve is a value, never an exception
        result.status = "error"
        result.message = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}"
    return result


def repolish(cfg: Config, gait: Dict[str, np.ndarray], seed: int = 0) -> SolveResult:
    """The later stages of ``cfg.method`` (all but the first) from a stored gait.

    The gait (:func:`pipeline.store.trajectory_arrays`, any node counts of the same
    schedule) is carried onto ``cfg``'s nodes (:func:`pipeline.warmstart.remesh_primal`;
    the stages' ``nodes_factor`` does not apply) and polished there with zero multipliers:
    the same gait at another mesh (a first stage would first pull it back to its
    regularised optimum, i.e. to another basin). The stage-1 numbers of the result
    describe the remeshed start (no iterations). Never raises.
    """
    # success: the start is not an IPOPT solution, so the later stages decide what is kept
    result = SolveResult(terrain=cfg.terrain.name, formulation=cfg.formulation.name, seed=seed,
                         status="Solve_Succeeded", success=True, verified=False,
                         guess_source="remeshed gait", method=cfg.method.name)
    try:
        t0 = time.perf_counter()
        prob = build_problem(cfg, 0, scale_nodes=False)
        result.build_s = time.perf_counter() - t0
        result.problem_size = dict(prob.info)
        x = remesh_primal(prob, gait)
        cot, reg_acc, reg_du = (float(v) for v in prob.objective_terms(x)[:3])
        _fill_solution(result, prob, x, cot + reg_acc + reg_du)  # eq. 11
        sol = {"x": x, "lam_x": np.zeros_like(x), "lam_g": np.zeros(solver_rows(prob).size)}
        _later_stages(result, cfg, prob, sol, scale_nodes=False)
    except Exception as exc:  # a failed solve is a value, never an exception
        result.status, result.success, result.verified = "error", False, False
        result.message = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}"
    return result


def _run(result: SolveResult, prob: Problem, solver: ca.Function,
         start: Dict[str, Any]) -> Dict[str, Any]:
    """One IPOPT run from ``start`` (x0, and lam_x0/lam_g0 for a warm start) into ``result``."""
    t1 = time.perf_counter()
    rows = solver_rows(prob)
    sol = solver(**start, lbx=prob.lbx, ubx=prob.ubx, lbg=prob.lbg[rows], ubg=prob.ubg[rows])
    result.wall_s = time.perf_counter() - t1
    stats = solver.stats()
    result.status = str(stats.get("return_status", "unknown"))
    result.success = bool(stats.get("success", False)) and result.status == "Solve_Succeeded"
    result.iterations = int(stats.get("iter_count", 0))
    result.eval_s = float(sum(stats.get(f"t_wall_{k}", 0.0) for k in EVAL_KEYS))
    lam_g = np.zeros(prob.lbg.size)  # every row of g: IPOPT's rows' multipliers, 0 elsewhere
    lam_g[rows] = np.array(sol["lam_g"]).ravel()
    _fill_solution(result, prob, np.array(sol["x"]).ravel(), float(sol["f"]),
                   (np.array(sol["lam_x"]).ravel(), lam_g))
    return sol


def _stage_problem(cfg: Config, prob: Problem, index: int,
                   scale_nodes: bool = True) -> Tuple[Problem, ca.Function]:
    """Stage ``index``'s (problem, solver), built once per first-stage problem and kept
    with it (a worker reuses them for every seed of the same configuration)."""
    key = ("stage", index, scale_nodes)
    if key not in prob.derived:
        sprob = build_problem(cfg, index, scale_nodes=scale_nodes)
        prob.derived[key] = (sprob, build_solver(sprob))
    return prob.derived[key]


def _warm_start(src: Problem, dst: Problem, sol: Dict[str, Any],
                gait: Dict[str, np.ndarray]) -> Dict[str, Any]:
    """IPOPT's start on ``dst`` from ``src``'s primal-dual solution ``sol`` (trajectory
    ``gait``), by block and row-family name (:mod:`pipeline.warmstart`): on another mesh
    the gait on its interpolants with zero multipliers, since no multiplier of one mesh
    belongs to a row of the other."""
    if dst.schedule.node_counts != src.schedule.node_counts:
        return {"x0": remesh_primal(dst, gait), "lam_x0": np.zeros(dst.lbx.size),
                "lam_g0": np.zeros(solver_rows(dst).size)}
    return {"x0": transfer_primal(src, dst, np.array(sol["x"]).ravel()),
            "lam_x0": transfer_bound_duals(src, dst, np.array(sol["lam_x"]).ravel()),
            "lam_g0": transfer_row_duals(src, dst, np.array(sol["lam_g"]).ravel(),
                                         solver_rows(src), solver_rows(dst))}


KEPT = ("status", "success", "verified", "message", "objective", "cot", "cot_integrated",
        "reg_share", "cot_consistent", "step_time", "step_length", "speed", "dt", "residuals",
        "failed_checks", "active_bounds", "metrics", "trajectory")


class StageCache(Protocol):
    """Later-stage results shared between the solves of one configuration and terrain
    (:class:`pipeline.store.StageCache` keeps them in the run folder)."""

    def get(self, index: int, x: np.ndarray) -> Optional[Tuple[int, "SolveResult", Dict]]:
        """(seed, result, IPOPT solution) of stage ``index`` from a start near ``x``."""

    def put(self, index: int, x: np.ndarray, seed: int, result: "SolveResult",
            solution: Dict) -> None:
        """Keep stage ``index``'s result from the start ``x`` (the previous stage's x)."""


def _later_stages(result: SolveResult, cfg: Config, prob: Problem, sol: Dict[str, Any],
                  scale_nodes: bool = True, cache: Optional[StageCache] = None) -> None:
    """Stages 1, 2, ... of ``cfg.method``, each from the last kept stage's primal-dual
    solution (:func:`_warm_start`); a stage is kept only if it succeeds and verifies (or
    nothing kept did), and the first stage not kept ends the sequence. ``result`` holds
    the last kept stage, its ``stage1_*`` the first stage, its ``polish_*`` the later ones.
    A stage ``cache`` holds is not run again: its iterations and seconds are then 0."""
    first = {"stage1_cot": result.cot, "stage1_iterations": result.iterations,
             "stage1_wall_s": result.wall_s, "polish_iterations": 0, "polish_wall_s": 0.0}
    later = range(1, len(cfg.method.stages))
    src, status = prob, "polished"
    for n, index in enumerate(later):
        sprob, ssolver = _stage_problem(cfg, prob, index, scale_nodes)
        start = np.array(sol["x"]).ravel()  # the cache's key: where this stage starts
        step, ssol = _cached_stage(result, cache, index, start)
        if step is None:
            step = dataclasses.replace(result, trajectory=None)
            ssol = _run(step, sprob, ssolver, _warm_start(src, sprob, sol, result.trajectory))
            if cache is not None and step.success:
                cache.put(index, start, result.seed, step, ssol)
            first["polish_iterations"] += step.iterations
            first["polish_wall_s"] += step.wall_s
            result.eval_s += step.eval_s
        why = (f"failed: {step.status}" if not step.success else
               "rejected: " + ",".join(step.failed_checks)
               if not step.verified and result.verified else "")
        if why:  # later stages say which stage ended the sequence
            status = why if n == 0 else f"polished {n}/{len(later)}; {sprob.stage.name} {why}"
            break
        for name in KEPT:
            setattr(result, name, getattr(step, name))
        src, sol = sprob, ssol
    result.iterations += first["polish_iterations"]  # the solve's total cost
    result.wall_s += first["polish_wall_s"]
    result.polish_status = status
    for name, value in first.items():
        setattr(result, name, value)


def _cached_stage(result: SolveResult, cache: Optional[StageCache], index: int,
                  start: np.ndarray) -> Tuple[Optional[SolveResult], Optional[Dict]]:
    """(stage result, IPOPT solution) of stage ``index`` from ``start`` in ``cache``, or
    (None, None); a served result names its seed in ``result.polish_source``."""
    hit = cache.get(index, start) if cache is not None else None
    if hit is None:
        return None, None
    seed, step, ssol = hit
    result.polish_source = result.polish_source or f"seed={seed}"
    return step, ssol


def _fill_solution(result: SolveResult, prob: Problem, xv: np.ndarray, objective: float,
                   duals: Optional[Tuple[np.ndarray, np.ndarray]] = None) -> None:
    """``result``'s solution fields at ``xv``, verified with ``prob``'s stage configuration;
    ``duals``: IPOPT's (lam_x, lam_g of every row of g); None: no active-bound report."""
    cfg = prob.cfg
    traj = prob.unpack(xv)
    cot, reg_acc, reg_du, travel, step_time = (float(v) for v in prob.objective_terms(xv))
    result.objective = objective
    result.cot = cot
    result.reg_share = (reg_acc + reg_du) / objective if objective != 0 else math.nan
    result.step_time = step_time
    result.step_length = travel
    result.speed = travel / step_time if step_time > 0 else math.nan
    result.dt = [float(v) for v in traj["dt"].ravel()]
    result.active_bounds = (None if duals is None else
                            active_labels(prob, xv, *duals, cfg.verify.active_tol))
    check = verify_trajectory(cfg, traj, prob.geom)
    result.residuals = check.residuals
    result.failed_checks = check.failed_families
    result.metrics = dict(check.metrics)
    result.cot_integrated = float(check.metrics["cot_integrated"])
    rel = abs(result.cot_integrated - cot) / max(abs(result.cot_integrated), 1e-12)
    result.cot_consistent = bool(rel <= cfg.verify.cot_agreement)
    result.verified = bool(result.success and check.verified)
    for name in ("qpow_pos", "qpow_neg"):  # Gauss-point power slacks: not stored, since
        traj.pop(name, None)  # they follow from u and qdot on the interpolants (eq. 9)
    traj["t"] = prob.schedule.node_times(result.dt)  # s, for the stored trajectory
    traj["domain"] = prob.node_domain.copy()
    traj["node"] = prob.node_local.copy()
    result.trajectory = traj
    if not result.success:
        result.message = f"IPOPT: {result.status}"
    elif not check.verified:
        result.message = "verification failed: " + ", ".join(check.failed_families)


def summary_lines(res: SolveResult) -> str:
    """``key: value`` lines that scripts can read (see the README)."""
    def fmt(v):
        if isinstance(v, bool):
            return str(v).lower()
        if isinstance(v, float):
            return f"{v:.6g}"
        return str(v)

    rows = [("status", res.status), ("verified", res.verified), ("success", res.success),
            ("iterations", res.iterations), ("build_s", res.build_s), ("wall_s", res.wall_s),
            ("eval_share", res.eval_share), ("cot", res.cot),
            ("cot_integrated", res.cot_integrated), ("cot_consistent", res.cot_consistent),
            ("reg_share", res.reg_share), ("step_time", res.step_time),
            ("step_length", res.step_length), ("speed", res.speed),
            ("dt", "[" + ", ".join(f"{v:.5g}" for v in res.dt) + "]")]
    rows += [(f"res_{k}", v) for k, v in res.residuals.items()]
    if res.failed_checks:
        rows.append(("failed_checks", ",".join(res.failed_checks)))
    if res.message:
        rows.append(("message", res.message.splitlines()[0]))
    return "\n".join(f"{k}: {fmt(v)}" for k, v in rows)


def _json_default(o):
    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def _main(dcfg) -> None:
    import sys

    from pipeline.compose import to_object

    try:
        cfg = to_object(dcfg)
        if cfg.solver.linear_solver != "mumps":
            check_linear_solver(cfg.solver)
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        sys.exit(2)
    res = solve(cfg)
    if cfg.output is OutputFormat.json:
        rec = res.record()
        rec["dt"] = res.dt
        print(json.dumps(rec, default=_json_default))
    else:
        print(summary_lines(res))


def main() -> None:
    import hydra

    from pipeline.config import CONF_DIR

    hydra.main(config_path=str(CONF_DIR), config_name="config", version_base=None)(_main)()


if __name__ == "__main__":
    main()
