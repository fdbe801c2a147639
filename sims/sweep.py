"""``drake-lipm sweep SCENARIO --grid KEY=...``: many runs of one scenario over a grid, on a Dask cluster.

The grid is the product of the ``--grid`` axes, each ``KEY=START:STOP:STEP`` (STOP included when it falls on a
step) or ``KEY=v1,v2,...``; ``KEY1+KEY2=...`` ties two keys to the same values (``ground.mu+controller.mu``:
the controller told the ground's friction). Every grid point is validated (the whole configuration resolved, as
a run would) before anything starts: one bad value is a :class:`~drake_lipm.errors.ConfigError` and nothing is
written.

The runs go to a Dask ``distributed`` cluster: a ``LocalCluster`` of ``jobs`` worker processes (one thread
each) by default, or the scheduler at ``scheduler`` (``dask scheduler`` and ``dask worker`` on the machines, the
project installed on each and ``--out`` on a filesystem they share). Each run is a normal run directory under
``OUT/runs/`` (named by its index and grid values); a run whose ``summary.json`` exists is not redone, so a
sweep that stopped resumes where it was. A run that falls or fails is a row with its status and reason; an
error in a worker (an exception a run should not raise) is a row with status ``error``.

``OUT/sweep.csv`` has one row per grid point: ``index``, the grid keys, ``status``, ``reason``, ``run_dir`` and
the summary's figures (:data:`FIGURES`). ``OUT/plots/sweep.png`` shows the status and the max slip over a 1-D
grid (a line) or a 2-D grid (heatmaps); a grid of more axes gets the table only.
"""

from __future__ import annotations

import itertools
import json
import math
import re
import sys
import time
from pathlib import Path

from drake_lipm.errors import ConfigError
from sims.outputs import OutputDirectoryError, write_csv

FIGURES = (
    "steps_completed", "steps_planned", "max_slip_m", "total_slip_m", "max_slip_yaw_rad", "max_friction_ratio",
    "mean_speed_mps", "closure_error_m", "heading_error_rad", "qp_failures", "realtime_factor", "wall_time_s",
)  # fmt: skip
"""The summary figures each row of sweep.csv carries (docs/outputs.md)."""
MAX_POINTS = 10_000


def parse_grid(text: str) -> tuple:
    """(key, values) of one ``--grid`` axis; ConfigError for a malformed one."""
    if "=" not in text:
        raise ConfigError(f"--grid expects KEY=START:STOP:STEP or KEY=v1,v2,..., got {text!r}")
    key, raw = (part.strip() for part in text.split("=", 1))
    if raw.count(":") == 2:
        try:
            start, stop, step = (float(v) for v in raw.split(":"))
        except ValueError:
            raise ConfigError(f"--grid {key}: START:STOP:STEP must be numbers, got {raw!r}", key=key) from None
        if not step > 0.0 or stop < start:
            raise ConfigError(f"--grid {key}: needs STEP > 0 and STOP >= START, got {raw!r}", key=key)
        count = int(math.floor((stop - start) / step + 1e-9)) + 1
        if count > MAX_POINTS:
            raise ConfigError(f"--grid {key}: {count} values, more than {MAX_POINTS}", key=key)
        values = [round(start + i * step, 12) for i in range(count)]
    else:
        import yaml

        values = [yaml.safe_load(v) if v.strip() else None for v in raw.split(",")]
    if not values:
        raise ConfigError(f"--grid {key}: no values", key=key)
    return key, values


def grid_points(grids: list) -> tuple:
    """(keys, points): the product of the axes, each point a tuple of values in ``keys`` order."""
    axes = [parse_grid(g) for g in grids]
    keys = [k for k, _ in axes]
    if len(set(keys)) != len(keys):
        raise ConfigError(f"--grid names a key twice: {', '.join(keys)}")
    points = list(itertools.product(*(v for _, v in axes)))
    if len(points) > MAX_POINTS:
        raise ConfigError(f"the grid has {len(points)} points, more than {MAX_POINTS}")
    return keys, points


def _run_name(index: int, keys: list, point: tuple) -> str:
    parts = [f"{k.split('+')[0].split('.')[-1]}={v}" for k, v in zip(keys, point)]
    return re.sub(r"[^A-Za-z0-9_.=+-]", "_", f"{index:04d}_" + "_".join(parts))


def _overrides(keys: list, point: tuple, sets: list) -> list:
    """``--set`` overrides of one grid point; an axis ``A+B`` gives both keys its value."""
    out = list(sets)
    for axis, value in zip(keys, point):
        for key in axis.split("+"):
            out.append(f"{key}={json.dumps(value) if isinstance(value, str) else value}")
    return out


def run_one(scenario: str, robot: str, run_dir: str, overrides: list) -> dict:
    """One run in a worker: its summary's status, reason and figures (never raises)."""
    import warnings

    from drake_lipm.errors import DrakeLipmError, DrakeLipmWarning
    from sims.run import run_scenario

    try:
        with warnings.catch_warnings():  # a run's warnings are in its summary (plan_friction_demand, ...)
            warnings.simplefilter("ignore", DrakeLipmWarning)
            summary = run_scenario(scenario, robot, run_dir, overrides, quiet=True).summary
    except DrakeLipmError as err:
        return {"status": "failed", "reason": str(err)}
    except Exception as err:  # noqa: BLE001 - a worker reports every error as a row, it does not crash the sweep
        return {
            "status": "error",
            "reason": f"{type(err).__name__}: {str(err).strip().splitlines()[0] if str(err).strip() else ''}",
        }
    return _row_figures(summary)


def _row_figures(summary: dict) -> dict:
    out = {"status": summary.get("status", ""), "reason": summary.get("reason", "")}
    for key in FIGURES:
        out[key] = summary.get(key)
    return out


class _Progress:
    """Runs done, failed and remaining, with an ETA, on stderr (one line a run; a bar on a terminal)."""

    def __init__(self, total: int, quiet: bool):
        self.total, self.quiet, self.done, self.failed = total, quiet, 0, 0
        self.start = time.perf_counter()
        self.tty = sys.stderr.isatty()

    def update(self, status: str, resumed: bool = False) -> None:
        self.done += 1
        self.failed += int(status != "ok")
        if self.quiet:
            return
        left = self.total - self.done
        elapsed = time.perf_counter() - self.start
        eta = elapsed / max(1, self.done) * left if not resumed else 0.0
        width = 30
        filled = int(width * self.done / max(1, self.total))
        line = (
            f"[sweep] [{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} done, {self.failed} not ok, "
            f"{left} left, ETA {int(eta // 60)}m{int(eta % 60):02d}s"
        )
        print(("\r" + line) if self.tty else line, end="" if self.tty else "\n", file=sys.stderr, flush=True)
        if self.tty and left == 0:
            print(file=sys.stderr)


def sweep(
    scenario: str,
    robot: str,
    grids: list,
    out_dir,
    sets=(),
    jobs: int = 1,
    scheduler: str | None = None,
    quiet: bool = False,
) -> dict:
    """Run the grid (module text); returns {"rows", "keys", "points", "out_dir", "ran", "resumed"}.

    ConfigError before any run for a bad grid or configuration value.
    """
    from drake_lipm.robot.description import load_robot
    from sims.scenarios import load_scenario, resolve_config

    if not grids:
        raise ConfigError("sweep needs at least one --grid KEY=...")
    if jobs < 1:
        raise ConfigError(f"invalid value {jobs!r} for --jobs: must be >= 1")
    keys, points = grid_points(grids)
    spec = load_scenario(scenario)
    if spec.runner != "walk":
        raise ConfigError(f"scenario {scenario} is not a walk: sweep runs walking scenarios")
    robot_name = load_robot(robot).name
    for point in points:  # every grid point resolves, or nothing starts
        resolve_config(spec, robot_name, _overrides(keys, point, sets))
    out_dir = Path(out_dir)
    if out_dir.exists() and (not out_dir.is_dir() or (any(out_dir.iterdir()) and not (out_dir / "runs").is_dir())):
        raise OutputDirectoryError(f"{out_dir} exists and is not a sweep's folder: choose another --out")
    runs = out_dir / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    rows, pending = [None] * len(points), []
    run_dirs = [runs / _run_name(i, keys, point) for i, point in enumerate(points)]
    progress = _Progress(len(points), quiet)
    for i, (point, run_dir) in enumerate(zip(points, run_dirs)):
        summary = run_dir / "summary.json"
        if summary.exists():  # resumed: this run is done
            rows[i] = _row_figures(json.loads(summary.read_text()))
            progress.update(rows[i]["status"], resumed=True)
        else:
            pending.append((i, point, run_dir))
    if pending:
        _run_on_cluster(scenario, robot, keys, sets, pending, rows, progress, jobs, scheduler)
    table = []
    for i, (point, row, run_dir) in enumerate(zip(points, rows, run_dirs)):
        table.append(
            [i, *point, row["status"], row["reason"], str(run_dir.relative_to(out_dir))] + [row.get(k) for k in FIGURES]
        )
    columns = ["index", *keys, "status", "reason", "run_dir", *FIGURES]
    write_csv(out_dir / "sweep.csv", columns, table)
    _plot(out_dir / "plots", keys, points, rows)
    return {"rows": rows, "keys": keys, "points": points, "out_dir": out_dir, "ran": len(pending),
            "resumed": len(points) - len(pending)}  # fmt: skip


def _run_on_cluster(scenario, robot, keys, sets, pending, rows, progress, jobs, scheduler) -> None:
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler:
        client = Client(scheduler)
    else:
        cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    try:
        futures = {}
        for i, point, run_dir in pending:
            future = client.submit(run_one, scenario, robot, str(run_dir), _overrides(keys, point, sets), pure=False)
            futures[future] = i
        for future in as_completed(futures):
            i = futures[future]
            try:
                rows[i] = future.result()
            except Exception as err:  # noqa: BLE001 - a lost worker is a row too
                rows[i] = {"status": "error", "reason": f"{type(err).__name__}: {err}"}
            progress.update(rows[i]["status"])
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _plot(folder: Path, keys: list, points: list, rows: list) -> None:
    if len(keys) > 2:
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    folder.mkdir(parents=True, exist_ok=True)
    ok = [r["status"] == "ok" for r in rows]
    slip = [1000.0 * r["max_slip_m"] if isinstance(r.get("max_slip_m"), (int, float)) else np.nan for r in rows]
    if len(keys) == 1:
        x = [p[0] for p in points]
        fig, ax = plt.subplots(figsize=(8, 4.5))
        ax.plot(x, slip, "-", color="0.6")
        ax.scatter([v for v, g in zip(x, ok) if g], [s for s, g in zip(slip, ok) if g], c="tab:green", label="ok")
        bad = [(v, s if s == s else 0.0) for v, s, g in zip(x, slip, ok) if not g]
        if bad:
            ax.scatter(*zip(*bad), c="tab:red", marker="x", s=60, label="fell or failed")
        ax.set(xlabel=keys[0], ylabel="max slip per stance (mm)", title="sweep: max slip and status")
        finite = [v for v in slip if v == v and v > 0.0]
        if finite and max(finite) > 100.0 * min(finite):  # decades apart: a log scale shows both ends
            ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
        ax.legend()
    else:
        xs = sorted({p[0] for p in points}, key=lambda v: (str(type(v)), v))
        ys = sorted({p[1] for p in points}, key=lambda v: (str(type(v)), v))
        grid_slip = np.full((len(ys), len(xs)), np.nan)
        grid_ok = np.zeros((len(ys), len(xs)))
        for p, s, g in zip(points, slip, ok):
            grid_slip[ys.index(p[1]), xs.index(p[0])] = s
            grid_ok[ys.index(p[1]), xs.index(p[0])] = 1.0 if g else 0.0
        fig, axes = plt.subplots(1, 2, figsize=(12, 4.8))
        for ax, data, title, cmap in (
            (axes[0], grid_ok, "status (1 ok, 0 fell or failed)", "RdYlGn"),
            (axes[1], grid_slip, "max slip per stance (mm)", "viridis"),
        ):
            image = ax.imshow(data, origin="lower", aspect="auto", cmap=cmap)
            ax.set_xticks(range(len(xs)), [str(v) for v in xs], rotation=45)
            ax.set_yticks(range(len(ys)), [str(v) for v in ys])
            ax.set(xlabel=keys[0], ylabel=keys[1], title=title)
            fig.colorbar(image, ax=ax)
    fig.tight_layout()
    fig.savefig(folder / "sweep.png", dpi=110)
    plt.close(fig)
