"""Muscle model: square-pulse stimulus, calcium kinetics, Hill CE-SE force (docs/model.md §3).

The calcium kinetics (Ca, CaF) of a muscle depend only on its stimulus, never on the body's
motion. So they are integrated *before* the mechanics, exactly, with the integrator restarted at
every stimulus switch (:class:`CalciumTable`), and handed to the chain as a C^1 function of time
(cubic Hermite interpolation of CaF and dCaF/dt). The mechanical integrator therefore never meets
the stimulus discontinuity (CaF is continuous with a continuous first derivative).

Units: muscle lengths in mm, velocities in mm/s, stresses in mN/mm^2 (= kPa), as in §3.3.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from .params import ModelParams

Array = NDArray[np.float64]


# ---- §3.1 stimulus --------------------------------------------------------------------------------

def stimulus_phase_lag(s_joint_m: Array, p: ModelParams) -> Array:
    """Phase lag (in cycles) of the activation wave at joints s_j: (s_j - s_a)/lambda_act."""
    return (np.asarray(s_joint_m) - p.s_active_L * p.length_m) / (p.lambda_act_L * p.length_m)


def stimulus(t_s: float | Array, lag_cycles: Array, p: ModelParams) -> Array:
    """Binary stimulus u = [frac(f t - lag) < duty] (§3.1); add 0.5 to ``lag`` for the right side."""
    phase = p.freq_Hz * np.asarray(t_s) - lag_cycles
    return (np.mod(phase, 1.0) < p.stimulus_duty).astype(float)


# ---- §3.2 calcium kinetics ------------------------------------------------------------------------

def calcium_rhs(ca: Array, caf: Array, u: Array | float, p: ModelParams) -> tuple[Array, Array]:
    """d(Ca)/dt and d(CaF)/dt in 1/s (§3.2, set P1 rates)."""
    bind = (p.k3_per_s * ca - p.k4_per_s * caf) * (1.0 - caf)
    dcaf = bind
    dca = (-bind + u * p.k1_per_s * (p.ca_C - ca - caf)
           + (1.0 - u) * p.k2_per_s * ca * (p.ca_C - p.ca_S - ca - caf))
    return dca, dcaf


def _integrate_pieces(y0: Array, pieces: list[tuple[float, float, float, Array]],
                      p: ModelParams, t_grid: Array,
                      rtol: float = 1e-9, atol: float = 1e-12) -> tuple[Array, Array]:
    """Integrate K independent muscles over smooth pieces (t0, t1, u, mask) in *time*.

    Returns (Ca, CaF) sampled at ``t_grid`` (shape (K, len(t_grid))). ``mask`` selects the muscles
    that are running in that piece (the others stay at rest).
    """
    K = y0.size // 2
    out_ca = np.zeros((K, t_grid.size))
    out_caf = np.zeros((K, t_grid.size))
    y = y0.copy()
    for t0, t1, u, mask in pieces:
        def rhs(_t: float, yy: Array, u: float = u, mask: Array = mask) -> Array:
            dca, dcaf = calcium_rhs(yy[:K], yy[K:], u, p)
            return np.concatenate([dca * mask, dcaf * mask])
        sel = (t_grid >= t0) & (t_grid <= t1)
        if t1 > t0:
            sol = solve_ivp(rhs, (t0, t1), y, method="DOP853", rtol=rtol, atol=atol,
                            dense_output=True)
            if not sol.success:  # pragma: no cover - smooth 2-state problem
                raise RuntimeError(f"calcium kinetics failed: {sol.message}")
            if sel.any():
                vals = sol.sol(t_grid[sel])
                out_ca[:, sel], out_caf[:, sel] = vals[:K], vals[K:]
            y = sol.y[:, -1]
        elif sel.any():
            out_ca[:, sel], out_caf[:, sel] = y[:K, None], y[K:, None]
    return out_ca, out_caf


def table_position(x: Array, n_tab: Array | int, n_per_cycle: int, row0: Array,
                   ) -> tuple[Array, Array]:
    """Flat interval index and local coordinate (0..1) in a :class:`CalciumTable`'s
    coefficients for local phase coordinates ``x`` (phase x ``n_per_cycle``; any shape).

    Beyond the ``n_tab`` tabulated intervals the phase wraps into the last (periodic) cycle;
    before the start (x < 0) a muscle is at rest and reads its class's all-zero interval
    ``n_tab``. ``row0`` is the flat offset of each muscle's class (broadcastable); ``n_tab``
    may be an array too (several tables stacked, :class:`eelpipe.model.chain.ChainEnsemble`)."""
    past = x >= n_tab
    if past.any():                                               # periodic orbit afterwards
        x = np.where(past, n_tab - n_per_cycle + np.mod(x - n_tab, n_per_cycle), x)
    i = np.floor(x)
    tt = x - i
    idx = i.astype(np.int64)
    rest = x < 0.0
    if rest.any():
        idx = np.where(rest, np.asarray(n_tab).astype(np.int64), idx)
    return idx + row0, tt


class CalciumTable:
    """CaF(t) for a set of muscles, as a C^1 function; with ``p.calcium_start = 'rest'`` they all
    start at rest at t = 0, with ``'periodic'`` (the default) every muscle reads its periodic orbit
    from t = 0 (its phase moved on by the :attr:`n_transient_cycles` of the table).

    Every muscle sees the same periodic stimulus shifted by its phase lag ``lag`` (cycles). A
    muscle whose stimulus is off at t = 0 stays at rest until its first onset, so all such muscles
    share one trajectory shifted in time; muscles whose stimulus is on at t = 0 start part-way
    through a pulse and get their own trajectory for the first cycles. After a few transient
    cycles (at most ``max_transient_cycles``) every muscle is on the common periodic orbit
    (checked to ``tol``).

    The table holds CaF and dCaF/dt on a uniform grid of the local phase, ``n_per_cycle`` points
    per cycle; :meth:`caf` interpolates with cubic Hermite polynomials.
    """

    def __init__(self, lag_cycles: Array, p: ModelParams, n_per_cycle: int = 2000,
                 max_transient_cycles: int = 40, tol: float = 1e-10) -> None:
        lag = np.asarray(lag_cycles, dtype=float)
        f, duty = p.freq_Hz, p.stimulus_duty
        T = 1.0 / f
        self.f, self.n_per_cycle = f, n_per_cycle
        theta = np.mod(-lag, 1.0)                     # stimulus phase at t = 0
        on_at_start = theta < duty - 1e-12
        # local phase sigma = f t + offset; each muscle starts at rest at sigma0 = theta (on at
        # start) or waits at rest until its first onset at sigma = 0 (class 0)
        self.offset = np.where(on_at_start, np.mod(-lag, 1.0), np.mod(-lag, 1.0) - 1.0)
        starts, cls = np.unique(np.where(on_at_start, theta, 0.0), return_inverse=True)
        self.cls = cls.reshape(-1)
        K = starts.size
        # find the number of transient cycles: integrate class 0 cycle by cycle until periodic
        dsig = 1.0 / n_per_cycle
        grid1 = np.arange(n_per_cycle + 1) * dsig       # one cycle, both ends
        pieces_per_cycle = [(0.0, duty * T, 1.0), (duty * T, T, 0.0)]
        ones = np.ones(K)
        # first cycle: staggered starts inside the first pulse
        first: list[tuple[float, float, float, Array]] = []
        bounds = [*list(starts * T), duty * T]
        for k in range(K):
            mask = (starts <= starts[k] + 1e-15).astype(float)
            first.append((bounds[k], bounds[k + 1], 1.0, mask))
        first.append((duty * T, T, 0.0, ones))
        y = np.zeros(2 * K)
        ca_cycles, caf_cycles = [], []
        t_grid = grid1 * T
        pieces = first
        for cycle in range(max_transient_cycles):
            ca, caf = _integrate_pieces(y, pieces, p, t_grid)
            ca_cycles.append(ca[:, :-1])
            caf_cycles.append(caf[:, :-1])
            y_next = np.concatenate([ca[:, -1], caf[:, -1]])
            if cycle > 0 and np.max(np.abs(y_next - y)) < tol:
                break
            y = y_next
            pieces = [(a, b, u, ones) for a, b, u in pieces_per_cycle]
        else:
            raise RuntimeError("calcium kinetics did not become periodic")
        ca_all = np.concatenate(ca_cycles, axis=1)                   # (K, n_cycles * n_per_cycle)
        caf_all = np.concatenate(caf_cycles, axis=1)
        u_grid = (np.mod(np.arange(ca_all.shape[1]) * dsig, 1.0) < duty).astype(float)
        _, dcaf = calcium_rhs(ca_all, caf_all, u_grid, p)            # d/dt; value is continuous
        self._caf_per = caf_cycles[-1][0]       # the periodic orbit, for periodic_caf()
        # cubic Hermite coefficients per interval (value c0..c3 in the local coordinate 0..1);
        # the interval after the last tabulated point wraps to the start of the periodic cycle;
        # one extra all-zero interval per class serves muscles still at rest (sigma < 0)
        n_tab = caf_all.shape[1]
        self.n_tab = n_tab
        nxt = np.arange(1, n_tab + 1)
        nxt[-1] = n_tab - n_per_cycle
        y0, y1 = caf_all, caf_all[:, nxt]
        m0, m1 = dcaf * T * dsig, dcaf[:, nxt] * T * dsig            # d/d(local coordinate)
        c0, c1 = y0, m0
        c2 = 3.0 * (y1 - y0) - 2.0 * m0 - m1
        c3 = 2.0 * (y0 - y1) + m0 + m1
        coef = np.zeros((4, K, n_tab + 1))
        coef[:, :, :n_tab] = np.stack([c0, c1, c2, c3])
        # public: ChainEnsemble stacks its cases' tables from the coefficients (4, flat rows)
        # and the flat row offset of each muscle
        self.coef = coef.reshape(4, -1)
        self.row0 = self.cls * (n_tab + 1)
        self._dval_scale = f * n_per_cycle                             # d(local)/dt
        self.n_transient_cycles = n_tab // n_per_cycle
        if p.calcium_start == "periodic":
            # every muscle on the periodic orbit from t = 0: its local phase moved on by whole
            # cycles past the tabulated transient (the table wraps into its periodic last cycle)
            self.offset = self.offset + self.n_transient_cycles

    # -------------------------------------------------------------------------------------------
    def _coefficients(self, t_s: float | Array) -> tuple[Array, Array]:
        """Hermite coefficients (4, ..., n_muscles) and local coordinate of each muscle."""
        x = (self.f * np.asarray(t_s)[..., None] + self.offset) * self.n_per_cycle
        idx, tt = table_position(x, self.n_tab, self.n_per_cycle, self.row0)
        return self.coef[:, idx], tt

    def caf(self, t_s: float | Array) -> tuple[Array, Array]:
        """CaF and dCaF/dt (1/s) of every muscle at time ``t_s`` (C^1 Hermite interpolation).

        Scalar ``t_s`` -> arrays (n_muscles,); array (nt,) -> arrays (nt, n_muscles).
        """
        (c0, c1, c2, c3), tt = self._coefficients(t_s)
        val = ((c3 * tt + c2) * tt + c1) * tt + c0
        dval = ((3.0 * c3 * tt + 2.0 * c2) * tt + c1) * self._dval_scale
        return val, dval

    def caf_value(self, t_s: float | Array) -> Array:
        """CaF only (the right-hand side's hot path)."""
        (c0, c1, c2, c3), tt = self._coefficients(t_s)
        return ((c3 * tt + c2) * tt + c1) * tt + c0

    def periodic_caf(self) -> tuple[Array, Array]:
        """(phase grid, CaF on the periodic orbit of a muscle whose pulse starts at phase 0)."""
        return np.arange(self.n_per_cycle) / self.n_per_cycle, self._caf_per.copy()


#: ModelParams fields a CalciumTable depends on (besides the phase lags)
CALCIUM_FIELDS = ("freq_Hz", "stimulus_duty", "ca_C", "ca_S", "k1_per_s", "k2_per_s", "k3_per_s",
                  "k4_per_s", "calcium_start")
_TABLES: dict[tuple[object, ...], CalciumTable] = {}


def calcium_table(lag_cycles: Array, p: ModelParams) -> CalciumTable:
    """A :class:`CalciumTable`, memoised within the process: the cases of a sweep job that share
    f (and the calcium constants and phase lags) share one table (building one costs
    0.2-0.6 s). Tables are read-only after construction, so sharing cannot couple cases."""
    lag = np.ascontiguousarray(lag_cycles, dtype=float)
    key = (lag.tobytes(), *(getattr(p, f) for f in CALCIUM_FIELDS))
    table = _TABLES.get(key)
    if table is None:
        if len(_TABLES) >= 64:
            _TABLES.clear()
        table = _TABLES[key] = CalciumTable(lag, p)
    return table


def isometric_caf_cycle(freq_Hz: float, p: ModelParams | None = None,
                        n_per_cycle: int = 2000) -> tuple[Array, Array]:
    """CaF over one steady cycle of a single isometric muscle at ``freq_Hz`` (Fig. 3, §3.2 check)."""
    p = (p or ModelParams()).replace(freq_Hz=freq_Hz)
    table = CalciumTable(np.zeros(1), p, n_per_cycle=n_per_cycle)
    return table.periodic_caf()


# ---- §3.3 Hill CE-SE model ------------------------------------------------------------------------

def smooth_pos(x: Array, eps: float) -> tuple[Array, Array]:
    """Smooth positive part and its derivative: softplus eps*log(1 + exp(x/eps)) (C^inf).

    ``eps = 0`` gives the exact max(x, 0) (derivative: Heaviside).
    """
    if eps <= 0.0:
        return np.maximum(x, 0.0), (x > 0.0).astype(float)
    z = x / eps
    return eps * np.logaddexp(0.0, z), 0.5 * (1.0 + np.tanh(0.5 * z))


def hill(Lm_mm: Array, lc_mm: Array, caf: Array, p: ModelParams, derivatives: bool = False,
         ) -> dict[str, Array]:
    """SE stress P (mN/mm^2) and CE velocity v_c (mm/s) of muscles (§3.3), with derivatives.

    P = mu_SE (L_m - l_c - l_s0)_+ (see :func:`smooth_pos`); v_c from :func:`ce_velocity`.
    Returns P, vc and, if ``derivatives``, dP_dLm, dP_dlc, dvc_dP, dvc_dlc.
    """
    pos, dpos = smooth_pos(Lm_mm - lc_mm - p.ls0_mm, p.se_smooth_mm)
    P = p.mu_SE_mN_mm3 * pos
    ce = _ce(P, lc_mm, caf, p, derivatives)
    out = {"P": P, "vc": ce["vc"]}
    if derivatives:
        dP_dLm = p.mu_SE_mN_mm3 * dpos
        out.update({"dP_dLm": dP_dLm, "dP_dlc": -dP_dLm, "dvc_dP": ce["dv_dP"],
                    "dvc_dlc": ce["dv_dP"] * (-dP_dLm) + ce["dv_dF"] * ce["dF_dlc"]})
    return out


def ce_velocity(P: Array, lc_mm: Array, caf: Array, p: ModelParams) -> Array:
    """CE lengthening velocity v_c (mm/s) for SE stress P (mN/mm^2), §3.3.

    Series condition regularised by a CE damper B: B v_c + F alpha(v_c) = P, F = P0 lambda CaF;
    alpha(v) = 1 + alpha_p v (v >= 0, capped at alpha_max), 1 + alpha_m v (v < 0). The slope
    switch at v = 0 is blended with tanh((P - F)/``fv_smooth_mN_mm2``) (0 = exact), so that
    v_c = (P - F)/(B + a(P - F) F) with a between alpha_m and alpha_p.
    """
    return _ce(P, lc_mm, caf, p, False)["vc"]


def _ce(P: Array, lc_mm: Array, caf: Array, p: ModelParams, derivatives: bool,
        ) -> dict[str, Array]:
    lam_raw = 1.0 + p.lambda2_per_mm2 * (lc_mm - p.lc0_mm) ** 2
    F = p.P0_mN_mm2 * np.maximum(0.0, lam_raw) * caf
    B = p.B_ce_mN_s_mm3
    x = P - F
    w = p.fv_smooth_mN_mm2
    if w > 0.0:
        th = np.tanh(x / w)
        sm = 0.5 * (1.0 + th)                        # smooth switch of the slope, C^inf
        dsm = 0.5 * (1.0 - th * th) / w
    else:
        sm = (x >= 0.0).astype(float)
        dsm = np.zeros_like(x)
    da = p.alpha_p_s_mm - p.alpha_m_s_mm
    a = p.alpha_m_s_mm + da * sm
    den = B + a * F
    vc = x / den
    cap = (x > 0.0) & (1.0 + p.alpha_p_s_mm * vc > p.alpha_max)
    out = {"vc": np.where(cap, (P - p.alpha_max * F) / B, vc)}
    if derivatives:
        # v = x / (B + a(x) F):  dv/dx|_F = (den - x F a'(x)) / den^2,  dv/dF|_x = -x a / den^2
        dv_dx = (den - x * F * da * dsm) / den**2
        dv_dF_x = -x * a / den**2
        out["dv_dP"] = np.where(cap, 1.0 / B, dv_dx)
        out["dv_dF"] = np.where(cap, -p.alpha_max / B, -dv_dx + dv_dF_x)   # x = P - F
        dlam = np.where(lam_raw > 0.0, 2.0 * p.lambda2_per_mm2 * (lc_mm - p.lc0_mm), 0.0)
        out["dF_dlc"] = p.P0_mN_mm2 * caf * dlam
    return out


def initial_lc_mm(p: ModelParams) -> float:
    """Initial CE length: SE slack at rest, l_c = L_m0 - l_s0 (§3.3)."""
    return p.Lm0_mm - p.ls0_mm

