"""The exact LIPM CoM for a ZMP that is piecewise linear in time (pure numpy).

Per horizontal axis the LIPM is c'' = w^2 (c - p) with w = 1 / T_c (Kajita 2001 eqs. 12-13 with the
input written through the ZMP p). Split it into the divergent component xi = c + c'/w, with
xi' = w (xi - p), and the CoM, with c' = -w (c - xi). The only bounded solution takes xi from
the future ZMP (integrated backward from the final rest, where xi = p), and c is then integrated
forward from its measured start; both recursions are contracting, so neither amplifies rounding
(a forward integration of the (c, c') pair would grow as exp(w t)).

On each sample interval [t_k, t_k + h] with slope s_k of p, exactly:
    xi(t) = p(t) + s_k / w + C_k exp(-w (t_k+1 - t)),       C_k = xi_k+1 - p_k+1 - s_k / w
    c(t)  = p(t) + C_k / 2 exp(-w (t_k+1 - t)) + D_k exp(-w (t - t_k))
so the CoM's implied ZMP c - c''/w^2 equals p exactly at every instant: the plan is consistent by
construction (docs/drake-notes.md: check any CoM plan by the ZMP it implies).
"""

from __future__ import annotations

import math

import numpy as np

_CHUNK = 512  # chunked recursions keep a^k within double range for any length


def _backward(a: float, b: np.ndarray, last: np.ndarray) -> np.ndarray:
    """e_k = a e_k+1 + b_k for k = n-1..0 with e_n = last; returns e_0..e_n. b: (n, d)."""
    n = b.shape[0]
    e = np.empty((n + 1,) + b.shape[1:])
    e[n] = last
    end = n
    while end > 0:
        start = max(0, end - _CHUNK)
        m = end - start
        powers = a ** np.arange(m, dtype=float)  # a^0 .. a^(m-1) for j = start..end-1
        weighted = b[start:end] * powers[:, None]
        tail = np.cumsum(weighted[::-1], axis=0)[::-1]  # sum_{j >= k} a^(j-start) b_j
        e[start:end] = tail / powers[:, None] + (a ** (m - np.arange(m, dtype=float)))[:, None] * e[end]
        end = start
    return e


def _forward(a: float, g: np.ndarray, first: np.ndarray) -> np.ndarray:
    """c_k+1 = a c_k + g_k for k = 0..n-1 with c_0 = first; returns c_0..c_n. g: (n, d)."""
    n = g.shape[0]
    c = np.empty((n + 1,) + g.shape[1:])
    c[0] = first
    start = 0
    while start < n:
        end = min(n, start + _CHUNK)
        m = end - start
        k = np.arange(1, m + 1, dtype=float)
        inv = a ** (-np.arange(m, dtype=float))  # a^-(j-start)
        # c_{start+i} = a^i c_start + sum_{j<i} a^(i-1-j) g_{start+j}
        acc = np.cumsum(g[start:end] * inv[:, None], axis=0)
        c[start + 1 : end + 1] = (a**k)[:, None] * c[start] + (a ** (k - 1.0))[:, None] * acc
        start = end
    return c


def lipm_from_zmp(zmp: np.ndarray, dt_s: float, tc_s: float, com_start: np.ndarray, final_dcm_offset=None):
    """CoM position, velocity and acceleration on the ZMP's sample grid.

    Args:
        zmp: (n + 1, d) ZMP samples at t_k = k dt, linear in between; the last sample is held
            forever after (final rest).
        dt_s: sample spacing.
        tc_s: T_c = sqrt(z_c / g).
        com_start: (d,) CoM at t_0.
        final_dcm_offset: (d,) xi - p at the last sample, when the ZMP goes on beyond it (a plan's window whose
            continuation is known): the backward recursion starts there instead of at rest (0).

    Returns:
        (c, c_dot, c_ddot, xi), each (n + 1, d); c_ddot = (c - zmp) / T_c^2 exactly.
    """
    p = np.asarray(zmp, dtype=float)
    w = 1.0 / tc_s
    a = math.exp(-w * dt_s)
    slope = np.diff(p, axis=0) / dt_s
    last = np.zeros(p.shape[1]) if final_dcm_offset is None else np.asarray(final_dcm_offset, dtype=float)
    e = _backward(a, (1.0 - a) * slope / w, last)  # e = xi - p
    xi = p + e
    cap_c = e[1:] - slope / w  # C_k
    g = p[1:] - a * p[:-1] + cap_c * 0.5 * (1.0 - a * a)
    c = _forward(a, g, np.asarray(com_start, dtype=float))
    cdot = w * (xi - c)
    cddot = w * w * (c - p)
    return c, cdot, cddot, xi


def dcm_start_offset(zmp: np.ndarray, dt_s: float, tc_s: float) -> np.ndarray:
    """xi_0 - p_0: how far the bounded solution's divergent component starts from the first ZMP sample."""
    p = np.asarray(zmp, dtype=float)
    w = 1.0 / tc_s
    a = math.exp(-w * dt_s)
    slope = np.diff(p, axis=0) / dt_s
    return _backward(a, (1.0 - a) * slope / w, np.zeros(p.shape[1]))[0]
