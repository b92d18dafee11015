"""Validate a stored gait: collocation drift, then a MuJoCo walk of N consecutive steps.

    python -m pipeline.validate run=runs/validation terrain=flat steps=20 [seed=k]

Picks the best verified solve of the terrain (lowest COT, consistent COT; or ``seed``),
re-integrates it (:mod:`pipeline.drift`), replays it in MuJoCo (:mod:`pipeline.sim`) and
stores the outcome beside the run (:func:`pipeline.store.write_validation`): steps walked
without falling, tracking error per joint, observed versus scheduled contact sequence,
COT in simulation versus optimized, drift per domain, and provenance. With ``gif=true``
(default) an animated GIF of the first ``gif_steps`` steps is rendered offscreen
(MUJOCO_GL=egl, falling back to osmesa; without either, none is rendered here). The
stick-figure GIF of the simulated walk, the validation table and the simulated-vs-optimized
portraits (Fig. 9) are drawn from the stored outcome by ``analysis/validation.py``
(``python -m analysis.validation``), with or without offscreen GL.
"""
from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Tuple

import numpy as np
import pandas as pd

from pipeline.config import Config, ConfigError, OutputFormat
from pipeline.validate_config import ValidateConfig
from pipeline.drift import DriftReport, collocation_drift
from pipeline.provenance import git_commit, versions
from pipeline.robot import build_geometry
from pipeline.robustness import perturbation_columns, robustness_rows
from pipeline.schedule import ContactSchedule
from pipeline.sim import Rollout, simulate
from pipeline.store import (best_solves, load_records, load_trajectories, record_config,
                            trajectory_arrays, write_robustness, write_validation)

VALIDATION_GIF = "validation/{terrain}-seed{seed}.gif"


def pick_solve(records: pd.DataFrame, terrain: str, seed: Optional[int]) -> pd.Series:
    """The record to validate: ``seed`` if given, else the terrain's best verified solve
    (:func:`pipeline.store.best_solves`) among those with a consistent COT."""
    rows = records[records["terrain"] == terrain] if not records.empty else records
    if rows.empty:
        raise ConfigError(f"terrain: no stored solve of {terrain!r} in this run")
    if seed is not None:
        sel = rows[rows["seed"] == seed]
        if sel.empty:
            raise ConfigError(f"seed: no stored solve of {terrain!r} seed {seed}")
        return sel.iloc[0]
    consistent = rows[rows["cot_consistent"].fillna(False).astype(bool)] \
        if "cot_consistent" in rows else rows
    best = best_solves(consistent)
    if terrain not in best.index:
        raise ConfigError(f"terrain: {terrain!r} has no verified solve in this run "
                          f"({len(rows)} solves); nothing to validate")
    record = best.loc[terrain].copy()
    record["terrain"] = terrain
    return record


def load_gait(run_dir: Path, terrain: str, seed: Optional[int]):
    """One stored gait and what replaying it needs.

    Returns
    -------
    record, cfg, traj, geom, schedule
        The solve's record, its configuration, its trajectory arrays, robot geometry and
        contact schedule.
    """
    record = pick_solve(load_records(run_dir), terrain, seed)
    cfg = record_config(record)
    traj = trajectory_arrays(load_trajectories(run_dir, terrain=terrain,
                                               seeds=[int(record["seed"])]))
    geom = build_geometry(cfg.robot)
    sched = ContactSchedule.from_config(cfg.schedule, cfg.robot, cfg.nodes)
    return record, cfg, traj, geom, sched


def series_frame(geom, rollout: Rollout) -> pd.DataFrame:
    """The rollout's time series as one flat table (physical and step-labelled columns)."""
    s = rollout.series
    cols: Dict[str, Any] = {k: s[k] for k in ("t", "step", "phase", "domain")}
    for block in ("q", "dq", "q_ref", "dq_ref", "q_lab", "dq_lab"):
        for j, name in enumerate(geom.coord_names):
            cols[f"{block}_{name}"] = s[block][:, j]
    for j, i in enumerate(geom.actuated):
        cols[f"tau_{geom.coord_names[i]}"] = s["tau"][:, j]
    for j, c in enumerate(geom.contacts):
        cols[f"contact_{c.name}"] = s["contact"][:, j].astype(bool)
    return pd.DataFrame(cols)


def outcome_row(vcfg: ValidateConfig, record: pd.Series, rollout: Rollout,
                drift: DriftReport) -> Dict[str, Any]:
    row: Dict[str, Any] = {
        "formulation": str(record.get("formulation", "")),
        **perturbation_columns(vcfg.perturbation, vcfg.terrain),
        "steps_requested": rollout.steps_requested,
        "steps_completed": rollout.steps_completed,
        "walked": rollout.walked,
        "fell": bool(rollout.fell),
        "fall_reason": rollout.fall_reason,
        "sim_time_s": rollout.sim_time,
        "sim_wall_s": rollout.wall_s,
        "travel_m": rollout.travel,
        "cot_sim": rollout.cot_sim,
        "cot_opt": float(record["cot"]),
        "step_time_opt": float(record["step_time"]),
        "step_length_opt": float(record["step_length"]),
        "sequence_match_rate": rollout.sequence_match_rate,
        "scheduled_sequence": " ".join(rollout.scheduled),
        "observed_sequences": json.dumps([" ".join(s) for s in rollout.observed]),
        "feedback_share": rollout.feedback_share,
        # per impact: < 0 early, > 0 late (held), null: no touchdown before the hold's end
        "impact_timing_s": json.dumps([t if t == t else None for _, _, t in rollout.impacts]),
    }
    for name, v in rollout.rms.items():
        row[f"rms_{name}"] = v
    for name, v in rollout.max_abs.items():
        row[f"max_err_{name}"] = v
    row.update(drift.as_columns())
    row.update({"kp": json.dumps(list(vcfg.kp)), "kd": json.dumps(list(vcfg.kd)),
                "timestep": vcfg.timestep, "solref": json.dumps(list(vcfg.solref)),
                "contact_radius": vcfg.contact_radius,
                "touchdown_debounce": vcfg.touchdown_debounce,
                "impact_window": vcfg.impact_window, "reference_blend": vcfg.reference_blend,
                "git_commit": git_commit(),
                "validated_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})
    for k, v in versions().items():
        row[f"version_{k}"] = v
    try:
        import mujoco
        row["version_mujoco"] = mujoco.__version__
    except ImportError:  # pragma: no cover - mujoco is a pinned dependency
        pass
    return row


def _gl_backend() -> Optional[str]:
    """Set MUJOCO_GL to a backend that renders offscreen here (egl, then osmesa), or None."""
    import subprocess

    wanted = [os.environ["MUJOCO_GL"]] if os.environ.get("MUJOCO_GL") else ["egl", "osmesa"]
    probe = ("import mujoco; m = mujoco.MjModel.from_xml_string('<mujoco/>'); "
             "mujoco.Renderer(m, 8, 8).render()")
    for gl in wanted:
        env = dict(os.environ, MUJOCO_GL=gl)
        ok = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True,
                            timeout=60).returncode == 0
        if ok:
            os.environ["MUJOCO_GL"] = gl
            return gl
    return None


def validate_gait(vcfg: ValidateConfig) -> Tuple[Dict[str, Any], Rollout, DriftReport, Config,
                                                  Optional[Path]]:
    """Drift check + MuJoCo walk of one stored gait; store and return the outcome."""
    run_dir = Path(vcfg.run)
    if not run_dir.is_dir():
        raise ConfigError(f"run: {vcfg.run!r} is not a run folder (make one with "
                          "python -m pipeline.run, e.g. experiment=validation)")
    record, cfg, traj, geom, sched = load_gait(run_dir, vcfg.terrain.name, vcfg.seed)
    seed = int(record["seed"])
    drift = collocation_drift(geom, sched, traj, vcfg.drift_q, vcfg.drift_dq, vcfg.drift_rtol)
    gif_path: Optional[Path] = None
    frames: Optional[List[np.ndarray]] = None
    if vcfg.gif and _gl_backend() is not None:
        frames = []
    rollout = simulate(geom, cfg.terrain, sched, traj, vcfg, frames=frames,
                       frame_steps=vcfg.gif_steps)
    row = {"terrain": vcfg.terrain.name, "seed": seed, **outcome_row(vcfg, record, rollout, drift)}
    row["gif_renderer"] = os.environ.get("MUJOCO_GL", "") if frames is not None else "none"
    write_validation(run_dir, vcfg.terrain.name, seed, row, series_frame(geom, rollout))
    if frames:
        from PIL import Image

        gif_path = run_dir / VALIDATION_GIF.format(terrain=vcfg.terrain.name, seed=seed)
        gif_path.parent.mkdir(parents=True, exist_ok=True)
        images = [Image.fromarray(f) for f in frames]
        images[0].save(gif_path, save_all=True, append_images=images[1:], loop=0,
                       duration=int(round(1000.0 / vcfg.gif_fps)))
    if vcfg.robustness:
        row["robustness"] = robustness_rows(geom, cfg.terrain, sched, traj, vcfg,
                                            float(record["cot"]))
        write_robustness(run_dir, vcfg.terrain.name, seed, row["robustness"])
    return row, rollout, drift, cfg, gif_path


def summary(row: Dict[str, Any], rollout: Rollout, drift: DriftReport,
            gif: Optional[Path]) -> str:
    reason = row["fall_reason"]
    lines = [f"terrain {row['terrain']} seed {row['seed']}: walked {row['steps_completed']}/"
             f"{row['steps_requested']} steps"
             + (f" ({'fell: ' if row['fell'] else ''}{reason})" if reason else ""),
             f"  COT simulated {row['cot_sim']:.4f} vs optimized {row['cot_opt']:.4f}; "
             f"travel {row['travel_m']:.2f} m in {row['sim_time_s']:.2f} s "
             f"(simulated in {row['sim_wall_s']:.1f} s)",
             "  tracking RMS (rad): " + ", ".join(f"{k} {v:.4f}" for k, v in rollout.rms.items())
             + f"; feedback {row['feedback_share']:.0%} of |torque|",
             f"  contact sequence as scheduled in {row['sequence_match_rate']:.0%} of steps; "
             f"scheduled: {row['scheduled_sequence']}"]
    for k, obs in enumerate(rollout.observed[:min(3, len(rollout.observed))]):
        lines.append(f"    step {k}: {' '.join(obs)}")
    lines.append("  collocation, one-interval error per domain (q rad|m, qdot rad/s|m/s): "
                 + ", ".join(f"{d.name} {d.local_q:.1e}/{d.local_dq:.1e}" for d in drift.domains)
                 + (" FLAGGED" if drift.flagged else " (within tolerance)"))
    lines.append("  open-loop drift at domain ends (q): "
                 + ", ".join(f"{d.name} {d.drift_q:.1e}" for d in drift.domains))
    if gif:
        lines.append(f"  animation: {gif}")
    for r in row.get("robustness", []):
        lines.append(f"  robustness, {r['perturbation']}: walked {r['steps_completed']}/"
                     f"{r['steps_requested']}" + (f" ({r['fall_reason']})" if r["fall_reason"]
                                                  else ""))
    return "\n".join(lines)


def _main(dcfg) -> None:
    from omegaconf import OmegaConf

    try:
        try:
            vcfg: ValidateConfig = OmegaConf.to_object(dcfg)
        except Exception as exc:  # omegaconf's message names the key
            raise ConfigError(str(exc)) from exc
        vcfg.check()
        row, rollout, drift, _cfg, gif = validate_gait(vcfg)
    except ConfigError as exc:
        print(f"configuration error: {exc}", file=sys.stderr)
        sys.exit(2)
    if vcfg.output is OutputFormat.json:
        print(json.dumps(row, default=lambda o: o.item() if hasattr(o, "item") else str(o)))
    else:
        print(summary(row, rollout, drift, gif))


def main() -> None:
    import hydra

    from pipeline.config import CONF_DIR

    hydra.main(config_path=str(CONF_DIR), config_name="validate", version_base=None)(_main)()


if __name__ == "__main__":
    main()
