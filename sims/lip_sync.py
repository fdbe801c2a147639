"""``drake-lipm lip-sync``: the 3D LIP's self-synchronization under the (x0, y0)-invariant gait (Razavi §II).

Walks the hybrid 3D LIP (:mod:`drake_lipm.lipm.invariance`) from a start off the synchronized orbit and writes
``lip_sync.json`` (lambda of eq. 9, the fixed point, the closed-form eigenvalues, and per step the half-periods
t_x and t_y, the synchronization measure L and the kinetic energy K) and ``plots/lip_sync.png`` in the style of
the paper's figures: the two half-periods, and |L| on a log scale against the |lambda|^n line, by step number.
"""

from __future__ import annotations

import math
from pathlib import Path

from drake_lipm.errors import ConfigError
from drake_lipm.lipm import invariance as inv
from sims.outputs import check_out_dir, write_directory, write_json


def lip_sync(x0_m: float, y0_m: float, z0_m: float, k0: float, sync_error: float, steps: int, out_dir) -> dict:
    """Walk ``steps`` steps starting with y_dot off its synchronized value by the fraction ``sync_error``."""
    if not 1 <= steps <= 10000:
        raise ConfigError(f"invalid value {steps!r} for --steps: must be in [1, 10000]")
    try:
        gait = inv.InvariantGait(x0_m, y0_m, z0_m)
        lam = inv.lambda_eq9(gait, k0)
        xd, yd = inv.synchronized_velocities(gait, k0)
        # the same kinetic energy, y_dot off by sync_error: L != 0 but K = K0
        yd_start = yd * (1.0 + sync_error)
        if yd_start * yd_start >= 2.0 * k0:
            raise ValueError("--sync-error leaves no kinetic energy for x_dot")
        start = gait.start(math.sqrt(2.0 * k0 - yd_start * yd_start), yd_start)
        history = inv.walk(gait, start, steps)
    except ValueError as err:
        raise ConfigError(f"lip-sync: {err}") from None
    result = {
        "status": "failed" if history.failure else "ok",
        "reason": history.failure,
        "x0_m": x0_m,
        "y0_m": y0_m,
        "z0_m": z0_m,
        "kinetic_energy_jpkg": k0,
        "lambda_eq9": lam,
        "self_synchronizing": abs(lam) < 1.0,
        "fixed_point_alpha_gamma_v": inv.fixed_point(gait, k0).tolist(),
        "eigenvalues_full": list(inv.map_eigenvalues(gait, k0)[0]),
        "eigenvalues_restricted": list(inv.map_eigenvalues(gait, k0)[1]),
        "steps": [
            {"step": n, "t_x_s": tx, "t_y_s": ty, "sync_measure": sm, "kinetic_energy_jpkg": ke, "duration_s": d}
            for n, ((tx, ty), sm, ke, d) in enumerate(
                zip(history.half_periods_s, history.sync_measures, history.kinetic_energies, history.durations_s)
            )
        ],
    }
    out_dir = Path(out_dir)
    check_out_dir(out_dir, "lip_sync.json", "lip-sync output")

    def write(tmp: Path) -> None:
        write_json(tmp / "lip_sync.json", result)
        _plot(tmp / "plots" / "lip_sync.png", result)

    write_directory(out_dir, write)
    return result


def _plot(path: Path, result: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = [s["step"] for s in result["steps"]]
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)

    def times(key):
        return [math.nan if s[key] is None else s[key] for s in result["steps"]]

    axes[0].plot(steps, times("t_x_s"), "bo-", ms=3, label="t_x: x reaches 0 (eq. 8)")
    axes[0].plot(steps, times("t_y_s"), "rs--", ms=3, label="t_y: y_dot reaches 0 (eq. 7)")
    axes[0].set_ylabel("half-period [s]")
    axes[0].legend(fontsize=8)
    sync = [abs(s["sync_measure"]) for s in result["steps"]] or [math.nan]
    lam = abs(result["lambda_eq9"])
    axes[1].semilogy(steps, [max(v, 1e-300) for v in sync], "ko-", ms=3, label="|L| (Definition 7)")
    axes[1].semilogy(
        steps, [sync[0] * lam**n for n in steps], "g:", label=f"|L0| |lambda|^n, lambda = {lam:.4f} (eq. 9)"
    )
    axes[1].set_ylabel("|L| [m^2/s^2]")
    axes[1].set_xlabel("step")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(
        f"3D LIP self-synchronization, (x0, y0) = ({result['x0_m']}, {result['y0_m']}) m, z0 = {result['z0_m']} m"
    )
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
