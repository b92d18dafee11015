"""The contact schedule as data, and everything derived from it (no CasADi here).

A schedule is a table domain x contact point -> mode (active / inactive / guard), the
paper's Fig. 2. From it and the formulation switches this module derives, in one place:

* the mode of every contact at every node (a guard is eq. 15 at a domain's last node),
* which boundaries are impacts and which contacts take an impulse (eq. 2, 7),
* the bounds of every contact variable and contact constraint row (eq. 13-15),

so that the NLP only ever reads bounds from here, never re-types them.
"""
from __future__ import annotations

import enum
import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Dict, List, NamedTuple, Optional, Sequence, Tuple

import numpy as np

from pipeline.contact_bounds import (FREE, INF, NONNEG, NONPOS, ZERO,  # noqa: F401
                                     BoundaryImpulseBounds, Interval, NodeContactBounds,
                                     impulse_bounds, node_bounds)
from pipeline.enums import ConfigError, ContactMode, ImpactContacts

if TYPE_CHECKING:  # types only: the schedule reads config objects, never imports their module
    from pipeline.config import FormulationConfig, RobotConfig, ScheduleConfig

CONTACT_POINTS = ("heel", "toe")


def trajectory_node_counts(domain: Sequence[int]) -> List[int]:
    """Node counts M_n of a trajectory from its per-node ``domain`` labels (a polished
    trajectory may live on another mesh than its stage 1, a stage's ``nodes_factor``)."""
    return [int(m) for m in np.bincount(np.asarray(domain, dtype=int))]


def scaled_node_counts(counts: Sequence[int], factor: float) -> List[int]:
    """Node counts M_n at ``factor`` x each domain's Hermite-Simpson intervals (M_n - 1)/2,
    rounded, at least one interval: odd counts >= 3 ([21, 5] at 2 -> [41, 9])."""
    return [2 * max(1, round(factor * (m - 1) / 2)) + 1 for m in counts]


@dataclass(frozen=True)
class Domain:
    name: str
    nodes: int
    modes: Dict[str, ContactMode]

    @property
    def intervals(self) -> int:
        """Number of Hermite-Simpson intervals (each spans nodes k-1, k, k+1; eq. 3)."""
        return (self.nodes - 1) // 2


class HSInterval(NamedTuple):
    """One Hermite-Simpson interval (eq. 3): domain n, global nodes k0 (start), km (midpoint), k1 (end)."""

    n: int
    k0: int
    km: int
    k1: int


class TransitionKind(enum.Enum):
    impact = "impact"  # a contact is established: qdot jumps (eq. 2, 7)
    continuous = "continuous"  # no new contact: q and qdot continue


class Transition(NamedTuple):
    """The boundary into domain ``post_domain``: global nodes ``pre`` (before) and ``post`` (after).

    ``periodic`` marks the wrap from the step's last node to its first (eq. 8), where the
    pre-boundary state is relabelled (legs swapped, matrix R) and shifted by the step.
    """

    post_domain: int
    pre: int
    post: int
    kind: TransitionKind
    periodic: bool


class ContactSchedule:
    """A validated contact schedule (see module docstring)."""

    def __init__(self, contacts: Sequence[str], domains: Sequence[Domain],
                 relabel: Dict[str, str], legs: Sequence[str]):
        self.contacts: Tuple[str, ...] = tuple(contacts)
        self.domains: Tuple[Domain, ...] = tuple(domains)
        self.leg_relabel: Dict[str, str] = dict(relabel)
        self.legs: Tuple[str, ...] = tuple(legs)
        self._validate_labels()
        # contact label in the last domain -> label in the first domain of the next step
        self.contact_relabel: Dict[str, str] = {
            c: f"{self.leg_relabel[self.leg_of(c)]}_{self.point_of(c)}" for c in self.contacts}
        self._validate_modes()

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_config(cls, cfg: "ScheduleConfig", robot: "RobotConfig",
                    nodes: Optional[Sequence[int]] = None) -> "ContactSchedule":
        if nodes is not None and len(nodes) != len(cfg.domains):
            raise ConfigError(f"nodes: expected {len(cfg.domains)} node counts (one per domain "
                              f"of schedule {cfg.name!r}), got {list(nodes)}")
        domains = []
        for i, d in enumerate(cfg.domains):
            modes = {str(k): (v if isinstance(v, ContactMode) else ContactMode(str(v)))
                     for k, v in dict(d.modes).items()}
            domains.append(Domain(name=d.name, nodes=int(nodes[i] if nodes else d.nodes),
                                  modes=modes))
        return cls(list(cfg.contacts), domains, dict(cfg.relabel), list(robot.legs))

    @staticmethod
    def leg_of(contact: str) -> str:
        return contact.split("_", 1)[0]

    @staticmethod
    def point_of(contact: str) -> str:
        return contact.split("_", 1)[1]

    @staticmethod
    def _fail(key: str, msg: str) -> None:
        raise ConfigError(f"schedule.{key}: {msg}")

    def _validate_labels(self) -> None:
        fail = self._fail

        allowed = [f"{leg}_{p}" for leg in self.legs for p in CONTACT_POINTS]
        if sorted(self.contacts) != sorted(allowed):
            fail("contacts", f"must list each of {allowed} exactly once, got {list(self.contacts)}")
        if not self.domains:
            fail("domains", "at least one domain is required")
        if sorted(self.leg_relabel) != sorted(self.legs) or \
                sorted(self.leg_relabel.values()) != sorted(self.legs):
            fail("relabel", f"must map the legs {list(self.legs)} one-to-one onto themselves, "
                            f"got {self.leg_relabel}")
        seen = set()
        for i, d in enumerate(self.domains):
            key = f"domains[{i}]"
            if not d.name:
                fail(f"{key}.name", "every domain needs a name")
            if d.name in seen:
                fail(f"{key}.name", f"duplicate domain name {d.name!r}")
            seen.add(d.name)
            if d.nodes < 3 or d.nodes % 2 == 0:
                fail(f"{key}.nodes", f"Hermite-Simpson needs an odd node count >= 3 (eq. 10: M_n "
                                     f"is odd), got {d.nodes} in domain {d.name!r}")
            missing = [c for c in self.contacts if c not in d.modes]
            extra = [c for c in d.modes if c not in self.contacts]
            if missing or extra:
                fail(f"{key}.modes", f"domain {d.name!r} must give a mode for each of "
                                     f"{list(self.contacts)} (missing {missing}, unknown {extra})")
            if not any(m is ContactMode.active for m in d.modes.values()):
                fail(f"{key}.modes", f"domain {d.name!r} has no active contact (flight phases "
                                     "are not supported)")

    def _validate_modes(self) -> None:
        fail = self._fail
        for n, d in enumerate(self.domains):
            nxt_name = self.domains[(n + 1) % len(self.domains)].name
            for c, m in d.modes.items():
                if m is ContactMode.guard and self.next_domain_mode(n, c) is not ContactMode.active:
                    fail(f"domains[{n}].modes.{c}",
                         f"contact {c!r} is 'guard' in domain {d.name!r} but "
                         f"'{self.next_domain_mode(n, c).value}' in the next domain {nxt_name!r}: "
                         "a guard must become active in the next domain")
            for c in self.contacts:
                nm = self.domain_mode(n, c)
                pm = self.prev_domain_mode(n, c)
                if nm is ContactMode.active and pm is ContactMode.inactive:
                    fail(f"domains[{n}].modes.{c}",
                         f"contact {c!r} becomes active in domain {d.name!r} without a guard in "
                         "the domain before it: mark it 'guard' there (eq. 15)")

    # ------------------------------------------------------------------ modes
    @property
    def n_domains(self) -> int:
        return len(self.domains)

    @property
    def node_counts(self) -> List[int]:
        return [d.nodes for d in self.domains]

    # ------------------------------------------------------------------ indexing
    # Every index into the stacked node arrays is derived here, and only here.
    @property
    def n_nodes(self) -> int:
        """Total number of nodes of the step (the sum of the domains' M_n)."""
        return sum(self.node_counts)

    def require_mesh(self, traj: Dict[str, np.ndarray]) -> None:
        """Raise ValueError unless ``traj`` has this schedule's nodes (a polished gait lives
        on its own mesh: :func:`trajectory_node_counts`)."""
        if self.n_nodes != traj["q"].shape[0]:
            raise ValueError(f"trajectory has {traj['q'].shape[0]} nodes, "
                             f"schedule {self.n_nodes}")

    @property
    def domain_start(self) -> List[int]:
        """Global index of each domain's first node."""
        return [int(v) for v in np.cumsum([0] + self.node_counts[:-1])]

    def domain_nodes(self, n: int) -> slice:
        """The global nodes of domain n as a slice."""
        start = self.domain_start[n]
        return slice(start, start + self.domains[n].nodes)

    @property
    def node_domain(self) -> np.ndarray:
        """Domain index of each global node."""
        return np.concatenate([np.full(m, n) for n, m in enumerate(self.node_counts)])

    @property
    def node_local(self) -> np.ndarray:
        """Index of each global node within its domain."""
        return np.concatenate([np.arange(m) for m in self.node_counts])

    @property
    def intervals(self) -> List[HSInterval]:
        """Every Hermite-Simpson interval of the step, in order (eq. 3)."""
        out = []
        for n, start in enumerate(self.domain_start):
            for i in range(self.domains[n].intervals):
                k0 = start + 2 * i
                out.append(HSInterval(n, k0, k0 + 1, k0 + 2))
        return out

    def domain_durations(self, dt) -> np.ndarray:
        """T_n = (M_n - 1)/2 * dt_n (s), from the per-domain interval lengths dt (s)."""
        return np.array([d.intervals * float(h) for d, h in zip(self.domains, np.ravel(dt))])

    def dt_bounds(self, f: "FormulationConfig") -> Tuple[np.ndarray, np.ndarray]:
        """Per-domain bounds of the interval length dt_n (s), lower and upper.

        With ``formulation.duration_bounds`` (or a per-domain entry of
        ``domain_duration_bounds``) the domain's duration T_n = (M_n - 1)/2 dt_n is bounded,
        i.e. dt_n in [T_lo, T_hi] / ((M_n - 1)/2): the feasible set of durations does not
        depend on the node count. Otherwise every interval has ``formulation.dt_bounds``
        (the paper's per-interval bound, Sec. V-A).
        """
        lo, hi = np.empty(self.n_domains), np.empty(self.n_domains)
        for n, d in enumerate(self.domains):
            duration = f.domain_duration_bounds.get(d.name, f.duration_bounds)
            if duration is None:
                lo[n], hi[n] = f.dt_bounds
            else:
                lo[n], hi[n] = (float(v) / d.intervals for v in duration)
        return lo, hi

    def node_times(self, dt) -> np.ndarray:
        """Time of every global node (s) from the per-domain interval lengths dt (s).

        Nodes are dt/2 apart (a Hermite-Simpson interval holds a midpoint); a domain's
        first node shares the time of the previous domain's last node.
        """
        t = np.zeros(self.n_nodes)
        clock = 0.0
        for n, (start, duration) in enumerate(zip(self.domain_start, self.domain_durations(dt))):
            m = self.domains[n].nodes
            t[start:start + m] = clock + np.arange(m) * float(np.ravel(dt)[n]) / 2
            clock += duration
        return t

    @property
    def transitions(self) -> List[Transition]:
        """The boundary into every domain n: into domain 0 it is the periodic wrap (eq. 8)."""
        out = []
        for n, post in enumerate(self.domain_start):
            pre = self.n_nodes - 1 if n == 0 else post - 1
            kind = TransitionKind.impact if self.is_impact(n) else TransitionKind.continuous
            out.append(Transition(n, pre, post, kind, n == 0))
        return out

    def clearance_node(self, f: "FormulationConfig") -> Optional[Tuple[int, int]]:
        """(domain, local node) of the one-node swing clearance, or None if it is off."""
        if f.clearance <= 0:
            return None
        n = [d.name for d in self.domains].index(f.clearance_domain)
        return n, int(round(f.clearance_at * (self.domains[n].nodes - 1)))

    @functools.cached_property
    def swing_spans(self) -> Dict[str, Optional[Tuple[int, int]]]:
        """Per contact: (first non-active global node, its guard node) within the step, or
        None for a contact without a touch-down in the step."""
        spans: Dict[str, Optional[Tuple[int, int]]] = {}
        for c in self.contacts:
            first = guard = None
            for m, start in enumerate(self.domain_start):
                for j in range(self.domains[m].nodes):
                    mode = self.node_mode(m, j, c)
                    if mode is not ContactMode.active and first is None:
                        first = start + j
                    if mode is ContactMode.guard and guard is None:
                        guard = start + j
            spans[c] = (first, guard) if first is not None and guard is not None else None
        return spans

    def swing_phase(self, n: int, k: int, contact: str) -> Optional[float]:
        """Swing phase s in [0, 1] of an inactive or guard ``contact`` at node k of domain n.

        s runs by global node index over the contact's run of inactive nodes within the
        step, from its first one (0) to its touch-down, the guard node (1); None for a
        contact that is active there or does not touch down within the step.
        """
        g, span = self.domain_start[n] + k, self.swing_spans[contact]
        if span is None or not span[0] <= g <= span[1] or \
                self.node_mode(n, k, contact) is ContactMode.active:
            return None
        return (g - span[0]) / (span[1] - span[0])

    def domain_mode(self, n: int, contact: str) -> ContactMode:
        return self.domains[n].modes[contact]

    def prev_label(self, n: int, contact: str) -> str:
        """Label in domain n-1 of the contact called ``contact`` in domain n."""
        if n > 0:
            return contact
        inverse = {v: k for k, v in self.contact_relabel.items()}
        return inverse[contact]

    def next_label(self, n: int, contact: str) -> str:
        """Label in domain n+1 of the contact called ``contact`` in domain n."""
        return contact if n < self.n_domains - 1 else self.contact_relabel[contact]

    def prev_domain_mode(self, n: int, contact: str) -> ContactMode:
        return self.domain_mode((n - 1) % self.n_domains, self.prev_label(n, contact))

    def next_domain_mode(self, n: int, contact: str) -> ContactMode:
        return self.domain_mode((n + 1) % self.n_domains, self.next_label(n, contact))

    def node_mode(self, n: int, k: int, contact: str) -> ContactMode:
        """Mode at node k of domain n: a guard holds only at the domain's last node."""
        m = self.domain_mode(n, contact)
        if m is ContactMode.guard and k != self.domains[n].nodes - 1:
            return ContactMode.inactive
        return m

    def is_new(self, n: int, contact: str) -> bool:
        """True if the contact is established at the start of domain n (an impact, eq. 2)."""
        return (self.domain_mode(n, contact) is ContactMode.active
                and self.prev_domain_mode(n, contact) is not ContactMode.active)

    def guards(self, n: int) -> List[str]:
        """Contacts that are guards in domain n: their touchdown ends it in an impact (eq. 15)."""
        return [c for c in self.contacts if self.domain_mode(n, c) is ContactMode.guard]

    def is_impact(self, n: int) -> bool:
        """True if the boundary into domain n establishes a contact (eq. 7); else q̇ is continuous."""
        return any(self.is_new(n, c) for c in self.contacts)

    def impact_set(self, n: int, policy: ImpactContacts) -> List[str]:
        """Contacts (labels of domain n) that take an impulse at the boundary into domain n."""
        if not self.is_impact(n):
            return []
        if policy is ImpactContacts.new:
            return [c for c in self.contacts if self.is_new(n, c)]
        return [c for c in self.contacts if self.domain_mode(n, c) is ContactMode.active]

    def partner(self, contact: str) -> str:
        other = "toe" if self.point_of(contact) == "heel" else "heel"
        return f"{self.leg_of(contact)}_{other}"

    def stance_toe(self) -> str:
        """The toe active throughout the step (the origin of the terrain, Sec. IV-B)."""
        for c in self.contacts:
            if self.point_of(c) == "toe" and all(
                    self.domain_mode(n, c) is ContactMode.active for n in range(self.n_domains)):
                return c
        raise ConfigError("schedule: no toe is active in every domain; cannot place the origin")

    # ------------------------------------------------------------------ derived bounds
    def node_bounds(self, n: int, k: int, contact: str, f: "FormulationConfig",
                    clearance_node: Optional[Tuple[int, int]] = None) -> NodeContactBounds:
        """All bounds of one contact at node k of domain n (see :mod:`pipeline.contact_bounds`)."""
        return node_bounds(self, n, k, contact, f, clearance_node)

    def impulse_bounds(self, n: int, contact: str, f: "FormulationConfig") -> BoundaryImpulseBounds:
        """Bounds of the impulse of ``contact`` at the boundary into domain n (eq. 7)."""
        return impulse_bounds(self, n, contact, f)

    def describe(self) -> str:
        """A human-readable table of the schedule (domains x contacts)."""
        width = max(max(len(c) for c in self.contacts), len("inactive")) + 2
        lines = ["domain".ljust(14) + "nodes  " + "".join(c.ljust(width) for c in self.contacts)]
        for d in self.domains:
            lines.append(d.name.ljust(14) + str(d.nodes).ljust(7)
                         + "".join(d.modes[c].value.ljust(width) for c in self.contacts))
        return "\n".join(lines)
