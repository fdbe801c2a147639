"""``drake-lipm slip-report RUN_DIR`` (and the end of every run): ``slip.md`` and ``plots/slip_top.png``.

Per stance of ``steps.csv`` (touchdown to lift-off, or to the run's end for the last ones), from the run's
``timeseries.csv``:

* translation slip two ways: from the foot's kinematics (the sole centre's drift, ``steps.csv`` ``slip_m``) and
  from the contacts (the contact points' slip velocity, ``lf_slip_vx_mps`` ..., integrated over the stance);
  the two agree when the foot slides without turning much;
* yaw slip, the peak slip speed and the phase (``ds``, ``ss_left``, ``ss_right``) and time at which it
  happened, and the time spent above ``NEAR_LIMIT`` of the available friction (friction ratio).

``plots/slip_top.png`` is a top view in the manner of kajita2001 Fig. 10: the planned footprints, the actual
ones at touchdown, and each stance's slip vector drawn from its touchdown, magnified (the factor is printed in
the legend) so that the largest is a third of the mean step.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from sims.outputs import OutputDirectoryError
from sims.timeseries import CsvColumns

NEAR_LIMIT = 0.9
PREFIX = {"left": "lf_", "right": "rf_"}


def _read_csv(path: Path) -> list:
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def _float(text, default=math.nan) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return default


def stance_slips(run_dir: Path, series=None) -> list:
    """One dict per stance of ``steps.csv`` with the figures of the module text (m, rad, m/s, s).

    ``series`` gives the timeseries' columns (:mod:`sims.timeseries`); by default they are read from the folder's
    ``timeseries.csv``, one foot's columns at a time.
    """
    steps = _read_csv(run_dir / "steps.csv")
    series = series if series is not None else CsvColumns(run_dir / "timeseries.csv")
    t = series.column("t_s")
    phase = series.text_column("phase")
    found = {}
    for side, p in PREFIX.items():
        mine = [(k, step) for k, step in enumerate(steps) if step["foot"] == side]
        if not mine:
            continue
        vx_all = np.nan_to_num(series.column(p + "slip_vx_mps"), nan=0.0)
        vy_all = np.nan_to_num(series.column(p + "slip_vy_mps"), nan=0.0)
        speed_all = np.nan_to_num(series.column(p + "slip_mps"), nan=0.0)
        ratio_all = np.nan_to_num(series.column(p + "friction_ratio"), nan=0.0)
        x, y = series.column(p + "x_m"), series.column(p + "y_m")
        for k, step in mine:
            stance = _stance(step, t, phase, vx_all, vy_all, speed_all, ratio_all, x, y)
            if stance is not None:
                found[k] = stance
    return [found[k] for k in sorted(found)]


def _stance(step, t, phase, vx_all, vy_all, speed_all, ratio_all, x, y):
    touchdown = _float(step["t_touchdown_s"])
    if not math.isfinite(touchdown):
        return None
    liftoff = _float(step["t_liftoff_s"], default=t[-1])
    inside = np.flatnonzero((t >= touchdown - 1e-9) & (t <= liftoff + 1e-9))
    if len(inside) < 2:
        return None
    i0, i1 = inside[0], inside[-1] + 1
    ts, vx, vy, speed, ratio = t[i0:i1], vx_all[i0:i1], vy_all[i0:i1], speed_all[i0:i1], ratio_all[i0:i1]
    dt = np.diff(ts)
    dx = float(np.sum(0.5 * (vx[1:] + vx[:-1]) * dt))
    dy = float(np.sum(0.5 * (vy[1:] + vy[:-1]) * dt))
    peak = int(np.argmax(speed))
    x0, y0, x1, y1 = float(x[i0]), float(y[i0]), float(x[i1 - 1]), float(y[i1 - 1])
    return {
        "step": int(step["step"]),
        "foot": step["foot"],
        "t_touchdown_s": touchdown,
        "t_liftoff_s": liftoff,
        "planned_x_m": _float(step["planned_x_m"]),
        "planned_y_m": _float(step["planned_y_m"]),
        "touchdown_x_m": x0,
        "touchdown_y_m": y0,
        "drift_x_m": x1 - x0,
        "drift_y_m": y1 - y0,
        "slip_kinematic_m": _float(step["slip_m"]),
        "slip_contacts_m": math.hypot(dx, dy),
        "slip_yaw_rad": _float(step["slip_yaw_rad"]),
        "peak_slip_mps": float(speed[peak]),
        "peak_t_s": float(ts[peak]),
        "peak_phase": str(phase[i0 + peak]),
        "near_limit_s": float(np.sum(dt[ratio[1:] > NEAR_LIMIT])),
    }


def write_slip_report(run_dir, name: str | None = None, series=None) -> dict:
    """Write ``slip.md`` and ``plots/slip_top.png`` into ``run_dir`` (a run's folder); returns the figures.

    ``name`` is the run's name in the report's title (default: the folder's); ``series`` as in :func:`stance_slips`.
    """
    run_dir = Path(run_dir)
    if not (run_dir / "steps.csv").exists() or not (run_dir / "timeseries.csv").exists():
        raise OutputDirectoryError(f"{run_dir} is not a run's folder (it has no steps.csv and timeseries.csv)")
    stances = stance_slips(run_dir, series)
    lines = [
        f"# Slip in {name or run_dir.name}",
        "",
        f"{len(stances)} stances. Translation slip from the foot's kinematics (sole-centre drift) and from the "
        "contacts (their slip velocity integrated); yaw slip; the peak slip speed, when and in which phase; the "
        f"time the friction ratio spent above {NEAR_LIMIT} (of the ground's mu).",
        "",
        "| step | foot | kinematic slip (mm) | contact slip (mm) | yaw slip (mrad) | peak speed (mm/s) | at (s) | "
        "phase | above 0.9 mu (ms) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for s in stances:
        lines.append(
            f"| {s['step']} | {s['foot']} | {1000 * s['slip_kinematic_m']:.3f} | {1000 * s['slip_contacts_m']:.3f} | "
            f"{1000 * s['slip_yaw_rad']:.2f} | {1000 * s['peak_slip_mps']:.1f} | {s['peak_t_s']:.3f} | "
            f"{s['peak_phase']} | {1000 * s['near_limit_s']:.0f} |"
        )
    if stances:
        worst = max(stances, key=lambda s: s["slip_kinematic_m"])
        total = sum(s["slip_kinematic_m"] for s in stances)
        gap = max(abs(s["slip_kinematic_m"] - s["slip_contacts_m"]) for s in stances)
        lines += [
            "",
            f"Worst stance: step {worst['step']} ({worst['foot']}), {1000 * worst['slip_kinematic_m']:.3f} mm; "
            f"total {1000 * total:.3f} mm; the two estimates differ by at most {1000 * gap:.3f} mm a stance.",
        ]
    (run_dir / "slip.md").write_text("\n".join(lines) + "\n")
    _plot_top(run_dir / "plots", stances)
    return {"stances": stances}


def _plot_top(folder: Path, stances: list) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(8, 7))
    if stances:
        px = [s["planned_x_m"] for s in stances]
        py = [s["planned_y_m"] for s in stances]
        ax.scatter(px, py, marker="s", facecolors="none", edgecolors="0.5", s=60, label="planned")
        ax.scatter([s["touchdown_x_m"] for s in stances], [s["touchdown_y_m"] for s in stances], marker="x",
                   c="k", label="actual at touchdown")  # fmt: skip
        steps = [math.hypot(b["touchdown_x_m"] - a["touchdown_x_m"], b["touchdown_y_m"] - a["touchdown_y_m"])
                 for a, b in zip(stances, stances[1:])]  # fmt: skip
        mean_step = float(np.mean(steps)) if steps else 0.2
        largest = max(math.hypot(s["drift_x_m"], s["drift_y_m"]) for s in stances)
        gain = (mean_step / 3.0) / largest if largest > 1e-9 else 1.0
        for s in stances:
            ax.annotate(
                "",
                xy=(s["touchdown_x_m"] + gain * s["drift_x_m"], s["touchdown_y_m"] + gain * s["drift_y_m"]),
                xytext=(s["touchdown_x_m"], s["touchdown_y_m"]),
                arrowprops={"arrowstyle": "->", "color": "tab:red"},
            )
        ax.plot([], [], color="tab:red", label=f"slip x {gain:.0f} (largest {1000 * largest:.2f} mm)")
    ax.set(xlabel="x (m)", ylabel="y (m)", title="Footprints, planned and actual, and each stance's slip")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(folder / "slip_top.png", dpi=110)
    plt.close(fig)
