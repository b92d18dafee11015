"""The containers of the NLP: named variable blocks, named row families, the built Problem.

A :class:`Builder` collects variable blocks (with bounds and scaling) and rows (with
bounds) by name, in registration order; that order is the NLP's layout. Per-node and
per-interval functions enter the graph through :meth:`Builder.rows_over`.

Every entry of x and every row of g carries a :class:`Label` (``Problem.var_labels``,
``Problem.row_labels``): its block or row family, the item (contact, coordinate or
joint, domain) and part within it, and the node, interval or domain. Each registration
says what the rows (or a block's rows) of *one* item are (:data:`RowNames`); the builder
repeats that over the items it registers, so no layout is typed twice.
"""
from __future__ import annotations

import functools
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Callable, Dict, List, NamedTuple, Optional, Sequence, Tuple, Union

import casadi as ca
import numpy as np

from pipeline.config import Config
from pipeline.model import Model
from pipeline.names import BY_NAME
from pipeline.robot import RobotGeometry
from pipeline.schedule import ContactSchedule


class Label(NamedTuple):
    """What one entry of x or one row of g is.

    ``family``: the variable block (:mod:`pipeline.names`) or row family; ``item``: the
    contact (schedule label, ``A_heel``), coordinate or joint (robot coordinate name,
    ``knee_A``), domain name, or "" for a single row; ``part``: the component within the
    item ("t"/"n" tangential/normal, "q"/"dq" of a state, "g<k>" a Gauss point, "" none);
    ``index``: the column: node, interval, domain (a boundary: the domain it enters), the
    first node of a node pair (``torque_rate``), 0 for a scalar.
    """

    family: str
    item: str
    part: str
    index: int


RowNames = Sequence[Tuple[str, str]]  # (item, part) of each row of one item of a family
SCALAR_ROW: RowNames = (("", ""),)
# one registration: (family, the names of one item's rows, the items' indices), item after item
LabelChunk = Tuple[str, RowNames, Tuple[int, ...]]


def expand_labels(chunks: Sequence[LabelChunk]) -> List[Label]:
    """One :class:`Label` per entry of the registrations ``chunks``, in their order."""
    return [Label(name, item, part, k) for name, rows, indices in chunks for k in indices
            for item, part in rows]


def row_names(items: Sequence[str], part: str = "") -> List[Tuple[str, str]]:
    """(item, part) of rows that are one per item (contact, coordinate, joint)."""
    return [(item, part) for item in items]


@dataclass
class Block:
    """One variable block: ``shape`` (rows, columns), its offset in x, physical bounds."""

    name: str
    shape: Tuple[int, int]
    offset: int
    lb: np.ndarray
    ub: np.ndarray

    @property
    def size(self) -> int:
        return self.shape[0] * self.shape[1]


@dataclass
class Problem:
    """A built NLP: CasADi expressions, bounds, and the map back to named blocks.

    ``x``, ``lbx``, ``ubx`` are in NLP (scaled) units; ``pack``/``unpack`` convert.
    """

    cfg: Config
    geom: RobotGeometry
    model: Model
    schedule: ContactSchedule
    x: ca.SX
    f: ca.SX
    g: ca.SX
    lbx: np.ndarray
    ubx: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    blocks: Dict[str, Block]
    row_slices: Dict[str, List[slice]]
    # the labels as registered (expanded on first use: a build does not pay for them)
    var_chunks: List[LabelChunk] = field(repr=False)
    row_chunks: List[LabelChunk] = field(repr=False)
    objective_terms: ca.Function  # x -> (cot, reg_acc, reg_du, travel, step_time)
    node_domain: np.ndarray  # domain index of each global node
    node_local: np.ndarray  # node index within its domain
    domain_start: List[int]  # global index of each domain's first node
    scale: np.ndarray  # physical variable = scale * NLP variable
    build_s: float = 0.0
    info: Dict[str, float] = field(default_factory=dict)
    stage: object = None  # the pipeline.method.Stage this NLP belongs to
    # objects built from this problem once and reused with it (the later stages' solvers)
    derived: Dict[object, object] = field(default_factory=dict, repr=False, compare=False)

    @property
    def n_nodes(self) -> int:
        return int(self.node_domain.size)

    @functools.cached_property
    def var_labels(self) -> List[Label]:
        """What each entry of x is (:class:`Label`: block, row's item and part, column)."""
        return expand_labels(self.var_chunks)

    @functools.cached_property
    def row_labels(self) -> List[Label]:
        """What each row of g is (:class:`Label`: family, item, part, node/interval/domain)."""
        return expand_labels(self.row_chunks)

    def unpack(self, xv) -> Dict[str, np.ndarray]:
        """Split an NLP primal vector into named physical arrays (node blocks: [nodes x rows])."""
        xv = np.asarray(xv, dtype=float).ravel() * self.scale
        out = {}
        for name, b in self.blocks.items():
            arr = xv[b.offset:b.offset + b.size].reshape(b.shape, order="F")
            out[name] = arr.T.copy() if BY_NAME[name].per_node else arr.copy()
        return out

    def pack(self, arrays: Dict[str, np.ndarray]) -> np.ndarray:
        """The inverse of :meth:`unpack`: named physical arrays -> NLP primal vector."""
        xv = np.zeros(self.x.shape[0])
        for name, b in self.blocks.items():
            if b.size == 0 and name not in arrays:
                continue  # an empty block (e.g. no Gauss-point slacks) may be left out
            arr = np.asarray(arrays[name], dtype=float)
            arr = arr.T if BY_NAME[name].per_node else arr
            xv[b.offset:b.offset + b.size] = arr.reshape(-1, order="F")
        return xv / self.scale

    def row_values(self, gv) -> Dict[str, np.ndarray]:
        """Split a constraint vector into its named row families."""
        gv = np.asarray(gv, dtype=float).ravel()
        return {k: np.concatenate([gv[s] for s in v]) for k, v in self.row_slices.items()}


Bound = Union[float, np.ndarray]  # a float, or an array [rows x items] (rows_over)


class Builder:
    """Collects the NLP's variables, then its rows, by name (see module docstring).

    The NLP is one SX graph: every per-node and per-interval function is called item by
    item and inlined, so CasADi differentiates and evaluates the whole NLP as one graph.
    """

    def __init__(self):
        self.blocks: Dict[str, Block] = {}
        self.size = 0
        self._scale: List[float] = []
        self.x = None
        self.scale: Optional[np.ndarray] = None
        self._views: Dict[str, object] = {}
        self.var_chunks: List[LabelChunk] = []
        self.row_chunks: List[LabelChunk] = []
        self.rows: List[object] = []
        self.lbg: List[np.ndarray] = []
        self.ubg: List[np.ndarray] = []
        self.row_slices: Dict[str, List[slice]] = {}
        self.n_rows = 0
        self.values: Dict[str, object] = {}  # named expressions shared between blocks
        self._node_rows: Optional[List[tuple]] = None
        self.objective = None  # set by the cost block
        self.objective_terms: Optional[ca.Function] = None

    # ------------------------------------------------------------------ variables
    def variable(self, name: str, shape: Tuple[int, int], lb, ub, scale: float = 1.0,
                 rows: RowNames = SCALAR_ROW) -> None:
        """Register a variable block with physical bounds and its scale (x = scale * x_nlp);
        ``rows`` names the block's rows (its columns are nodes, domains, intervals)."""
        if self.x is not None:
            raise RuntimeError(f"variable {name!r}: the layout of x is already fixed")
        if len(rows) != shape[0]:
            raise ValueError(f"variable {name!r}: {shape[0]} rows, {len(rows)} row names")
        self.var_chunks.append((name, rows, tuple(range(shape[1]))))  # column after column
        lb = np.broadcast_to(np.asarray(lb, dtype=float), shape).copy()
        ub = np.broadcast_to(np.asarray(ub, dtype=float), shape).copy()
        self.blocks[name] = Block(name, shape, self.size, lb, ub)
        self._scale.append(scale)
        self.size += shape[0] * shape[1]

    def fix_layout(self) -> None:
        """Create the symbol x (NLP units) once every variable block is registered."""
        self.scale = np.ones(self.size)
        for blk, s in zip(self.blocks.values(), self._scale):
            self.scale[blk.offset:blk.offset + blk.size] = s
        self.x = ca.SX.sym("x", self.size)
        x_phys = self.x * ca.DM(self.scale)
        for name, blk in self.blocks.items():
            self._views[name] = ca.reshape(x_phys[blk.offset:blk.offset + blk.size],
                                           blk.shape[0], blk.shape[1])

    def var(self, name: str):
        """The physical value of a variable block, as a [rows x columns] expression."""
        return self._views[name]

    # ------------------------------------------------------------------ rows
    def row(self, name: str, expr, lb, ub, rows: RowNames = SCALAR_ROW, index: int = 0) -> None:
        """Append the rows ``expr`` to family ``name``: lb <= expr <= ub; ``rows`` names them,
        ``index`` is their node, domain or boundary (see :class:`Label`)."""
        self._append(name, expr, lb, ub, rows, [index])

    def _append(self, name: str, expr, lb, ub, rows: RowNames, indices: Sequence[int]) -> None:
        """The rows of ``len(indices)`` items of family ``name``, item after item."""
        expr = ca.vec(expr) if not isinstance(expr, (int, float)) else ca.SX(expr)
        n = expr.shape[0]
        if n != len(rows) * len(indices):
            raise ValueError(f"row family {name!r}: {n} rows, {len(rows)} names x "
                             f"{len(indices)} items")
        self.row_chunks.append((name, rows, tuple(int(k) for k in indices)))
        self.rows.append(expr)
        self.lbg.append(np.broadcast_to(np.asarray(lb, dtype=float), (n,)).copy())
        self.ubg.append(np.broadcast_to(np.asarray(ub, dtype=float), (n,)).copy())
        self.row_slices.setdefault(name, []).append(slice(self.n_rows, self.n_rows + n))
        self.n_rows += n

    def rows_over(self, names: Sequence[str], fn: ca.Function, args: Sequence,
                  lb: Sequence[Bound], ub: Sequence[Bound], rows: Sequence[RowNames],
                  index: Optional[Sequence[int]] = None,
                  inline: Optional[Callable] = None) -> None:
        """Register the rows ``fn(column j of every arg)`` for every item j (node or interval).

        ``fn`` is called per item and the families are registered interleaved item by item.
        ``inline`` (the same maths as a Python function) replaces the call of ``fn``, so that
        the graph holds the expressions themselves.

        Parameters
        ----------
        names : the row family of each output of ``fn``
        args : matrices with one column per item
        lb, ub : per family, a float or an array [rows x items]
        rows : per family, the (item, part) of each row of one item (:class:`Label`)
        index : the label index of each item (default: 0, 1, ...: nodes, intervals)
        """
        n_items = int(args[0].shape[1])
        index = list(range(n_items)) if index is None else list(index)
        call = fn if inline is None else inline
        for j in range(n_items):
            outs = _outputs(call(*[a[:, j] for a in args]))
            for name, out, lo, hi, names_j in zip(names, outs, lb, ub, rows):
                self._append(name, out, _column(lo, j), _column(hi, j), names_j, [index[j]])

    @contextmanager
    def node_rows(self, inputs: Dict[str, ca.SX]):
        """Collect the rows every node carries (:meth:`node_row`), then register them at once.

        ``inputs`` are the symbols of one node's variable blocks (by block name); on exit the
        collected rows become one SX function of them, called at every node through
        :meth:`rows_over`, so the families are interleaved node by node.
        """
        self._node_rows = []
        yield
        families, self._node_rows = self._node_rows, None
        fn = ca.Function("node_rows", list(inputs.values()), [f[1] for f in families])
        self.rows_over([f[0] for f in families], fn, [self.var(name) for name in inputs],
                       [f[2] for f in families], [f[3] for f in families],
                       [f[4] for f in families])

    def node_row(self, name: str, expr: ca.SX, lb: Bound, ub: Bound, rows: RowNames) -> None:
        """A row family of one node, in the symbols given to :meth:`node_rows`; ``rows``
        names the rows of one node."""
        if self._node_rows is None:
            raise RuntimeError(f"node row {name!r} outside 'with builder.node_rows(...)'")
        self._node_rows.append((name, expr, lb, ub, rows))


def _outputs(out) -> Sequence:
    """A function's outputs as a sequence (CasADi returns a single output bare)."""
    return out if isinstance(out, (list, tuple)) else [out]


def _column(bound: Bound, j: int):
    return bound if np.ndim(bound) == 0 else np.asarray(bound)[:, j]


def assemble(b: Builder, ctx) -> Problem:
    """The :class:`Problem` of a finished builder (bounds in NLP units, size counts)."""
    sched = ctx.schedule
    g = ca.vertcat(*b.rows)
    lbx = np.concatenate([blk.lb.reshape(-1, order="F") for blk in b.blocks.values()]) / b.scale
    ubx = np.concatenate([blk.ub.reshape(-1, order="F") for blk in b.blocks.values()]) / b.scale
    prob = Problem(cfg=ctx.cfg, geom=ctx.geom, model=ctx.model, schedule=sched, x=b.x,
                   f=b.objective, g=g, lbx=lbx, ubx=ubx, lbg=np.concatenate(b.lbg),
                   ubg=np.concatenate(b.ubg), blocks=b.blocks, row_slices=b.row_slices,
                   var_chunks=b.var_chunks, row_chunks=b.row_chunks,
                   objective_terms=b.objective_terms, node_domain=sched.node_domain,
                   node_local=sched.node_local, domain_start=sched.domain_start, scale=b.scale)
    fixed = lbx == ubx
    prob.info = {"n_variables": int(b.size), "n_fixed_variables": int(fixed.sum()),
                 "n_constraints": int(g.shape[0]),
                 "n_equality": int(np.sum(prob.lbg == prob.ubg)),
                 "n_inequality": int(np.sum((prob.lbg != prob.ubg)
                                            & (np.isfinite(prob.lbg) | np.isfinite(prob.ubg)))),
                 "n_free_rows": int(np.sum(~np.isfinite(prob.lbg) & ~np.isfinite(prob.ubg)))}
    return prob
