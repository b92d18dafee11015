"""One vocabulary: every variable block of the NLP, in the order of the NLP's vector x.

Each :class:`VariableBlock` says what the block is (name = the stored column prefix, paper
symbol, unit), its shape (rows: nq, nu, n_contacts or 1; columns: one per node, one per
domain, or a single one), its typical magnitude (the variable scaling) and the
``conf/guess/`` key of its random-guess range. The NLP's variable block
(:mod:`pipeline.nlp.variables`), :meth:`pipeline.nlp.Problem.unpack` and the random guess
(:mod:`pipeline.guess`) iterate over :data:`VARIABLES`; their order is the layout of x.

A leaf module: it imports nothing from the project.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Mapping, Optional, Tuple

# columns of a block
PER_NODE = "node"  # one column per node of the step
PER_DOMAIN = "domain"  # one column per domain (the boundary into it, or its interval length)
PER_INTERVAL = "interval"  # one column per Hermite-Simpson interval
SCALAR = "scalar"  # one value for the whole step

# rows of a block (keys of the ``dims`` mapping given to :meth:`VariableBlock.shape`)
NQ, NU, NC, ONE = "nq", "nu", "n_contacts", "1"
NUG = "nu_quadrature"  # nu x formulation.cot_quadrature_points (0: no such rows)


@dataclass(frozen=True)
class VariableBlock:
    """One named block of decision variables.

    ``scale`` is the typical magnitude: with ``formulation.scale_variables`` the NLP sees
    x / scale (in units of m g when ``weight_units``), so that every block is O(1) for
    IPOPT. ``guess`` is the key of the uniform range in ``conf/guess/`` (also in m g when
    ``weight_units``; ``symmetric_guess`` draws from [-hi, hi] of it); None: from the bounds.
    """

    name: str
    columns: str  # PER_NODE, PER_DOMAIN or SCALAR
    rows: str  # NQ, NU, NC or ONE
    unit: str
    symbol: str  # the paper's symbol
    scale: float = 1.0
    weight_units: bool = False
    guess: Optional[str] = None
    symmetric_guess: bool = False

    @property
    def per_node(self) -> bool:
        return self.columns == PER_NODE

    def shape(self, dims: Mapping[str, int]) -> Tuple[int, int]:
        """(rows, columns) from ``dims`` (nq, nu, n_contacts, n_nodes, n_domains)."""
        rows = 1 if self.rows == ONE else int(dims[self.rows])
        cols = {PER_NODE: "n_nodes", PER_DOMAIN: "n_domains",
                PER_INTERVAL: "n_intervals"}.get(self.columns)
        return rows, 1 if cols is None else int(dims[cols])

    def typical(self, weight: float) -> float:
        """Typical magnitude in physical units (``weight`` = m g, N)."""
        return self.scale * weight if self.weight_units else self.scale


V = VariableBlock
VARIABLES: Tuple[VariableBlock, ...] = (
    # q: base x, z from guess.base_x/base_z (z above the terrain), angles from their bounds
    V("q", PER_NODE, NQ, "m, rad", "q"),
    V("dq", PER_NODE, NQ, "m/s, rad/s", "qdot", guess="dq"),
    V("ddq", PER_NODE, NQ, "m/s^2, rad/s^2", "qddot", 10.0, guess="ddq"),
    V("u", PER_NODE, NU, "N m", "u", 20.0, guess="u"),
    V("lam_n", PER_NODE, NC, "N", "lambda_n", 0.5, True, guess="lam_n"),
    V("lam_tm", PER_NODE, NC, "N", "lambda_t^-", 0.1, True, guess="lam_t"),
    V("lam_tp", PER_NODE, NC, "N", "lambda_t^+", 0.1, True, guess="lam_t"),
    V("gam_t", PER_NODE, NC, "m/s", "gamma_t", guess="gam"),
    V("gam_n", PER_NODE, NC, "m/s", "gamma_n", guess="gam"),
    V("pow_pos", PER_NODE, NU, "W", "p^+", 20.0, guess="pow"),
    V("pow_neg", PER_NODE, NU, "W", "p^-", 20.0, guess="pow"),
    V("imp_t", PER_DOMAIN, NC, "N s", "delta F_t", guess="imp", symmetric_guess=True),
    V("imp_n", PER_DOMAIN, NC, "N s", "delta F_n", guess="imp"),
    V("dt", PER_DOMAIN, ONE, "s", "Delta t_n", 0.02, guess="dt"),
    V("step", SCALAR, ONE, "m", "d", 0.3, guess="step"),
    # power slacks at the Gauss points of every interval's interpolants (the COT quadrature
    # that node values cannot cheat); empty unless formulation.cot_quadrature_points > 0
    V("qpow_pos", PER_INTERVAL, NUG, "W", "p^+(tau_g)", 20.0, guess="pow"),
    V("qpow_neg", PER_INTERVAL, NUG, "W", "p^-(tau_g)", 20.0, guess="pow"),
)
del V

BY_NAME: Dict[str, VariableBlock] = {v.name: v for v in VARIABLES}
NODE_BLOCKS: Tuple[str, ...] = tuple(v.name for v in VARIABLES if v.per_node)
