"""IPOPT through CasADi: options, the rows handed to it, solver construction.

Everything here is about *running* IPOPT on a built :class:`pipeline.nlp.Problem`; what a
solve returns and how it is verified is :mod:`pipeline.solve`.
"""
from __future__ import annotations

from typing import Any, Dict, Optional

import casadi as ca
import numpy as np

from pipeline.config import ConfigError, SolverConfig
from pipeline.method import Stage
from pipeline.nlp import Problem


def ipopt_options(s: SolverConfig) -> Dict[str, Any]:
    opts = {"ipopt.tol": s.tol, "ipopt.constr_viol_tol": s.constr_viol_tol,
            "ipopt.max_iter": s.max_iter, "ipopt.max_wall_time": s.max_wall_time,
            "ipopt.print_level": s.print_level, "ipopt.linear_solver": s.linear_solver,
            "ipopt.mu_strategy": s.mu_strategy, "ipopt.mu_init": s.mu_init,
            "ipopt.hessian_approximation": "exact",
            "ipopt.expect_infeasible_problem": "yes" if s.expect_infeasible_problem else "no",
            "ipopt.sb": "yes", "print_time": False}
    if s.compl_inf_tol is not None:
        opts["ipopt.compl_inf_tol"] = s.compl_inf_tol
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


def solver_rows(prob: Problem) -> np.ndarray:
    """Indices of the rows of ``prob.g`` handed to IPOPT: those with a finite bound (every
    formulation has the same rows; the ones free at both ends are not IPOPT's business)."""
    return np.flatnonzero(np.isfinite(prob.lbg) | np.isfinite(prob.ubg))


def warm_start_options() -> Dict[str, Any]:
    """IPOPT options of a stage that starts from a previous stage's primal-dual solution.

    The warm-start pushes are tiny so that IPOPT does not move the previous solution off
    its active bounds before the first iteration (the stage's ``mu_init`` starts the
    barrier near where the previous stage ended).
    """
    push = 1e-9
    return {"ipopt.warm_start_init_point": "yes",
            "ipopt.warm_start_bound_push": push, "ipopt.warm_start_bound_frac": push,
            "ipopt.warm_start_slack_bound_push": push, "ipopt.warm_start_slack_bound_frac": push,
            "ipopt.warm_start_mult_bound_push": push}


def stage_options(stage: Stage) -> Dict[str, Any]:
    """IPOPT's options of a stage: its solver keys, and the warm start where the stage
    starts from a previous one."""
    opts = ipopt_options(stage.cfg.solver)
    if stage.warm:
        opts.update(warm_start_options())
    return opts


def build_solver(prob: Problem, stage: Optional[Stage] = None) -> ca.Function:
    """The IPOPT solver of ``prob`` with the options of ``stage`` (default: ``prob``'s own
    stage; :func:`stage_options`); glibc keeps freed memory for MUMPS
    (:func:`keep_freed_memory`)."""
    keep_freed_memory()
    rows = solver_rows(prob)
    g = prob.g if rows.size == prob.lbg.size else prob.g[rows.tolist()]
    return ca.nlpsol("hto", "ipopt", {"x": prob.x, "f": prob.f, "g": g},
                     stage_options(prob.stage if stage is None else stage))
