"""The whole analysis of a stored sweep in one folder, with a ``report.md`` that links it all.

    python -m analysis.report --run runs/table2            # writes runs/table2/report/

Produces, from the stored run only:

* ``table2.{md,csv,tex}``: Table II beside the paper (:mod:`analysis.table2`), with the
  number of distinct gaits per terrain, and ``table2_compact.md``, the README's short version;
* ``optima.{md,csv}``: the distinct local optima per terrain (:mod:`analysis.optima`);
* ``active_bounds.{md,csv}``: per terrain, how many verified solves have each bound active
  (:mod:`analysis.active`);
* ``energy.{md,csv}``: the energy budget per step (:mod:`analysis.energy`): where the
  potential energy goes (impacts, actuators) and the actuators' absolute work;
* ``cot_histograms.{png,pdf}``, ``cot_ecdf.{png,pdf}``: Fig. 6 style COT histograms and
  the COT ECDFs (:mod:`analysis.histograms`);
* ``walking_tiles.png``: the best gait per terrain as stick figures (:mod:`analysis.tiles`);
* ``walking_<terrain>.gif``: consecutive steps of the best gait of the first terrain with a
  verified gait, animated at real speed (:func:`analysis.animation.walking_gif`);
* ``phase_portraits.{png,pdf}``, ``forces_torques.{png,pdf}``: Fig. 9 style phase portraits,
  contact forces and joint torques of the best gaits (:mod:`analysis.portraits`);
* for a variant experiment's folder (``runs/sensitivity``: sub-runs, no records of its own),
  the attribution report of :mod:`analysis.sensitivity` instead;
* ``report.md``: the sweep's provenance, both tables, and every figure and file linked with
  a one-line caption (relative links: the folder can be moved as a whole).

Only stored records and trajectories are read (``pipeline.store``); nothing is re-solved.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import pandas as pd

from analysis import (active, animation, energy, histograms, optima, portraits, sensitivity,
                      terrain_contact, tiles, validation)
from analysis import table2 as t2
from analysis.common import load_run, markdown_table, run_parser, terrain_order, verified_mask
from pipeline.store import RECORDS, load_records

REPORT_NAME = "report.md"


def _distinct(records: pd.DataFrame, column: str) -> str:
    if column not in records:
        return "–"
    values = sorted({str(v) for v in records[column].dropna()})
    return ", ".join(values) if values else "–"


def provenance(records: pd.DataFrame) -> pd.DataFrame:
    """A small table of what the sweep is: terrains, solves, formulation, nodes, code, host.

    Parameters
    ----------
    records : pandas.DataFrame
        ``pipeline.store.load_records`` output.

    Returns
    -------
    pandas.DataFrame
        Columns ``item``, ``value`` (text).
    """
    ok = verified_mask(records) if len(records) else pd.Series([], dtype=bool)
    versions = "–"
    if "versions" in records and records["versions"].notna().any():
        try:
            v = json.loads(records["versions"].dropna().iloc[0])
            versions = ", ".join(f"{k} {v[k]}" for k in sorted(v))
        except (TypeError, ValueError):
            versions = str(records["versions"].dropna().iloc[0])
    times = pd.to_datetime(records.get("finished_at", pd.Series([], dtype=str)),
                           errors="coerce", utc=True).dropna()
    items = [
        ("sweep", _distinct(records, "sweep")),
        ("terrains", ", ".join(terrain_order(records["terrain"])) if len(records) else "–"),
        ("solves (verified)", f"{len(records)} ({int(ok.sum())})"),
        ("seeds per terrain", ", ".join(f"{t}: {n}" for t, n in
                                        records.groupby("terrain")["seed"].nunique().items())
         if len(records) else "–"),
        ("formulation", _distinct(records, "formulation")),
        ("nodes per domain", _distinct(records, "n_nodes")),
        ("config hash", _distinct(records, "config_hash")),
        ("git commit", _distinct(records, "git_commit")),
        ("versions", versions),
        ("solves finished (UTC)", f"{times.min():%Y-%m-%d %H:%M} – {times.max():%Y-%m-%d %H:%M}"
         if len(times) else "–"),
    ]
    return pd.DataFrame(items, columns=["item", "value"])


def _strip_heading(md: str) -> str:
    # the table's own "# ..." heading is replaced by the report's section heading
    lines = md.strip().splitlines()
    while lines and (lines[0].startswith("#") or not lines[0].strip()):
        lines.pop(0)
    return "\n".join(lines)


def _figure(lines: List[str], title: str, caption: str, png: Path,
            others: Sequence[Tuple[str, Path]] = ()) -> None:
    lines += [f"### {title}", "", f"![{title}]({png.name})", "",
              caption + " Files: " + ", ".join(
                  f"[{label}]({p.name})"
                  for label, p in [(png.suffix.lstrip(".").upper(), png), *others]) + ".",
              ""]


def _tables_section(records: pd.DataFrame, table: pd.DataFrame, gaits: pd.DataFrame,
                    counts: pd.DataFrame, files: Mapping[str, Path], thr: float) -> List[str]:
    """The report's heading, provenance and both tables (lines)."""
    sweep = _distinct(records, "sweep")
    return [f"# Analysis of sweep '{sweep}'", "",
            "Generated by `python -m analysis.report` from the stored records and "
            "trajectories only (nothing re-solved). Links are relative to this folder.", "",
            "## The sweep", "", markdown_table(provenance(records)), "",
            "## Tables", "",
            "### Table II: best gait per terrain and sensitivity to the random guess", "",
            _strip_heading(t2.to_markdown(table)), "",
            f"Table II (best verified gait per terrain beside the paper's, verified rate, "
            f"distinct gaits and the fraction of seeds with COT < {thr:g}) as "
            f"[markdown]({files['table2_md'].name}), [CSV]({files['table2_csv'].name}) "
            f"(all columns, full precision) and [LaTeX]({files['table2_tex'].name}); the "
            f"README's short version: [markdown]({files['table2_compact'].name}).", "",
            "### Distinct local optima", "",
            _strip_heading(optima.to_markdown(gaits, counts)), "",
            f"The distinct gaits per terrain and how many seeds found each, as "
            f"[markdown]({files['optima_md'].name}) and [CSV]({files['optima_csv'].name}) "
            "(one row per gait).", "",
            *_active_section(files),
            *_energy_section(files),
            *_contact_section(files),
            "## Figures", ""]


def _energy_section(files: Mapping[str, Path]) -> List[str]:
    """The energy budget per step (lines), if written."""
    if "energy_md" not in files:
        return []
    return ["### Energy budget per step", "",
            _strip_heading(files["energy_md"].read_text(encoding="utf-8")), "",
            f"`analysis/energy.py`, as [markdown]({files['energy_md'].name}) and "
            f"[CSV]({files['energy_csv'].name}) (every verified solve).", ""]


def _contact_section(files: Mapping[str, Path]) -> List[str]:
    """The terrain-contact table and its ECDFs (lines), if written."""
    if "contact_md" not in files:
        return []
    return ["### Terrain contact: swing height, exact-terrain penetration, contact "
            "acceleration", "", _strip_heading(files["contact_md"].read_text(encoding="utf-8")),
            "", f"![Terrain contact ECDFs]({files['contact_png'].name})", "",
            "Swing height: the swing foot's lowest point over the middle half of its swing; "
            "penetration: below the exact terrain (eq. 17) between the nodes "
            "(`analysis/terrain_contact.py`), as "
            f"[markdown]({files['contact_md'].name}), [CSV]({files['contact_csv'].name}) and "
            f"[PDF]({files['contact_pdf'].name}).", ""]


def _active_section(files: Mapping[str, Path]) -> List[str]:
    """The active-bound table (lines), if written."""
    if "active_md" not in files:
        return []
    return ["### Active bounds", "",
            _strip_heading(files["active_md"].read_text(encoding="utf-8")), "",
            "Per terrain, in how many verified solves each bound or inequality is active at "
            "the solution (within `verify.active_tol`), as "
            f"[markdown]({files['active_md'].name}) and [CSV]({files['active_csv'].name}).", ""]


#: (key in ``files``, title, caption, keys of the other formats) of the trajectory figures.
_GAIT_FIGURES = (
    ("tiles_png", "Walking tiles (Fig. 4 and 5)",
     "The best verified gait per terrain as stick figures at the contact events and "
     "evenly in time over one step, over the terrain (x, z in m).", ()),
    ("walking_gif", "Walking animation",
     "Consecutive steps of the best verified gait of the first terrain with one, at "
     "real speed over the terrain (x, z in m), legs coloured by physical leg.", ()),
    ("portraits_png", "Phase portraits (Fig. 9)",
     "Joint angle (rad) against joint velocity (rad/s) of hip, knee and ankle of the "
     "stance leg (A) and the non-stance leg (B) of the best verified gait per terrain "
     "over one step; dotted: impacts.", ("portraits_pdf",)),
    ("forces_png", "Contact forces and joint torques",
     "Normal and tangential force of each contact point (N) and the six joint torques "
     "(N m) over the step time of the best verified gait per terrain; dashed lines: "
     "impacts, dotted: smooth domain changes.", ("forces_pdf",)))


def _figures_section(lines: List[str], files: Mapping[str, Path],
                     missing: Mapping[str, str], thr: float) -> None:
    """Append every figure of the sweep (or why it is missing) to ``lines``."""
    _figure(lines, "COT histograms (Fig. 6)",
            "COT of the verified solves per terrain on common bins, with the paper's best COT "
            f"and the {thr:g} threshold; each panel counts verified and failed solves.",
            files["hist_png"], [("PDF", files["hist_pdf"])])
    _figure(lines, "COT empirical CDF",
            "Fraction of all seeds of each terrain that are verified with COT ≤ x; a curve "
            "ends at the terrain's verified rate.", files["ecdf_png"], [("PDF", files["ecdf_pdf"])])
    for key, title, caption, others in _GAIT_FIGURES:
        if key in files:
            _figure(lines, title, caption, files[key], [("PDF", files[o]) for o in others])
        else:
            lines += [f"### {title}", "", f"Not drawn: {missing.get(key, 'unknown reason')}.", ""]


def _validation_section(lines: List[str], files: Mapping[str, Path]) -> None:
    """Append the MuJoCo validation (table, figure, GIF links) to ``lines``, if stored."""
    if "validation_md" not in files:
        return
    lines += ["## MuJoCo validation", "",
              _strip_heading(files["validation_md"].read_text(encoding="utf-8")), "",
              f"As [markdown]({files['validation_md'].name}) and "
              f"[CSV]({files['validation_csv'].name}) (`python -m pipeline.validate`).", ""]
    _figure(lines, "Simulated against optimized joint trajectories (Fig. 9)",
            "Joint angle (rad) against velocity (rad/s) in MuJoCo (thin, coloured) and "
            "as optimized (black), stance and non-stance leg, over the steps walked.",
            files["sim_portraits_png"], [("PDF", files["sim_portraits_pdf"])])
    for key in sorted(k for k in files if k.startswith("sim_walk_")):
        lines += [f"Simulated walk, {key[len('sim_walk_'):]}: "
                  f"[animated GIF]({files[key].name}).", ""]


def write_report_md(out_dir: Path, records: pd.DataFrame, table: pd.DataFrame,
                    gaits: pd.DataFrame, counts: pd.DataFrame,
                    files: Mapping[str, Path], missing: Mapping[str, str]) -> Path:
    """Write ``report.md``: provenance, Table II, the optima and every figure with a caption.

    Parameters
    ----------
    out_dir : pathlib.Path
        The report folder (every file of ``files`` lies in it).
    records : pandas.DataFrame
        The run's records.
    table : pandas.DataFrame
        Output of :func:`analysis.table2.table2`.
    gaits, counts : pandas.DataFrame
        Outputs of :func:`analysis.optima.distinct_gaits` and :func:`~analysis.optima.gait_counts`.
    files : mapping of str to pathlib.Path
        The written files, keyed as :func:`build_report` returns them.
    missing : mapping of str to str
        Figures that could not be drawn, with the reason (stated in the report).

    Returns
    -------
    pathlib.Path
        The report's path.
    """
    thr = table.attrs.get("cot_threshold", t2.COT_THRESHOLD)
    lines = _tables_section(records, table, gaits, counts, files, thr)
    _figures_section(lines, files, missing, thr)
    _validation_section(lines, files)
    path = out_dir / REPORT_NAME
    path.write_text("\n".join(lines).rstrip() + "\n", encoding="utf-8")
    return path


def _trajectory_figures(run_dir: Path, out: Path, records: pd.DataFrame, n_snapshots: int,
                        gif_steps: int, files: Dict[str, Path], missing: Dict[str, str]) -> None:
    """Tiles, animation and portraits into ``files``; why one is absent into ``missing``."""
    try:
        files["tiles_png"] = tiles.plot_tiles(run_dir, out, records, n_snapshots=n_snapshots)
    except FileNotFoundError as exc:  # the sweep did not store trajectories
        missing["tiles_png"] = str(exc)
    try:
        files["walking_gif"] = animation.walking_gif(records, run_dir, out, steps=gif_steps).path
    except (FileNotFoundError, ValueError) as exc:  # no trajectory, or no verified gait
        missing["walking_gif"] = str(exc)
    try:
        files.update(portraits.plot_portraits(run_dir, out, records))
    except FileNotFoundError as exc:
        for k in ("portraits_png", "forces_png"):
            missing[k] = str(exc)


def build_report(run_dir, out_dir=None, records: Optional[pd.DataFrame] = None,
                 threshold: float = t2.COT_THRESHOLD, seed: int = 0,
                 n_resamples: int = t2.N_RESAMPLES,
                 gait_tolerance: Optional[Mapping[str, float]] = None,
                 n_snapshots: int = tiles.N_SNAPSHOTS,
                 gif_steps: int = animation.GIF_STEPS) -> Dict[str, Path]:
    """Write every table and figure of a stored sweep and the ``report.md`` that links them.

    Parameters
    ----------
    run_dir : path-like
        The run directory ``runs/<sweep>``.
    out_dir : path-like, optional
        Output folder (default ``<run_dir>/report``; created if needed).
    records : pandas.DataFrame, optional
        The run's records (default: ``load_records(run_dir)``).
    threshold : float
        COT threshold (dimensionless) of Table II and the histograms (the paper's 0.2).
    seed, n_resamples : int
        Bootstrap seed and resamples of Table II's intervals.
    gait_tolerance : mapping of str to float, optional
        ``cot_rtol``, ``step_length_atol`` (m), ``step_time_atol`` (s) of
        :func:`analysis.optima.assign_gaits` (default: its defaults).
    n_snapshots : int
        Tiles per terrain in the walking tiles.
    gif_steps : int
        Consecutive steps in the walking animation.

    Returns
    -------
    dict of str to pathlib.Path
        ``table2_md, table2_csv, table2_tex, table2_compact, optima_md, optima_csv, active_md,
        active_csv, energy_md, energy_csv, contact_md, contact_csv, contact_png, contact_pdf,
        hist_png, hist_pdf, ecdf_png, ecdf_pdf, tiles_png, walking_gif, portraits_png,
        portraits_pdf, forces_png, forces_pdf, report``, and with a stored MuJoCo validation
        ``validation_md, validation_csv, sim_portraits_png, sim_portraits_pdf,
        sim_walk_<terrain>``
        (:mod:`analysis.validation`). The trajectory figures are absent (and the report says why)
        when a best solve's trajectory is not stored (the animation also when no terrain
        has a verified gait).

    Raises
    ------
    ValueError
        If the run holds no record.
    """
    run_dir = Path(run_dir)
    out = Path(out_dir) if out_dir is not None else run_dir / "report"
    out.mkdir(parents=True, exist_ok=True)
    records = load_records(run_dir) if records is None else records
    if records.empty:
        raise ValueError(f"no stored records under {run_dir}")
    tol = dict(gait_tolerance or {})
    files: Dict[str, Path] = {}
    missing: Dict[str, str] = {}

    table = t2.table2(records, threshold=threshold, seed=seed, n_resamples=n_resamples,
                      gait_tolerance=tol)
    files.update({f"table2_{k}": p for k, p in t2.write_table(table, out).items()})
    gaits = optima.distinct_gaits(records, **tol)
    counts = optima.gait_counts(records, **tol)
    files.update({f"optima_{k}": p for k, p in optima.write_optima(gaits, counts, out).items()})
    files.update({f"active_{k}": p for k, p in active.write_summary(records, out).items()})
    files.update({f"energy_{k}": p for k, p in energy.write_energy(records, out).items()})
    files.update({f"contact_{k}": p for k, p in
                  terrain_contact.write_terrain_contact({"": records}, out).items()})
    files.update(histograms.plot_histograms(records, out, threshold=threshold))
    _trajectory_figures(run_dir, out, records, n_snapshots, gif_steps, files, missing)
    files.update(validation.write_validation_report(run_dir, out))
    for key, reason in missing.items():
        print(f"warning: {key} not drawn: {reason}", file=sys.stderr)
    files["report"] = write_report_md(out, records, table, gaits, counts, files, missing)
    return files


def variant_experiment(run_dir) -> bool:
    """True for a variant experiment's folder: no records of its own, sub-runs that hold some."""
    run_dir = Path(run_dir)
    return run_dir.is_dir() and not (run_dir / RECORDS).is_dir() and any(
        (p / RECORDS).is_dir() for p in run_dir.iterdir())


def main(argv: Optional[Sequence[str]] = None) -> int:
    """CLI: ``python -m analysis.report --run runs/<sweep> [--out <dir>]``."""
    ap = run_parser(__doc__, "report", raw=True)
    ap.add_argument("--threshold", type=float, default=t2.COT_THRESHOLD,
                    help="COT threshold of Table II and the histograms (default 0.2)")
    ap.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    ap.add_argument("--resamples", type=int, default=t2.N_RESAMPLES, help="bootstrap resamples")
    ap.add_argument("--snapshots", type=int, default=tiles.N_SNAPSHOTS,
                    help="walking tiles per terrain")
    ap.add_argument("--gif-steps", type=int, default=animation.GIF_STEPS,
                    help="consecutive steps in the walking animation")
    optima.add_tolerance_arguments(ap)
    args = ap.parse_args(argv)
    if variant_experiment(args.run):  # e.g. runs/sensitivity: one sub-run per variant
        files = sensitivity.write_sensitivity(args.run, args.out)
        print(f"wrote {len(files)} files to {files['md'].parent}; open {files['md']}")
        return 0
    records = None
    if args.seeds is not None:  # a balanced snapshot: only seeds 0..N-1 of every terrain
        records = load_run(args.run, args.seeds)
        if records is None:
            return 2
    try:
        files = build_report(args.run, args.out, records=records, threshold=args.threshold,
                             seed=args.seed, n_resamples=args.resamples,
                             gait_tolerance=optima.tolerance_kwargs(args),
                             n_snapshots=args.snapshots, gif_steps=args.gif_steps)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {len(files)} files to {files['report'].parent}; open {files['report']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
