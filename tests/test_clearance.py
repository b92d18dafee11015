"""Swing clearance along the whole swing (issue 13, item 1): the profile as bounds, re-checked."""
import math
import re

import numpy as np
import pytest

from pipeline.compose import compose
from pipeline.contact_bounds import clearance_height
from pipeline.nlp import build_problem
from pipeline.schedule import ContactSchedule
from pipeline.solve import solve
from pipeline.verify import verify_trajectory

from presets import SMALL


def _sched(cfg):
    return ContactSchedule.from_config(cfg.schedule, cfg.robot, cfg.nodes)


def test_swing_phase_runs_from_the_first_swing_node_to_touch_down():
    cfg = compose(SMALL)
    s = _sched(cfg)
    toe = [s.swing_phase(n, k, "B_toe") for n in range(s.n_domains)
           for k in range(s.domains[n].nodes)]
    assert toe[0] == 0.0 and max(v for v in toe if v is not None) == 1.0
    last = s.domain_start[2] + s.domains[2].nodes - 1  # the guard: end of heel_strike
    assert toe[last] == 1.0 and all(v is None for v in toe[last + 1:])
    assert all(s.swing_phase(n, k, "A_heel") is None for n in range(s.n_domains)
               for k in range(s.domains[n].nodes))  # the stance heel touches down next step


def test_profile_is_zero_at_the_ends_and_the_clearance_at_the_top():
    f = compose(SMALL).formulation
    assert clearance_height(f, 0.0) == 0.0 and abs(clearance_height(f, 1.0)) < 1e-12
    assert clearance_height(f, 0.5) == pytest.approx(f.clearance)


def test_the_profile_is_bounds_on_phi_of_the_swing_leg_only():
    cfg = compose(SMALL + ["formulation.clearance_profile=sine"])
    prob = build_problem(cfg)
    s = prob.schedule
    nc = len(s.contacts)
    lo = np.concatenate([prob.lbg[sl] for sl in prob.row_slices["contact_position"]])
    lo = lo.reshape(-1, nc)  # node-major rows
    for j, c in enumerate(s.contacts):
        floor = lo[:, j]
        if c.startswith("A_"):
            assert np.all(floor <= 0), c
        else:
            assert floor.max() == pytest.approx(cfg.formulation.clearance, rel=0.05), c
            assert np.sum(floor > 0) >= 5, c


def _first_verified(cfg, seeds=range(6)):
    for seed in seeds:
        res = solve(cfg, seed=seed)
        if res.verified:
            return res
    pytest.fail(f"no verified solve among seeds {list(seeds)}")


def test_a_scuffing_gait_fails_the_profile_and_a_gait_solved_with_it_passes(first_verified):
    node = compose(SMALL + ["formulation.clearance_profile=node", "formulation.clearance=0.02"])
    res = _first_verified(node)  # the one-node clearance: the toe skims mid-swing
    sine = compose(SMALL + ["formulation.clearance_profile=sine"])
    assert sine == compose(SMALL)  # the default profile: conftest's solve is a sine gait
    scuff = verify_trajectory(sine, res.trajectory)
    assert "swing_clearance" in scuff.failed_families
    assert scuff.residuals["swing_clearance"] > 0.005  # m short of the profile somewhere
    clean, _ = first_verified
    assert clean.residuals["swing_clearance"] <= sine.verify.clearance
    assert clean.metrics["min_swing_height"] > 0.0
    # over the middle half of the swing the profile is >= c_max sin(pi/4); the skimming gait
    # is far below it there
    high = sine.formulation.clearance * np.sin(np.pi / 4)
    assert clean.metrics["mid_swing_height"] >= high - sine.verify.clearance
    assert scuff.metrics["mid_swing_height"] < 0.5 * high


def test_a_terrain_may_change_formulation_keys_and_a_sweep_follows_the_terrain():
    import dataclasses

    from pipeline.compose import load_terrain
    from pipeline.config import ConfigError

    over = "formulation.per_terrain.stair_down"
    cfg = compose(SMALL + ["formulation.clearance_profile=sine",
                           f"++{over}={{clearance_profile: node, clearance: 0.03}}"])
    assert cfg.terrain_formulation.clearance_profile.value == "sine"  # flat: the base
    down = dataclasses.replace(cfg, terrain=load_terrain("stair_down"))
    assert (down.terrain_formulation.clearance_profile.value, down.terrain_formulation.clearance) \
        == ("node", 0.03)
    back = dataclasses.replace(down, terrain=load_terrain("flat"))
    assert back.terrain_formulation.clearance_profile.value == "sine"
    # the bounds the problem is built from are the terrain's: one floor node, swing heel and toe
    prob = build_problem(down)
    rows = np.concatenate([prob.lbg[sl] for sl in prob.row_slices["contact_position"]])
    assert np.sum(rows > 0) == 2 and rows.max() == pytest.approx(0.03)
    for bad, words in ((f"++{over}.clearanc=0.1", f"{over}: Key 'clearanc'"),
                       ("+formulation.per_terrain.moon.clearance=0.1",
                        "formulation.per_terrain.moon: unknown terrain"),
                       (f"++{over}.clearance=-1", f"{over}: formulation.clearance: must be >= 0")):
        with pytest.raises(ConfigError, match=re.escape(words)):
            compose(SMALL + [bad])
