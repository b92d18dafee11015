"""MuJoCo validation: the MJCF against our dynamics, the drift check, a real stored rollout."""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from pipeline import store
from pipeline.validate_config import ValidateConfig
from pipeline.compose import compose
from pipeline.drift import collocation_drift
from pipeline.mjcf import mjcf, simulated_height
from pipeline.robot import build_geometry
from pipeline.schedule import ContactSchedule
from pipeline.sim import GaitReference, mass_matrix_error, scheduled_events
from pipeline.sim_control import ContactDebouncer, ImpactProjection, PhaseClock
from pipeline.terrain import ground_height

ROOT = Path(__file__).resolve().parent.parent
mujoco = pytest.importorskip("mujoco")


def _random_states(geom, n, seed=0):
    rng = np.random.default_rng(seed)
    lo, hi = np.maximum(geom.q_lower, -1.5), np.minimum(geom.q_upper, 1.5)
    return [rng.uniform(lo, hi) for _ in range(n)], [rng.normal(0, 2, geom.nq) for _ in range(n)]


def test_mjcf_mass_matrix_and_bias_forces_match_ours():
    cfg = compose([])
    geom = build_geometry(cfg.robot)
    qs, dqs = _random_states(geom, 30)
    err_m, err_h = mass_matrix_error(geom, cfg.terrain, qs, dqs)
    assert err_m < 1e-10, f"MuJoCo M(q) differs from our D(q) by {err_m:.2e} (relative)"
    assert err_h < 1e-10, f"MuJoCo bias forces differ from our h(q, qdot) by {err_h:.2e}"
    # the check can fail: an MJCF with a 1 % heavier thigh is caught
    from dataclasses import replace
    heavy = replace(geom, bodies=(geom.bodies[0], replace(geom.bodies[1],
                                                          mass=geom.bodies[1].mass * 1.01),
                                  *geom.bodies[2:]))
    bad_m, _ = mass_matrix_error(geom, cfg.terrain, qs[:3], dqs[:3], mjcf_geom=heavy)
    assert bad_m > 1e-4


@pytest.mark.parametrize("terrain", ["ramp_down_5deg", "stair_up", "stair_down"])
def test_mjcf_terrain_surface_is_phi_zero(terrain):
    """A ray cast down onto the MJCF terrain meets it where Phi = 0 (eq. 16) says the ground
    is, and beyond eq. 17's three treads where simulated_height says (the staircase goes on)."""
    cfg = compose([f"terrain={terrain}"])
    geom = build_geometry(cfg.robot)
    model = mujoco.MjModel.from_xml_string(mjcf(geom, cfg.terrain))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    for x in (-0.45, -0.1, 0.05, 0.35, 0.6, 1.3, 2.1, 3.05):
        simulated = float(simulated_height(cfg.terrain, x))
        geomid = np.array([-1], dtype=np.int32)
        dist = mujoco.mj_ray(model, data, np.array([x, 0.0, 5.0]), np.array([0.0, 0.0, -1.0]),
                             None, 1, -1, geomid)
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, int(geomid[0]))
        assert name is not None and (name == "ground" or name.startswith("tread")), name
        assert 5.0 - dist == pytest.approx(simulated, abs=1e-9), x
        if cfg.terrain.is_stairs and min(abs(x - cfg.terrain.stair_w_back),
                                         abs(x - cfg.terrain.stair_w_front)) < 0.02:
            continue  # the smoothed edge of Phi is 5 mm wide; the boxes are sharp
        if x < cfg.terrain.stair_w_front + cfg.terrain.tread or not cfg.terrain.is_stairs:
            assert simulated == pytest.approx(float(ground_height(cfg.terrain, x)), abs=1e-9)
    if cfg.terrain.is_stairs:  # four treads ahead: four risers down (or up)
        x4 = cfg.terrain.stair_w_back + 4.5 * cfg.terrain.tread
        assert float(simulated_height(cfg.terrain, x4)) == pytest.approx(
            4 * cfg.terrain.stair_height)


def test_scheduled_events_come_from_the_schedule():
    cfg = compose([])
    sched = ContactSchedule.from_config(cfg.schedule, cfg.robot, cfg.nodes)
    assert scheduled_events(sched) == ["A_heel-", "B_heel+", "B_toe+", "A_toe-"]


def test_contact_debouncer_accepts_only_persistent_changes():
    deb = ContactDebouncer({"A_toe": True, "B_heel": False}, debounce=0.005)
    deb.update({"A_toe": True, "B_heel": True}, 0.100)  # a touchdown begins
    deb.update({"A_toe": True, "B_heel": False}, 0.101)  # ... a blip: forgotten
    deb.update({"A_toe": True, "B_heel": True}, 0.102)
    deb.update({"A_toe": True, "B_heel": True}, 0.104)
    assert deb.state["B_heel"] is False and deb.events == []
    deb.update({"A_toe": True, "B_heel": True}, 0.107)  # persisted 5 ms: accepted
    assert deb.state["B_heel"] is True and deb.events == [(0.102, "B_heel", True)]


def _clock(hold_timeout=0.01, blend=0.0):
    cfg = compose(["nodes=[5,5,5,3]"])
    sched = ContactSchedule.from_config(cfg.schedule, cfg.robot, cfg.nodes)
    n = sched.n_nodes
    traj = {"q": np.zeros((n, 9)), "dq": np.ones((n, 9)), "ddq": np.zeros((n, 9)),
            "u": np.zeros((n, 6)), "dt": np.array([[0.04, 0.04, 0.01, 0.01]])}
    return PhaseClock(GaitReference(traj, sched), min_domain_fraction=0.3,
                      hold_timeout=hold_timeout, blend=blend)


def test_phase_clock_ends_impact_domains_on_touchdown():
    """Domain 1 (heel_off) ends when its guard B_heel touches down: early, on time or late."""
    up, down = (lambda guards: False), (lambda guards: True)
    clock = _clock()
    b = clock.ref.boundaries
    clock.s = b[1] + 1e-6  # past domain 0 (no guard): a smooth change
    clock.end_domain(up, 1e-3)
    assert clock.domain == 1
    clock.s = b[1] + 0.2 * (b[2] - b[1])  # touchdown before min_domain_fraction: ignored
    clock.end_domain(down, 1e-3)
    assert clock.domain == 1
    clock.s = b[1] + 0.5 * (b[2] - b[1])  # early touchdown: the phase jumps to the end
    clock.end_domain(down, 1e-3)
    assert clock.domain == 2 and clock.s == b[2] and clock.held == 0.0
    late = _clock(hold_timeout=0.0025)
    late.domain, late.s = 1, b[2]  # late: hold the phase, extrapolate the reference
    for _ in range(3):
        late.end_domain(up, 1e-3)
        assert late.domain == 1 and late.s == b[2] - 1e-9
        q_ref, dq_ref, _, _ = late.reference()
        assert np.allclose(q_ref, dq_ref * late.held)  # q* = 0, qdot* = 1 in the fake gait
        late.advance(1e-3)
    assert late.held == pytest.approx(3e-3)
    late.end_domain(up, 1e-3)  # hold timed out: go on without the contact
    assert late.domain == 2 and late.held == 0.0
    late.s = late.ref.period + 0.001
    assert late.wrap() and late.step == 1 and late.domain == 0
    assert late.s == pytest.approx(0.001)


def test_a_switch_keeps_the_reference_where_it_was_and_fades_to_the_new_domain():
    """An early touchdown moves s to the domain's end; q* does not step there but fades
    from where it was to the new domain's reference over ``blend`` (late: the same from
    the extrapolated q*). The clock records each impact's timing."""
    down = lambda guards: True  # noqa: E731
    clock = _clock(blend=0.004)
    b = clock.ref.boundaries
    clock.domain, clock.s = 1, b[1] + 0.55 * (b[2] - b[1])  # between two nodes: q* != 0
    before = clock.reference()[0]
    clock.end_domain(down, 1e-3)
    assert clock.domain == 2 and clock.s == b[2]
    assert np.allclose(clock.reference()[0], before)  # no step in q*
    fades = []
    for _ in range(5):
        clock.advance(1e-3)
        fades.append(np.abs(clock.reference()[0] - clock.ref.at(clock.s)[0]).max())
    assert fades[0] > fades[1] > fades[2] > 0 and fades[3] == fades[4] == 0.0
    (step, ended, timing), = clock.impacts
    assert (step, ended) == (0, 1) and timing == pytest.approx(-0.45 * (b[2] - b[1]))
    assert clock.impact_domain(0.002) is None and clock.since > 0.002
    late = _clock(hold_timeout=0.01, blend=0.004)
    late.domain, late.s = 1, b[2]
    for _ in range(3):  # 3 ms late
        late.end_domain(lambda guards: False, 1e-3)
        late.advance(1e-3)
    assert late.impact_domain(0.002) == 2  # holding: the impact is due
    held = late.reference()[0]
    late.end_domain(down, 1e-3)
    assert late.impacts[-1][2] == pytest.approx(3e-3)
    assert np.allclose(late.reference()[0], held) and late.impact_domain(0.002) == 2


def test_the_impact_projection_removes_every_velocity_jump_an_impact_can_make():
    """Yang and Posa's impact-invariant projection: the velocity error keeps nothing of
    D^-1 J_C^T Lambda (actuated rows) for any impulse Lambda at the contacts C, and leaves
    an error orthogonal to those directions unchanged."""
    from pipeline.npmodel import NumpyModel

    cfg = compose([])
    geom = build_geometry(cfg.robot)
    model = NumpyModel(geom)
    proj = ImpactProjection(model, geom.actuated)
    act = np.array(geom.actuated)
    rng = np.random.default_rng(3)
    q = _random_states(geom, 1, seed=3)[0][0]
    contacts = ["B_heel", "B_toe", "A_toe"]
    zero = np.zeros(geom.nq)
    D, _ = model.dynamics(q, zero)
    J = model.contacts(q, zero)[1]
    idx = {c.name: i for i, c in enumerate(geom.contacts)}
    Jc = np.concatenate([J[idx[c]] for c in contacts])
    jump = np.linalg.solve(D, Jc.T @ rng.normal(size=Jc.shape[0]))[act]
    assert np.abs(jump).max() > 0.1
    assert np.abs(proj(q, jump, contacts)).max() < 1e-9 * np.abs(jump).max()
    e = rng.normal(size=act.size)
    kept = proj(q, e, contacts)
    assert np.allclose(proj(q, kept, contacts), kept)  # a projection
    assert 0 < np.linalg.norm(kept) < np.linalg.norm(e)


def test_reference_reproduces_the_nodes(stored_run):
    _, res, cfg = stored_run
    sched = ContactSchedule.from_config(cfg.schedule, cfg.robot, cfg.nodes)
    ref = GaitReference(res.trajectory, sched)
    t = res.trajectory["t"]
    for k in (0, 3, 8, len(t) - 1):
        q, dq, u, _ = ref.at(t[k])
        assert np.allclose(q, res.trajectory["q"][k], atol=1e-9)
        assert np.allclose(dq, res.trajectory["dq"][k], atol=1e-9)
        assert np.allclose(u, res.trajectory["u"][k], atol=1e-9)
    assert ref.period == pytest.approx(res.step_time, rel=1e-12)


def test_drift_check_flags_a_corrupted_trajectory(stored_run):
    _, res, cfg = stored_run
    geom = build_geometry(cfg.robot)
    sched = ContactSchedule.from_config(cfg.schedule, cfg.robot, cfg.nodes)
    clean = collocation_drift(geom, sched, res.trajectory, 1.0, 10.0)
    assert not clean.flagged  # every domain's error below 1 rad and 10 rad/s
    bad_traj = {k: np.array(v, copy=True) for k, v in res.trajectory.items()}
    bad_traj["u"][:7, 1] += 10.0  # 10 N m more stance-knee torque in the first domain
    tol_q = 2 * clean.max_q  # flag twice the clean gait's worst domain
    bad = collocation_drift(geom, sched, bad_traj, tol_q, 1e9)
    assert bad.flagged
    # the corruption is in domain 0 only: that domain's error grows by orders of magnitude
    assert bad.domains[0].local_q > 20 * clean.domains[0].local_q
    assert bad.domains[0].local_dq > 20 * clean.domains[0].local_dq
    for d_clean, d_bad in zip(clean.domains[1:], bad.domains[1:]):
        assert d_bad.local_q == pytest.approx(d_clean.local_q, rel=1e-6)
    # stabilised integration keeps the active contacts where they are
    assert all(d.constraint < 1e-6 for d in clean.domains)


def _validate(run, *args, timeout=600):
    return subprocess.run([sys.executable, "-m", "pipeline.validate", f"run={run}", *args],
                          cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                          env={**__import__("os").environ, "OMP_NUM_THREADS": "1"})


def test_validate_cli_walks_a_stored_gait_and_stores_the_outcome(stored_run):
    run, res, cfg = stored_run
    proc = _validate(run, "terrain=flat", "steps=3", "gif=false")
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "walked" in proc.stdout
    val = store.load_validation(run)
    assert len(val) == 1
    row = val.iloc[0]
    assert int(row["seed"]) == res.seed and row["terrain"] == "flat"
    completed = int(row["steps_completed"])
    assert 0 <= completed <= 3
    assert bool(row["walked"]) == (completed == 3 and not bool(row["fell"]))
    for j in ("hip", "knee", "ankle"):
        for leg in ("A", "B"):
            assert math.isfinite(row[f"rms_{j}_{leg}"]) and row[f"rms_{j}_{leg}"] >= 0
    assert row["scheduled_sequence"] == "A_heel- B_heel+ B_toe+ A_toe-"
    assert len(json.loads(row["observed_sequences"])) >= 1
    assert row["cot_opt"] == pytest.approx(res.cot)
    if completed > 0:
        assert math.isfinite(row["cot_sim"]) and row["cot_sim"] > 0
    assert row["version_mujoco"] == mujoco.__version__
    # the stored series starts on the optimized gait and tracks it closely at first
    s = store.load_validation_series(run, "flat", res.seed)
    assert np.all(np.diff(s["t"].to_numpy()) > 0)
    geom = build_geometry(cfg.robot)
    q0 = s[[f"q_{n}" for n in geom.coord_names]].iloc[0].to_numpy()
    assert np.allclose(q0, res.trajectory["q"][0], atol=1e-12)
    early = s[s["t"] < 0.02]
    for name in ("hip_A", "knee_A", "ankle_A", "hip_B", "knee_B", "ankle_B"):
        err = np.abs(early[f"q_ref_{name}"] - early[f"q_lab_{name}"]).max()
        assert err < 0.02, f"{name}: tracking error {err:.3f} rad in the first 20 ms"
    # torques respect the actuator limits
    for j, i in enumerate(geom.actuated):
        tau = s[f"tau_{geom.coord_names[i]}"].abs().max()
        assert tau <= geom.torque_limit[j] + 1e-9


def test_validate_cli_rejects_bad_input_before_simulating(stored_run, tmp_path):
    run, _, _ = stored_run
    proc = _validate(run, "terrain=flat", "steps=0")
    assert proc.returncode == 2 and "steps" in proc.stderr
    proc = _validate(run, "terrain=stair_up")
    assert proc.returncode == 2 and "stair_up" in proc.stderr
    proc = _validate(tmp_path / "nothing", "terrain=flat")
    assert proc.returncode == 2 and "run" in proc.stderr
    assert ValidateConfig().steps == 20


def test_validation_report_from_the_stored_outcome(stored_run, tmp_path):
    """Fig. 9 (simulated vs optimized), the table and the stick-figure GIF, from storage only,
    and the run report's section on them (the whole report: tests/test_analysis.py)."""
    import re

    from PIL import Image

    from analysis.report import _validation_section
    from analysis.validation import write_validation_report

    run, res, _ = stored_run
    if store.load_validation(run).empty:  # the CLI test stores it; run it here if alone
        assert _validate(run, "terrain=flat", "steps=2", "gif=false").returncode == 0
    files = write_validation_report(run, tmp_path / "val")
    assert files["sim_portraits_png"].stat().st_size > 10_000
    table = files["validation_csv"].read_text()
    assert "flat" in table and f"{res.seed}" in table
    with Image.open(files["sim_walk_flat"]) as gif:
        assert gif.n_frames > 5
    lines = []
    _validation_section(lines, files)
    text = "\n".join(lines)
    assert "## MuJoCo validation" in text
    links = re.findall(r"\]\(([^)]+)\)", text)
    assert len(links) >= 4
    for link in links:
        assert (tmp_path / "val" / link).exists(), link


def test_validation_report_gathers_the_variant_folders(stored_run, tmp_path):
    """experiment=validation stores one sub-run per variant: one report covers them all."""
    import shutil

    from analysis.validation import write_validation_report

    run, res, _ = stored_run
    if store.load_validation(run).empty:
        assert _validate(run, "terrain=flat", "steps=2", "gif=false").returncode == 0
    shutil.copytree(run, tmp_path / "exp" / "level")
    (tmp_path / "exp" / "empty").mkdir()
    files = write_validation_report(tmp_path / "exp", tmp_path / "out")
    table = files["validation_csv"].read_text()
    assert "flat" in table and f"{res.seed}" in table
    assert files["sim_portraits_png"].stat().st_size > 10_000
    assert write_validation_report(tmp_path / "exp" / "empty", tmp_path / "none") == {}


def _q_ref_jump(rollout, geom) -> float:
    """Largest change of the actuated q* between two control steps of the same step (rad)."""
    s, act = rollout.series, np.array(geom.actuated)
    same = np.diff(s["step"]) == 0
    return float(np.abs(np.diff(s["q_ref"][:, act], axis=0))[same].max())


@pytest.mark.parametrize("slope, when", [(0.0, "late"), (-1.0, "early")])
def test_the_replay_walks_through_a_late_and_an_early_touchdown(stored_run, slope, when):
    """On the gait's own ground the toe strikes a few ms late; on a slope 1 degree down
    every heel strike comes tens of ms early. The impact-aware replay walks both, sees
    every touchdown, and its q* never jumps at a switch (the previous replay's did: the
    clock saw a touchdown 5 ms late and q* stepped back after a hold)."""
    from dataclasses import replace

    from pipeline.sim import simulate
    from pipeline.validate_config import Perturbation

    _, res, cfg = stored_run
    geom = build_geometry(cfg.robot)
    sched = ContactSchedule.from_config(cfg.schedule, cfg.robot, cfg.nodes)
    vcfg = replace(ValidateConfig(), steps=4, gif=False,
                   perturbation=Perturbation(name="slope", slope_error=slope))
    new = simulate(geom, cfg.terrain, sched, res.trajectory, vcfg)
    assert new.walked, new.fall_reason
    timing = np.array([t for _, _, t in new.impacts])
    assert len(timing) >= 2 * 4 - 1 and np.all(np.isfinite(timing))  # every touchdown seen
    assert (timing.max() > 1e-3) if when == "late" else (timing.min() < -0.01), timing
    old = simulate(geom, cfg.terrain, sched, res.trajectory, replace(
        vcfg, touchdown_debounce=0.005, impact_window=0.0, reference_blend=0.0))
    assert _q_ref_jump(new, geom) < 0.5 * _q_ref_jump(old, geom), (
        _q_ref_jump(new, geom), _q_ref_jump(old, geom))
    assert 0.0 < new.feedback_share < 1.0
