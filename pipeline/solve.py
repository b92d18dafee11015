"""One solve: IPOPT on the NLP of eq. 12 from a random guess, verified independently.

``solve`` never raises for a failed solve: the failure is a value (status, message,
timings) in the returned :class:`SolveResult`. Command line::

    python -m pipeline.solve terrain=flat seed=3 [formulation=paper] [output=json]
"""
from __future__ import annotations

import json
import math
import time
import traceback
from dataclasses import dataclass, field
from typing import Any, Dict, Optional

import casadi as ca
import numpy as np

from pipeline.config import Config, ConfigError, OutputFormat, SolverConfig
from pipeline.guess import random_guess
from pipeline.nlp import Problem, build_problem
from pipeline.verify import FAMILIES, verify_trajectory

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
            "reg_share", "cot_consistent", "step_time", "step_length", "speed")}
        rec["eval_share"] = self.eval_share
        for n in range(len(self.dt)):
            rec[f"dt_{n + 1}"] = float(self.dt[n])
        for k in FAMILIES:
            rec[f"res_{k}"] = float(self.residuals.get(k, math.nan))
        rec["failed_checks"] = ",".join(self.failed_checks)
        for k, v in self.metrics.items():
            rec[k] = float(v)
        for k, v in self.problem_size.items():
            rec[k] = int(v)
        return rec


def ipopt_options(s: SolverConfig) -> Dict[str, Any]:
    opts = {"ipopt.tol": s.tol, "ipopt.constr_viol_tol": s.constr_viol_tol,
            "ipopt.max_iter": s.max_iter, "ipopt.max_wall_time": s.max_wall_time,
            "ipopt.print_level": s.print_level, "ipopt.linear_solver": s.linear_solver,
            "ipopt.mu_strategy": s.mu_strategy, "ipopt.mu_init": s.mu_init,
            "ipopt.hessian_approximation": "exact",
            "ipopt.expect_infeasible_problem": "yes" if s.expect_infeasible_problem else "no",
            "ipopt.sb": "yes", "print_time": False}
    if s.hsllib:
        opts["ipopt.hsllib"] = s.hsllib
    for k, v in dict(s.extra).items():
        opts[k if k.startswith("ipopt.") else f"ipopt.{k}"] = v
    return opts


def keep_freed_memory() -> bool:
    """Make glibc's malloc keep freed memory in the heap for reuse (process-wide).

    MUMPS allocates and frees its factorization workspace at every IPOPT iteration. Blocks
    above glibc's mmap threshold are mapped afresh each time and their pages fault in again,
    which showed up as 10-40 % of a solve's wall time in system CPU. ``M_MMAP_MAX = 0`` serves
    every block from the heap and a 2 GiB ``M_TRIM_THRESHOLD`` stops the heap being returned
    to the system, so the workspace pages stay mapped. The peak memory of a worker is
    unchanged; it is simply not released between iterations.

    Returns
    -------
    bool
        True if both settings were accepted (False on non-glibc systems: nothing changes).
    """
    import ctypes
    import ctypes.util

    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    m_trim_threshold, m_mmap_max = -1, -4  # <malloc.h>
    return bool(mallopt(m_mmap_max, 0) == 1 and mallopt(m_trim_threshold, 2**31 - 1) == 1)


def check_linear_solver(s: SolverConfig) -> None:
    """Fail with a clear message if IPOPT cannot load the selected linear solver.

    CasADi does not raise when, e.g., MA57 is missing: IPOPT just returns an error status,
    so we solve a 2-variable problem and check ``stats()``.
    """
    x = ca.SX.sym("x", 2)
    opts = ipopt_options(s)
    opts["ipopt.print_level"] = 0
    nlp = ca.nlpsol("linear_solver_check", "ipopt", {"x": x, "f": ca.sumsqr(x - 1),
                                                     "g": x[0] + x[1]}, opts)
    nlp(x0=[0, 0], lbg=1, ubg=1)
    status = nlp.stats()["return_status"]
    if status != "Solve_Succeeded":
        raise ConfigError(
            f"solver.linear_solver: IPOPT could not use {s.linear_solver!r} "
            f"(solver.hsllib={s.hsllib!r}; IPOPT status {status}). MUMPS ships with CasADi "
            "(solver=ipopt_mumps); HSL solvers need a licensed library file, see the README.")


def solver_rows(prob: Problem, s: SolverConfig) -> np.ndarray:
    """Indices of the rows of ``prob.g`` handed to IPOPT (all, or those with a finite bound)."""
    if not s.drop_free_rows:
        return np.arange(prob.lbg.size)
    return np.flatnonzero(np.isfinite(prob.lbg) | np.isfinite(prob.ubg))


def build_solver(prob: Problem, s: SolverConfig, cache_root: Optional[str] = None) -> ca.Function:
    """The IPOPT solver of ``prob``; with ``s.jit`` its derivative functions are compiled C.

    ``cache_root`` anchors a relative ``s.jit_cache`` (the runner passes ``paths.runs``).
    """
    if s.keep_freed_memory:
        keep_freed_memory()
    rows = solver_rows(prob, s)
    g = prob.g if rows.size == prob.lbg.size else prob.g[rows.tolist()]
    nlp = {"x": prob.x, "f": prob.f, "g": g}
    opts = ipopt_options(s)
    if not s.jit:
        return ca.nlpsol("hto", "ipopt", nlp, opts)
    library = compiled_nlp(nlp, s, cache_root)
    return ca.nlpsol("hto", "ipopt", library, opts)


def compiled_nlp(nlp: Dict[str, Any], s: SolverConfig, cache_root: Optional[str] = None) -> str:
    """Generate C for the NLP's functions (f, g, their derivatives, the Lagrangian Hessian),
    compile it once and return the shared library's path.

    The library is cached as ``<jit_cache>/nlp-<sha256 of the C code and flags>.so``, so a
    worker that builds the same problem again (same model, schedule, terrain, formulation)
    loads it instead of compiling; a different problem generates different code and so a
    different file. Written to a temporary name and renamed, so that two workers compiling
    at once never load a half-written library.
    """
    import hashlib
    import os
    import subprocess
    import tempfile
    from pathlib import Path

    cache = Path(os.path.expanduser(s.jit_cache))
    if not cache.is_absolute() and cache_root is not None:
        cache = Path(cache_root) / cache
    cache.mkdir(parents=True, exist_ok=True)
    plain = ca.nlpsol("hto_codegen", "ipopt", nlp, {"print_time": False})
    with tempfile.TemporaryDirectory(dir=cache) as tmp:
        cwd = os.getcwd()
        try:  # generate_dependencies writes into the working directory
            os.chdir(tmp)
            plain.generate_dependencies("nlp.c")
        finally:
            os.chdir(cwd)
        source = Path(tmp) / "nlp.c"
        digest = hashlib.sha256(source.read_bytes() + " ".join(s.jit_flags).encode())
        library = cache / f"nlp-{digest.hexdigest()[:20]}.so"
        if not library.exists():
            partial = Path(tmp) / "nlp.so"
            cmd = ["gcc", "-shared", "-fPIC", *s.jit_flags, str(source), "-o", str(partial), "-lm"]
            proc = subprocess.run(cmd, capture_output=True, text=True)
            if proc.returncode != 0:
                raise RuntimeError(f"solver.jit: gcc failed ({' '.join(cmd)}):\n{proc.stderr[-2000:]}")
            os.replace(partial, library)
    return str(library)


def solve(cfg: Config, seed: Optional[int] = None, prob: Optional[Problem] = None,
          solver: Optional[ca.Function] = None, x0: Optional[np.ndarray] = None) -> SolveResult:
    """Solve one replicate. Build the problem and solver unless given (to reuse them)."""
    seed = cfg.seed if seed is None else seed
    result = SolveResult(terrain=cfg.terrain.name, formulation=cfg.formulation.name, seed=seed,
                         status="not_started", success=False, verified=False)
    try:
        t0 = time.perf_counter()
        if prob is None:
            prob = build_problem(cfg)
        if solver is None:
            solver = build_solver(prob, cfg.solver, cfg.paths.runs)
        result.build_s = time.perf_counter() - t0
        result.problem_size = dict(prob.info)
        if x0 is None:
            x0 = random_guess(prob, cfg.guess, cfg.base_seed, cfg.terrain.name, seed)
        t1 = time.perf_counter()
        rows = solver_rows(prob, cfg.solver)
        sol = solver(x0=x0, lbx=prob.lbx, ubx=prob.ubx, lbg=prob.lbg[rows], ubg=prob.ubg[rows])
        result.wall_s = time.perf_counter() - t1
        stats = solver.stats()
        result.status = str(stats.get("return_status", "unknown"))
        result.success = bool(stats.get("success", False)) and result.status == "Solve_Succeeded"
        result.iterations = int(stats.get("iter_count", 0))
        result.eval_s = float(sum(stats.get(f"t_wall_{k}", 0.0) for k in EVAL_KEYS))
        _fill_solution(result, cfg, prob, np.array(sol["x"]).ravel(), float(sol["f"]))
    except Exception as exc:  # a failed solve is a value, never an exception
        result.status = "error"
        result.message = f"{type(exc).__name__}: {exc}\n{traceback.format_exc(limit=3)}"
    return result


def _fill_solution(result: SolveResult, cfg: Config, prob: Problem, xv: np.ndarray,
                   objective: float) -> None:
    traj = prob.unpack(xv)
    cot, reg_acc, reg_du, travel, step_time = (float(v) for v in prob.objective_terms(xv))
    result.objective = objective
    result.cot = cot
    result.reg_share = (reg_acc + reg_du) / objective if objective != 0 else math.nan
    result.step_time = step_time
    result.step_length = travel
    result.speed = travel / step_time if step_time > 0 else math.nan
    result.dt = [float(v) for v in traj["dt"].ravel()]
    check = verify_trajectory(cfg, traj, prob.geom)
    result.residuals = check.residuals
    result.failed_checks = check.failed_families
    result.metrics = dict(check.metrics)
    result.cot_integrated = float(check.metrics["cot_integrated"])
    rel = abs(result.cot_integrated - cot) / max(abs(result.cot_integrated), 1e-12)
    result.cot_consistent = bool(rel <= cfg.verify.cot_agreement)
    result.verified = bool(result.success and check.verified)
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
