"""Writers of a run's files: CSV and JSON written atomically (temporary name, then rename), PNG plots."""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

from drake_lipm.errors import DrakeLipmError

STEPS_COLUMNS = (
    "step",
    "foot",
    "t_touchdown_s",
    "t_liftoff_s",
    "planned_x_m",
    "planned_y_m",
    "planned_yaw_rad",
    "touchdown_x_m",
    "touchdown_y_m",
    "touchdown_yaw_rad",
    "slip_m",
    "slip_yaw_rad",
    "max_slip_mps",
    "max_friction_ratio",
)


def _atomic_write(path: Path, write) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as handle:
            write(handle)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class OutputDirectoryError(DrakeLipmError):
    """The output directory is not a directory, or exists and does not hold an earlier output of the command."""


def check_out_dir(out_dir: Path, marker: str, what: str) -> None:
    """Raise OutputDirectoryError unless ``out_dir`` may be (re)written.

    No file may stand on its path, and if it exists it must be empty or hold an earlier ``what`` (its ``marker``
    file): a command never deletes a folder of the user's.
    """
    for folder in [out_dir, *out_dir.parents]:
        if folder.exists() and not folder.is_dir():
            raise OutputDirectoryError(f"output directory {out_dir}: {folder} exists and is not a directory")
        if folder.exists():
            break
    if out_dir.exists() and any(out_dir.iterdir()) and not (out_dir / marker).exists():
        raise OutputDirectoryError(f"output directory {out_dir} exists and does not hold a drake-lipm {what}")


@contextlib.contextmanager
def output_directory(out_dir: Path):
    """A temporary sibling directory to write into; on leaving, it takes ``out_dir``'s place (replacing it).

    A crash or an exception leaves no partial ``out_dir``: the temporary directory is removed.
    """
    import shutil

    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}.tmp-"))
    try:
        yield tmp
        if out_dir.exists():
            shutil.rmtree(out_dir)
        tmp.rename(out_dir)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_directory(out_dir: Path, write) -> None:
    """Call ``write(tmp)`` in an :func:`output_directory` of ``out_dir``."""
    with output_directory(out_dir) as tmp:
        write(tmp)


def csv_cell(value):
    """A CSV cell: ``None``, ``""`` and NaN empty, a float to 9 significant digits."""
    if value is None or value == "":
        return ""
    if isinstance(value, float):
        return "" if math.isnan(value) else f"{value:.9g}"
    return value


def write_csv(path: Path, columns, rows) -> None:
    """Write a CSV with a header; ``None``, ``""`` and NaN become empty cells."""

    def write(handle):
        writer = csv.writer(handle)
        writer.writerow(columns)
        for row in rows:
            writer.writerow([csv_cell(v) for v in row])

    _atomic_write(path, write)


def _json_default(value):
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serializable: {type(value).__name__}")


def write_json(path: Path, data: dict) -> None:
    """Write a JSON object (NaN becomes null)."""

    def clean(value):
        if isinstance(value, float) and not math.isfinite(value):
            return None
        if isinstance(value, dict):
            return {k: clean(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [clean(v) for v in value]
        return value

    _atomic_write(path, lambda h: json.dump(clean(data), h, indent=2, default=_json_default))


PLOT_MAX_SAMPLES = 20000
"""A timeseries plot draws at most this many samples a curve: every k-th tick of a longer run (the CSV has all)."""


def plot_columns(series):
    """``col(name)``: a column of ``series`` (:mod:`sims.timeseries`) thinned to :data:`PLOT_MAX_SAMPLES`."""
    stride = max(1, math.ceil(len(series) / PLOT_MAX_SAMPLES))

    def col(name):
        return np.ascontiguousarray(series.column(name)[::stride])

    return col, stride


def write_plots(out_dir: Path, series, footsteps_rows, robot) -> list[Path]:
    """Top view (CoM path, ZMP, planned and actual footprints), CoM/ZMP/reference versus time, per-stance slip.

    ``series`` is the run's timeseries (:mod:`sims.timeseries`); see :data:`PLOT_MAX_SAMPLES`.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    plots = out_dir / "plots"
    plots.mkdir(exist_ok=True)
    col, _ = plot_columns(series)
    t = col("t_s")
    written = []
    corners = robot.sole_corners_m()

    def footprint(ax, x, y, yaw, **style):
        c, s = math.cos(yaw), math.sin(yaw)
        pts = [(x + c * px - s * py, y + s * px + c * py) for px, py in corners]
        ax.add_patch(Polygon(pts, closed=True, fill=False, **style))

    fig, ax = plt.subplots(figsize=(7, 7))
    ax.plot(col("com_x_m"), col("com_y_m"), "b-", lw=1.2, label="CoM")
    ax.plot(col("com_ref_x_m"), col("com_ref_y_m"), "c--", lw=0.8, label="CoM reference")
    ax.plot(col("zmp_x_m"), col("zmp_y_m"), "r.", ms=1, alpha=0.4, label="ZMP (measured)")
    ax.plot(col("zmp_ref_x_m"), col("zmp_ref_y_m"), "m-", lw=0.6, alpha=0.6, label="ZMP reference")
    for r in footsteps_rows:
        footprint(ax, r["planned_x_m"], r["planned_y_m"], r["planned_yaw_rad"], ec="0.6", ls="--", lw=0.8)
        if r.get("touchdown_x_m") not in (None, ""):
            footprint(ax, r["touchdown_x_m"], r["touchdown_y_m"], r["touchdown_yaw_rad"], ec="k", lw=1.0)
    for side, style in (("lf_", "g"), ("rf_", "orange")):
        ax.plot(col(side + "x_m"), col(side + "y_m"), color=style, lw=0.5, alpha=0.5)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("Top view: CoM, ZMP and footprints (dashed: planned, solid: actual)")
    ax.legend(loc="best", fontsize=8)
    ax.grid(True, alpha=0.3)
    path = plots / "top_view.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)

    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    for ax, axis in zip(axes[:2], ("x", "y")):
        ax.plot(t, col(f"com_{axis}_m"), "b-", label=f"CoM {axis}")
        ax.plot(t, col(f"com_ref_{axis}_m"), "c--", label=f"CoM ref {axis}")
        ax.plot(t, col(f"zmp_{axis}_m"), "r-", lw=0.5, alpha=0.7, label=f"ZMP {axis}")
        ax.plot(t, col(f"zmp_ref_{axis}_m"), "m--", lw=0.8, label=f"ZMP ref {axis}")
        ax.set_ylabel(f"{axis} [m]")
        ax.legend(loc="best", fontsize=7, ncol=4)
        ax.grid(True, alpha=0.3)
    axes[2].plot(t, col("com_z_m"), "b-", label="CoM z")
    axes[2].axhline(robot.nominal_com_height_m, color="k", ls=":", label="nominal")
    axes[2].set_ylabel("z [m]")
    axes[2].set_xlabel("t [s]")
    axes[2].legend(loc="best", fontsize=7)
    axes[2].grid(True, alpha=0.3)
    fig.suptitle("CoM, ZMP and references versus time")
    path = plots / "com_zmp_time.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    written.append(path)
    if footsteps_rows:
        written.append(_write_step_plot(plots, footsteps_rows, plt))
    return written


def _write_step_plot(plots: Path, footsteps_rows, plt) -> Path:
    """``steps.png``: per stance (steps.csv) the slip, the yaw slip and the largest friction ratio."""

    def values(name, scale=1.0):
        return np.array([np.nan if r[name] in ("", None) else scale * float(r[name]) for r in footsteps_rows])

    steps = np.array([int(r["step"]) for r in footsteps_rows])
    colors = ["tab:green" if r["foot"] == "left" else "tab:orange" for r in footsteps_rows]
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    panels = (
        (values("slip_m", 1e3), "slip [mm]", None),
        (values("slip_yaw_rad", 1e3), "yaw slip [mrad]", None),
        (values("max_friction_ratio"), "friction ratio (max)", 1.0),
    )
    for ax, (data, label, limit) in zip(axes, panels):
        ax.bar(steps, np.nan_to_num(np.abs(data)), color=colors)
        if limit is not None:
            ax.axhline(limit, color="r", ls="--", lw=0.8, label="sliding (ft = mu fn)")
            ax.legend(loc="best", fontsize=7)
        ax.set_ylabel(label)
        ax.grid(True, axis="y", alpha=0.3)
    axes[2].set_xlabel("stance (steps.csv step; green left, orange right)")
    fig.suptitle("Per stance: slip of the sole centre, yaw slip, largest foot-level friction ratio")
    path = plots / "steps.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def write_stepping_plots(out_dir: Path, series) -> list[Path]:
    """Meltran V's figures (Kajita, Matsumoto and Saigo, Figs. 8, 9 and 11) from the timeseries.

    ``stepping_lateral.png`` (Figs. 8 and 9): the feet's lateral positions and velocities relative to
    the body centre (the CoM), the supporting foot drawn thick (in double support the thick line
    runs between the feet), the roll moment of the support foot about its sole centre from the
    measured contact forces, and the orbital energy about the support foot (eq. 26) with E_ref
    (eq. 27). ``stepping_sagittal.png`` (Fig. 11): the same along the heading, with the pitch
    moment. Dotted vertical lines: the support changes. Axes are those of the base heading.
    """
    import matplotlib

    matplotlib.use("Agg")

    col, stride = plot_columns(series)
    t = col("t_s")
    if len(t) < 3:
        return []
    phase = series.text_column("phase")[::stride]
    yaw = col("base_yaw_rad")
    c, s = np.cos(yaw), np.sin(yaw)

    def local(x, y):  # world -> heading frame (forward, left)
        return c * x + s * y, -s * x + c * y

    com = local(col("com_x_m"), col("com_y_m"))
    com_v = local(col("com_vx_mps"), col("com_vy_mps"))
    zmp = local(col("zmp_x_m"), col("zmp_y_m"))
    feet = {p: local(col(p + "x_m"), col(p + "y_m")) for p in ("lf_", "rf_")}
    feet_v = {p: (np.gradient(feet[p][0], t), np.gradient(feet[p][1], t)) for p in feet}
    on_left = phase == "ss_left"
    on_right = phase == "ss_right"
    changes = t[1:][phase[1:] != phase[:-1]]
    written = []
    plots = out_dir / "plots"
    plots.mkdir(exist_ok=True)
    for axis, name, moment in ((1, "lateral", "roll"), (0, "sagittal", "pitch")):
        rel = {p: feet[p][axis] - com[axis] for p in feet}
        rel_v = {p: feet_v[p][axis] - com_v[axis] for p in feet}
        support = np.where(on_left, rel["lf_"], np.where(on_right, rel["rf_"], 0.5 * (rel["lf_"] + rel["rf_"])))
        support_v = np.where(on_left, rel_v["lf_"], np.where(on_right, rel_v["rf_"], -com_v[axis]))
        foot_axis = np.where(on_left, feet["lf_"][axis], feet["rf_"][axis])
        fn = np.where(on_left, col("lf_fn_N"), col("rf_fn_N"))
        offset = zmp[axis] - foot_axis
        # moment about the sole centre of the vertical reaction: roll M_x = f_n dy, pitch M_y = -f_n dx
        m = fn * offset if axis == 1 else -fn * offset
        alone = (on_left & (col("rf_contact") < 0.5)) | (on_right & (col("lf_contact") < 0.5))
        m = np.where(alone, m, np.nan)  # the measured CoP is the support foot's once the other is off
        energy = (col("energy_y"), col("energy_ref_y")) if axis == 1 else None
        path = _stepping_figure(plots, name, axis, moment, t, changes, (rel, rel_v, support, support_v, m), energy)
        written.append(path)
    return written


def _stepping_figure(plots: Path, name: str, axis: int, moment: str, t, changes, curves, energy) -> Path:
    """One of Meltran V's figures: the feet relative to the body, their speeds, the moment, (the energy)."""
    import matplotlib.pyplot as plt

    rel, rel_v, support, support_v, m = curves
    n_panels = 4 if axis == 1 else 3
    fig, axes = plt.subplots(n_panels, 1, figsize=(9, 2.3 * n_panels), sharex=True)
    label = "y" if axis == 1 else "x"
    axes[0].plot(t, rel["rf_"], "k-", lw=0.6, label="right foot")
    axes[0].plot(t, rel["lf_"], "k--", lw=0.6, label="left foot")
    axes[0].plot(t, support, "b-", lw=2.0, label="support")
    axes[0].set_ylabel(f"foot {label} - body [m]")
    axes[1].plot(t, rel_v["rf_"], "k-", lw=0.6, label="right foot")
    axes[1].plot(t, rel_v["lf_"], "k--", lw=0.6, label="left foot")
    axes[1].plot(t, support_v, "b-", lw=2.0, label="support (= -body speed)")
    axes[1].set_ylabel(f"foot v{label} - body [m/s]")
    axes[2].plot(t, m, "r-", lw=0.8)
    axes[2].set_ylabel(f"{moment} moment [N m]")
    if axis == 1:
        axes[3].plot(t, energy[0], "b-", lw=1.0, label="E about the support foot (eq. 26)")
        axes[3].plot(t, energy[1], "k:", lw=1.0, label="E_ref (eq. 27)")
        axes[3].set_ylabel("E [J/kg]")
    for ax in axes:
        for tc in changes:
            ax.axvline(tc, color="0.6", ls=":", lw=0.6)
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(loc="upper right", fontsize=7, ncol=3)
    axes[-1].set_xlabel("t [s]")
    figure = "Figs. 8 and 9" if axis == 1 else "Fig. 11"
    fig.suptitle(f"{name.capitalize()} motion relative to the body centre (Meltran V paper, {figure})")
    fig.tight_layout()
    path = plots / f"stepping_{name}.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
