"""IPOPT through CasADi: options, the rows handed to it, solver construction and JIT.

Everything here is about *running* IPOPT on a built :class:`pipeline.nlp.Problem`; what a
solve returns and how it is verified is :mod:`pipeline.solve`.
"""
from __future__ import annotations

from typing import Any, Dict, Optional

import casadi as ca
import numpy as np

from pipeline.config import ConfigError, SolverConfig
from pipeline.nlp import Problem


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


def polish_options(s: SolverConfig) -> Dict[str, Any]:
    """IPOPT options of the polish stage: start at stage 1's primal-dual point, barrier low.

    The warm-start pushes are tiny so that IPOPT does not move stage 1's solution off its
    active bounds before the first iteration; ``polish_mu_init`` starts the barrier where
    stage 1 ended, not at its 1e-3; ``polish_compl_inf_tol`` (when set) tightens the
    complementarity of the |power| slacks (p+ p- = 0).
    """
    push = 1e-9
    opts = {"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": s.polish_mu_init,
            "ipopt.warm_start_bound_push": push, "ipopt.warm_start_bound_frac": push,
            "ipopt.warm_start_slack_bound_push": push, "ipopt.warm_start_slack_bound_frac": push,
            "ipopt.warm_start_mult_bound_push": push, "ipopt.max_iter": s.polish_max_iter,
            "ipopt.expect_infeasible_problem": "no"}
    if s.polish_compl_inf_tol is not None:
        opts["ipopt.compl_inf_tol"] = s.polish_compl_inf_tol
    return opts


def build_solver(prob: Problem, s: SolverConfig, cache_root: Optional[str] = None,
                 overrides: Optional[Dict[str, Any]] = None) -> ca.Function:
    """The IPOPT solver of ``prob``; with ``s.jit`` its derivative functions are compiled C.

    ``cache_root`` anchors a relative ``s.jit_cache`` (the runner passes ``paths.runs``);
    ``overrides`` replace IPOPT options (the polish stage's warm start).
    """
    if s.keep_freed_memory:
        keep_freed_memory()
    rows = solver_rows(prob, s)
    g = prob.g if rows.size == prob.lbg.size else prob.g[rows.tolist()]
    nlp = {"x": prob.x, "f": prob.f, "g": g}
    opts = ipopt_options(s)
    opts.update(overrides or {})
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
