"""The leaf of the package: the error type and the enumerations every module shares.

Imports nothing from ``pipeline``; every other module may import it. The enums are the
allowed values of the typed config (``pipeline.config``) and of the contact schedule.
"""
from __future__ import annotations

import enum


class ConfigError(ValueError):
    """A configuration value is not allowed; the message names the key and what is allowed."""


class ContactMode(enum.Enum):
    active = "active"  # eq. 13
    inactive = "inactive"  # eq. 14
    guard = "guard"  # inactive in the domain, eq. 15 at its last node, active in the next


class RowPolicy(enum.Enum):
    every_node = "every_node"  # as written in eq. 4, 13: at every node of an active contact
    once_per_span = "once_per_span"  # once where the condition starts to hold (index reduction)
    # acceleration only: at one interval knot per domain (the domain's middle knot); with
    # velocity rows at every node, Hermite-Simpson leaves one odd-even contact-acceleration
    # mode per domain (a = c at knots, -c/2 at midpoints) that this one row removes
    once_per_domain = "once_per_domain"
    none = "none"  # not imposed (implied by the other levels)


class ImpactContacts(enum.Enum):
    new = "new"  # eq. 2 and 7: impulse only at the newly established contact
    all_active = "all_active"  # impulse at every contact active after the impact


class FrictionFrame(enum.Enum):
    world = "world"  # lambda_x horizontal, lambda_z vertical (the paper, eq. 13)
    terrain = "terrain"  # tangential / normal to the ramp


class StairShape(enum.Enum):
    exact = "exact"  # the paper's step function, eq. 17
    smooth = "smooth"  # logistic edges of width stair_smoothing, centred on the edges
    # the same logistic shifted 8 widths toward the lower tread (0.03 % of h at the edge): at
    # and beyond every edge it is on the higher tread, so a point above it is above eq. 17 too
    envelope = "envelope"


class ClearanceProfile(enum.Enum):
    node = "node"  # Phi >= clearance at one node (formulation.clearance_domain / clearance_at)
    sine = "sine"  # Phi >= clearance sin(pi s) along the whole swing, s in [0, 1]


class StageStart(enum.Enum):
    guess = "guess"  # from the random initial guess (the first stage of a method)
    previous = "previous"  # from the last kept stage's primal-dual solution


class GuessKind(enum.Enum):
    uniform = "uniform"  # every variable uniform in a physically scaled range (conf/guess/)
    bounds = "bounds"  # the paper's rand(): uniform within each variable's own bounds
    smooth = "smooth"  # random knots per domain, interpolated in time (PCHIP)
    perturbed = "perturbed"  # a stored gait plus seeded noise (its basin of attraction)


class OutputFormat(enum.Enum):
    text = "text"
    json = "json"
