"""Morris screening of the continuous knobs (issue 14): the design as experiment variants.

The knobs are data (:data:`KNOBS`: a name, the config key(s) it sets, its range, linear or
log10 scale). :func:`morris_variants` draws SALib's Morris trajectories (``r`` trajectories
of k + 1 points on a ``levels``-level grid, seeded) and turns every point into a named
variant ``{name: morris_<t>_<p>, overrides: [...]}``; ``conf/experiment/sensitivity.yaml``
holds that list verbatim (``tests/test_sensitivity.py`` checks it equals the generator's
output). :func:`design_point` reads a knob vector back from a stored configuration, so the
analysis (:mod:`analysis.sensitivity`) works from stored runs only. Print the variants::

    python -m pipeline.screening            # YAML lines for sweep.variants
"""
from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Dict, List, Mapping, Tuple

import numpy as np

#: the regulariser weights a factor of 1 multiplies (conf/formulation/robust.yaml)
REG_ACCELERATION, REG_TORQUE_RATE = 1.0e-4, 1.0e-5


@dataclass(frozen=True)
class Knob:
    """One continuous knob: ``bounds`` in the design's units (log10 where ``log``)."""

    name: str
    bounds: Tuple[float, float]
    unit: str
    doc: str

    def overrides(self, value: float) -> List[str]:
        """Hydra overrides that set the knob to ``value`` (design units)."""
        v = float(value)
        if self.name == "log10_reg":
            k = 10.0 ** v
            return [f"formulation.reg_acceleration={_g(REG_ACCELERATION * k)}",
                    f"formulation.reg_torque_rate={_g(REG_TORQUE_RATE * k)}"]
        if self.name == "min_speed":
            return [f"formulation.min_speed={_g(v)}"]
        if self.name == "dt_max":
            return [f"formulation.dt_bounds=[0.005,{_g(v)}]"]
        if self.name == "log10_mu_init":
            return [f"solver.mu_init={_g(10.0 ** v)}"]
        raise KeyError(self.name)

    def read(self, config: Mapping) -> float:
        """The knob's value (design units) in a resolved config (nested dicts)."""
        f, s = config.get("formulation", {}), config.get("solver", {})
        if self.name == "log10_reg":
            return math.log10(float(f["reg_acceleration"]) / REG_ACCELERATION)
        if self.name == "min_speed":
            return float(f["min_speed"])
        if self.name == "dt_max":
            return float(f["dt_bounds"][1])
        if self.name == "log10_mu_init":
            return math.log10(float(s["mu_init"]))
        raise KeyError(self.name)


def _g(x: float) -> str:
    return f"{x:.6g}"


KNOBS: Tuple[Knob, ...] = (
    Knob("log10_reg", (-1.5, 0.5), "-", "log10 of the factor on both regulariser weights"),
    Knob("min_speed", (0.3, 0.8), "m/s", "lower bound on the average speed"),
    Knob("dt_max", (0.02, 0.08), "s", "upper bound of each Hermite-Simpson interval"),
    Knob("log10_mu_init", (-4.0, -1.0), "-", "log10 of IPOPT's initial barrier parameter"),
)

#: the design: trajectories, grid levels and the sampler's seed
TRAJECTORIES, LEVELS, SEED = 5, 4, 14
#: where and how often every design point is solved (flat ground, 8 seeds: 200 solves)
SWEEP = ("sweep.terrains=[flat]", "sweep.seeds=8")


def problem() -> Dict:
    """SALib's problem dict of :data:`KNOBS`."""
    return {"num_vars": len(KNOBS), "names": [k.name for k in KNOBS],
            "bounds": [list(k.bounds) for k in KNOBS]}


def design(trajectories: int = TRAJECTORIES, levels: int = LEVELS, seed: int = SEED) -> np.ndarray:
    """Morris sample [trajectories x (k + 1), k] in design units (SALib, seeded)."""
    from SALib.sample import morris

    return morris.sample(problem(), N=trajectories, num_levels=levels, seed=seed)


def morris_variants(trajectories: int = TRAJECTORIES, levels: int = LEVELS,
                    seed: int = SEED) -> List[Dict]:
    """Every design point as a variant ``{name, overrides}`` (point p of trajectory t)."""
    x = design(trajectories, levels, seed)
    per = len(KNOBS) + 1
    return [{"name": f"morris_{i // per}_{i % per}",
             "overrides": [*SWEEP, *(o for knob, v in zip(KNOBS, row) for o in knob.overrides(v))]}
            for i, row in enumerate(x)]


def design_point(config: Mapping) -> np.ndarray:
    """The knob vector (design units) of a resolved config."""
    return np.array([k.read(config) for k in KNOBS])


def main() -> None:
    for v in morris_variants():
        quoted = ", ".join(f'"{o}"' for o in v["overrides"])
        sys.stdout.write(f"    - {{name: {v['name']}, overrides: [{quoted}]}}\n")


if __name__ == "__main__":
    main()
