"""Schedule validation and the bounds derived from contact modes."""
import copy
import math

import pytest

from pipeline.config import ConfigError, ContactMode
from pipeline.compose import compose
from pipeline.schedule import FREE, NONNEG, NONPOS, ZERO, ContactSchedule


@pytest.fixture(scope="module")
def cfg():
    return compose([])


def _schedule(cfg, mutate=None, nodes=None):
    sc = copy.deepcopy(cfg.schedule)
    if mutate:
        mutate(sc)
    return ContactSchedule.from_config(sc, cfg.robot, nodes)


def test_paper_schedule_impacts(cfg):
    s = _schedule(cfg)
    assert s.node_counts == [21, 21, 21, 5]
    # heel strike into domain 3, toe strike into domain 4; heel-off and the wrap are smooth
    assert [s.is_impact(n) for n in range(4)] == [False, False, True, True]
    assert s.impact_set(2, cfg.formulation.impact_contacts) == ["A_toe", "B_heel"]
    paper = compose(["formulation=paper"]).formulation
    assert s.impact_set(2, paper.impact_contacts) == ["B_heel"]
    assert s.impact_set(3, paper.impact_contacts) == ["B_toe"]
    assert s.stance_toe() == "A_toe"
    assert s.contact_relabel == {"A_heel": "B_heel", "A_toe": "B_toe",
                                 "B_heel": "A_heel", "B_toe": "A_toe"}


@pytest.mark.parametrize("mutate, key, words", [
    (lambda s: s.domains[0].__setattr__("nodes", 20), "schedule.domains[0].nodes", "odd"),
    (lambda s: s.domains[3].__setattr__("nodes", 1), "schedule.domains[3].nodes", "odd"),
    (lambda s: s.domains[1].modes.__setitem__("B_heel", ContactMode.inactive),
     "schedule.domains[2].modes.B_heel", "without a guard"),
    (lambda s: s.domains[2].modes.__setitem__("B_toe", ContactMode.inactive),
     "schedule.domains[3].modes.B_toe", "without a guard"),
    (lambda s: s.domains[1].modes.__setitem__("B_toe", ContactMode.guard),
     "schedule.domains[1].modes.B_toe", "a guard must become active"),
    (lambda s: s.domains[0].modes.pop("B_toe"), "schedule.domains[0].modes", "missing"),
    (lambda s: s.__setattr__("contacts", ["A_heel", "A_toe", "B_heel", "C_toe"]),
     "schedule.contacts", "exactly once"),
    (lambda s: s.__setattr__("relabel", {"A": "A", "B": "A"}), "schedule.relabel", "one-to-one"),
    (lambda s: s.domains[1].__setattr__("name", "flat_foot"), "schedule.domains[1].name",
     "duplicate"),
    (lambda s: [s.domains[0].modes.__setitem__(c, ContactMode.inactive)
                for c in ("A_heel", "A_toe")], "schedule.domains[0].modes", "no active contact"),
])
def test_bad_schedules_are_rejected_with_the_key(cfg, mutate, key, words):
    with pytest.raises(ConfigError) as err:
        _schedule(cfg, mutate)
    assert str(err.value).startswith(key), str(err.value)
    assert words in str(err.value)


def test_node_count_override_is_checked(cfg):
    with pytest.raises(ConfigError, match="nodes: expected 4"):
        _schedule(cfg, nodes=[11, 11, 11])
    with pytest.raises(ConfigError, match="odd node count"):
        _schedule(cfg, nodes=[11, 12, 11, 5])
    assert _schedule(cfg, nodes=[11, 11, 11, 5]).node_counts == [11, 11, 11, 5]


def test_bounds_follow_modes_paper(cfg):
    """The paper's eq. 13-15: only bounds differ between active, inactive and guard."""
    f = compose(["formulation=paper"]).formulation
    s = _schedule(cfg)
    act = s.node_bounds(0, 5, "A_heel", f)  # stance heel in flat_foot: eq. 13
    assert (act.phi, act.gam_t, act.gam_n) == (ZERO, ZERO, ZERO)
    assert (act.lam_n, act.lam_t, act.friction) == (NONNEG, NONNEG, NONNEG)
    ina = s.node_bounds(0, 5, "B_toe", f)  # swing toe: eq. 14
    assert (ina.phi, ina.gam_t, ina.gam_n) == (NONNEG, FREE, FREE)
    assert (ina.lam_n, ina.lam_t, ina.friction) == (ZERO, ZERO, ZERO)
    before = s.node_bounds(1, 19, "B_heel", f)  # guard domain, not the last node: inactive
    assert before.mode is ContactMode.inactive
    grd = s.node_bounds(1, 20, "B_heel", f)  # eq. 15 at the last node of heel_off
    assert grd.mode is ContactMode.guard
    assert (grd.phi, grd.gam_t, grd.gam_n) == (ZERO, FREE, NONPOS)
    assert (grd.lam_n, grd.lam_t) == (ZERO, ZERO)
    # impulses only at the newly established contact (eq. 7)
    assert s.impulse_bounds(2, "B_heel", f).imp_n == NONNEG
    assert s.impulse_bounds(2, "A_toe", f).imp_n == ZERO
    assert s.impulse_bounds(1, "A_toe", f).imp_n == ZERO


def test_bounds_follow_modes_robust(cfg):
    f = cfg.formulation
    s = _schedule(cfg)
    # position once per span: the guard imposes Phi = 0; the active span does not repeat it
    assert s.node_bounds(1, 20, "B_heel", f).phi == ZERO
    assert s.node_bounds(2, 0, "B_heel", f).phi == FREE
    # velocity at every active node; at a smooth boundary the first node repeats the last
    assert s.node_bounds(2, 0, "B_heel", f).gam_n == ZERO  # after the heel-strike impact
    assert s.node_bounds(2, 0, "A_toe", f).gam_n == ZERO
    assert s.node_bounds(2, 1, "B_heel", f).gam_n == ZERO
    assert s.node_bounds(1, 0, "A_toe", f).gam_n == FREE  # heel-off: no impact, duplicate
    # eq. 4's acceleration rows are implied by the velocity rows: dropped, the contact
    # acceleration held in a band instead (formulation.acceleration_band)
    assert s.node_bounds(2, 7, "B_heel", f).acc_n == (-f.acceleration_band, f.acceleration_band)
    free = compose(["formulation.acceleration_band=null"]).formulation
    assert s.node_bounds(2, 7, "B_heel", free).acc_n == FREE
    once = compose(["formulation.velocity_rows=once_per_span",
                    "formulation.acceleration_rows=every_node"]).formulation
    assert s.node_bounds(2, 1, "B_heel", once).gam_n == FREE
    assert s.node_bounds(2, 0, "B_heel", once).gam_n == ZERO
    assert s.node_bounds(2, 7, "B_heel", once).acc_n == ZERO
    # flat foot: the toe's tangential row and force are dropped
    toe = s.node_bounds(0, 3, "A_toe", f)
    assert (toe.gam_t, toe.lam_t, toe.friction) == (FREE, ZERO, FREE)
    assert toe.lam_n == NONNEG and toe.gam_n == ZERO
    # inactive: forces fixed by bounds, the friction row dropped; first node's Phi dropped
    node = compose(["formulation.clearance_profile=node", "formulation.clearance=0.02"]).formulation
    ina = s.node_bounds(0, 3, "B_toe", node)  # (the default sine clearance lifts Phi's floor)
    assert (ina.lam_n, ina.friction, ina.phi) == (ZERO, FREE, NONNEG)
    assert s.node_bounds(0, 0, "B_toe", f).phi == FREE
    # the one-node swing clearance at mid heel-off
    for c in ("B_toe", "B_heel"):
        assert s.node_bounds(1, 10, c, node, clearance_node=(1, 10)).phi == (0.02, math.inf)
    # ... on the swing leg only: the stance heel, inactive in heel_off too, may stay low
    assert s.node_bounds(1, 10, "A_heel", node, clearance_node=(1, 10)).phi == NONNEG
    # impulses at every contact active after the impact, flat-foot toe tangential fixed
    assert s.impulse_bounds(3, "B_toe", f).imp_t == ZERO
    assert s.impulse_bounds(3, "B_heel", f).imp_t == FREE
    assert s.impulse_bounds(3, "A_toe", f).imp_n == NONNEG


@pytest.mark.parametrize("nodes", [[5, 5, 5, 3], [11, 11, 11, 5], [21, 21, 21, 5], [41, 41, 41, 9]])
def test_duration_bounds_bound_each_domain_for_any_node_count(nodes):
    """T_n = (M_n - 1)/2 dt_n: the same duration range at every mesh (issue 12)."""
    cfg = compose(["formulation.duration_bounds=[0.02,0.6]",
                   "+formulation.domain_duration_bounds.heel_off=[0.1,0.3]", f"nodes={nodes}"])
    s = ContactSchedule.from_config(cfg.schedule, cfg.robot, cfg.nodes)
    lo, hi = s.dt_bounds(cfg.formulation)
    names = [d.name for d in s.domains]
    for n, d in enumerate(s.domains):
        expect = (0.1, 0.3) if d.name == "heel_off" else (0.02, 0.6)
        assert s.domain_durations([lo[n]] * len(names))[n] == pytest.approx(expect[0], rel=1e-12)
        assert s.domain_durations([hi[n]] * len(names))[n] == pytest.approx(expect[1], rel=1e-12)
    # without duration bounds every interval keeps the per-interval bound (the paper's)
    plain = compose([f"nodes={nodes}", "formulation.duration_bounds=null"])
    lo, hi = s.dt_bounds(plain.formulation)
    assert set(lo) == {plain.formulation.dt_bounds[0]} and set(hi) == {plain.formulation.dt_bounds[1]}
