"""Swimming metrics (docs/model.md §4.4): speed, body-wave speed, Lighthill efficiency, energy.

Functions take plain arrays (SI units) so they can be tested on synthetic data; ``case_metrics``
computes them all from a case Dataset (the layout of docs/case-file.md).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import cod

Array = NDArray[np.float64]


def mean_speed(com_xy_start: Array, com_xy_end: Array, duration_s: float) -> tuple[float, Array]:
    """Mean asymptotic speed |R(t2) - R(t1)|/(t2 - t1) (m/s) and the unit swimming direction."""
    d = np.asarray(com_xy_end, float) - np.asarray(com_xy_start, float)
    dist = float(np.hypot(d[0], d[1]))
    direction = d / dist if dist > 0 else np.array([-1.0, 0.0])
    return dist / duration_s, direction


def body_frame(px: Array, py: Array, com_x: Array, com_y: Array, direction: Array,
               ) -> tuple[Array, Array]:
    """Midline in the COM frame aligned with the swimming direction e: (along e, along n_e).

    n_e = (-e_y, e_x). Shapes: px, py (Nt, P); com (Nt,).
    """
    ex, ey = direction
    dx = px - com_x[:, None]
    dy = py - com_y[:, None]
    return dx * ex + dy * ey, -dx * ey + dy * ex


def body_axis(px: Array, py: Array) -> Array:
    """Unit vector of the mean body axis, tail to head, over the samples (the way it faces).

    ``px``, ``py``: (Nt, P) midline coordinates, head first. For a body that does not swim the
    mean COM displacement gives no swimming direction (it is integration drift); this does.
    """
    d = np.array([float((px[:, 0] - px[:, -1]).mean()), float((py[:, 0] - py[:, -1]).mean())])
    n = float(np.hypot(d[0], d[1]))
    return d / n if n > 0 else np.array([-1.0, 0.0])


def first_harmonic_phase(Y: Array, t_s: Array, freq_Hz: float) -> tuple[Array, Array]:
    """Complex amplitude of the temporal harmonic at ``freq_Hz`` of each row of Y (P, Nt).

    Returns (amplitude, phase in rad) per row; the window should span whole periods.
    """
    e = np.exp(-2j * np.pi * freq_Hz * t_s)
    c = (Y - Y.mean(axis=1, keepdims=True)) @ e * (2.0 / t_s.size)
    return np.abs(c), np.angle(c)


def wave_speed(Y: Array, s_m: Array, t_s: Array, freq_Hz: float, s_lo_m: float, s_hi_m: float,
               ) -> float:
    """Body-wave speed (m/s) from the phase of the first harmonic unwrapped along s (§4.4).

    Linear fit of phase vs s over [s_lo, s_hi]: slope -k, V = 2 pi f/|k|. NaN if undefined.
    """
    _, phase = first_harmonic_phase(Y, t_s, freq_Hz)
    sel = (s_m >= s_lo_m) & (s_m <= s_hi_m)
    if sel.sum() < 3:
        return float("nan")
    ph = np.unwrap(phase[sel])
    k = np.polyfit(s_m[sel], ph, 1)[0]
    return float(2.0 * np.pi * freq_Hz / abs(k)) if k != 0 else float("nan")


def lighthill_efficiency(U: float, V: float) -> float:
    """eta = (1 + U/V)/2 (study Eq. 14)."""
    return 0.5 * (1.0 + U / V) if V and math.isfinite(V) else float("nan")


#: a COM velocity oscillation smaller than this fraction of the tail's lateral velocity scale
#: (f x tail amplitude) is numerical noise: without water the COM does not move at all (momentum
#: is conserved, to the solver tolerance), and its "dominant frequency" would be that of noise
COM_OSCILLATION_FLOOR_REL = 1e-3


def _resolved_frequency(v: Array, dt_s: float, velocity_scale_m_s: float) -> float:
    """dominant_frequency of a COM velocity over the analysis window (both ends sampled), NaN
    when its oscillation is at the noise floor."""
    v = np.asarray(v, float)
    if v.size < 5 or not velocity_scale_m_s > 0.0:
        return float("nan")
    x = window_oscillation(v)
    if np.std(x) < COM_OSCILLATION_FLOOR_REL * velocity_scale_m_s:
        return float("nan")
    return _largest_harmonic_Hz(x, dt_s)


def window_oscillation(signal: Array) -> Array:
    """The oscillating part of a signal sampled over a window of whole periods, both ends
    included (``signal`` (n + 1,), n >= 4): the drift b t + c t^2 that makes the rest match in
    value and slope at the two ends (an accelerating swimmer's speed; slopes by second-order
    one-sided differences) and the mean removed, the closing sample dropped. Shape (n,). A
    periodic signal plus a quadratic drift gives back the periodic part (minus its mean)."""
    x = np.asarray(signal, float)
    n = x.size - 1
    tt = np.arange(n + 1) / n                                   # window time, 0..1
    slope0 = (-3.0 * x[0] + 4.0 * x[1] - x[2]) * n / 2.0        # dx/d(tt) at the ends
    slope1 = (3.0 * x[-1] - 4.0 * x[-2] + x[-3]) * n / 2.0
    c = 0.5 * (slope1 - slope0)
    b = x[-1] - x[0] - c
    x = (x - b * tt - c * tt * tt)[:-1]
    return x - x.mean()


def dominant_frequency(signal: Array, dt_s: float) -> float:
    """Frequency (Hz) of the largest harmonic of a signal over a window of whole periods.

    ``signal`` (n + 1,): samples every ``dt_s`` over the window, both ends included (the
    analysis window is a whole number of activation cycles, so the motion is periodic on it).
    After :func:`window_oscillation` (its quadratic drift removed), the largest DFT coefficient
    above 0 Hz gives the frequency j / (n dt): a multiple of 1 / window, exact for a motion
    periodic on the window (a one-cycle window resolves f, 2f, ...). No taper and no
    interpolation between bins: on a periodic signal both would only mix neighbouring
    harmonics (a Hann-tapered peak search over one cycle put the lateral COM frequency of a
    1 Hz swimmer at 1.53 Hz; docs/model-choices.md §16). NaN for fewer than five samples.
    """
    if np.size(signal) < 5:
        return float("nan")
    return _largest_harmonic_Hz(window_oscillation(signal), dt_s)


def _largest_harmonic_Hz(x: Array, dt_s: float) -> float:
    """j / (n dt) of the largest DFT coefficient above 0 Hz of :func:`window_oscillation`'s
    output ``x`` (n,)."""
    spec = np.abs(np.fft.rfft(x))
    spec[0] = 0.0
    return float(np.argmax(spec) / (x.size * dt_s))


#: name -> (units, long_name) of every scalar metric of a case file (and of cases.nc). Units are
#: UDUNITS-2 strings (CF): a speed in body lengths per second is "s-1" with the meaning in the
#: long_name ("L s-1" would read as litres per second); tests/test_casedata.py parses them.
METRIC_UNITS: dict[str, tuple[str, str]] = {
    "speed_BL_per_s": ("s-1", "mean asymptotic forward speed in body lengths per second"),
    "speed_m_per_s": ("m s-1", "mean asymptotic forward speed"),
    "wave_speed_BL_per_s": ("s-1", ("body-wave speed used in the efficiency "
                                    "(param wave_speed_definition) in body lengths per second")),
    "wave_speed_disp_BL_per_s": ("s-1", ("lateral-displacement wave speed in body lengths per "
                                         "second")),
    "wave_speed_curv_BL_per_s": ("s-1", "curvature wave speed in body lengths per second"),
    "efficiency": ("1", "Lighthill efficiency (1 + U/V)/2"),
    "traveling_index": ("1", "COD travelling index zeta of the midline motion"),
    "cod_energy_fraction": ("1", "energy fraction of the dominant COD mode"),
    "lateral_com_freq_Hz": ("Hz", ("dominant frequency of the lateral COM velocity (NaN when "
                                   "its oscillation is at the numerical noise floor)")),
    "forward_com_freq_Hz": ("Hz", ("dominant frequency of the forward COM velocity (NaN when "
                                   "its oscillation is at the numerical noise floor)")),
    "muscle_work_per_cycle_J": ("J", "muscle work per cycle (analysis window mean)"),
    "fluid_dissipation_per_cycle_J": ("J", "energy dissipated into the water per cycle"),
    "damping_per_cycle_J": ("J", "energy dissipated by body viscosity per cycle"),
    "energy_balance_rel_error": ("1", ("(work - fluid - damping - change of mechanical "
                                       "energy) / work over the analysis window")),
    "k_eff_min_N_m2": ("N m2", "minimum over joints and window of K_eff = 2kw^2 - h^2/4 (fL+fR)"),
    "max_joint_angle_rad": ("rad", "largest |psi_j| over joints and the analysis window"),
    "tail_amplitude_m": ("m", "lateral half-amplitude of the tail tip"),
    "head_amplitude_m": ("m", "lateral half-amplitude of the head tip"),
}


def nan_metrics() -> dict[str, float]:
    return {k: float("nan") for k in METRIC_UNITS}


def remove_body_line(X: Array, Y: Array) -> Array:
    """Y minus each snapshot's least-squares straight line y = a + b x (model §7 A23).

    ``X``, ``Y``: (points, samples) midline coordinates (m); returns the residual, same shape.
    """
    xm = X.mean(axis=0, keepdims=True)
    ym = Y.mean(axis=0, keepdims=True)
    dx = X - xm
    slope = (dx * (Y - ym)).sum(axis=0, keepdims=True) / np.maximum(
        (dx * dx).sum(axis=0, keepdims=True), 1e-300)
    return Y - ym - slope * dx


def case_metrics(ds: Any) -> dict[str, float]:
    """All scalar metrics from a case Dataset (analysis-window time series, docs/case-file.md)."""
    L = float(ds.attrs["param_length_m"])
    f = float(ds.attrs["param_freq_Hz"])
    t = ds["time"].values
    if t.size < 4:
        return nan_metrics()
    duration = float(t[-1] - t[0])
    cx, cy = ds["com_x"].values, ds["com_y"].values
    U, e = mean_speed(np.array([cx[0], cy[0]]), np.array([cx[-1], cy[-1]]), duration)
    by = ds["body_y"].values                      # (time, point)
    s_pt = ds["s_point"].values
    # the last sample closes the window (t[-1] - t[0] = whole periods); drop it for FFT/COD
    Yw = by[:-1].T
    tw = t[:-1]
    V_disp = wave_speed(Yw, s_pt, tw, f, 0.2 * L, 0.9 * L)
    V_curv = wave_speed(ds["curvature"].values[:-1].T, ds["s_joint"].values, tw, f, 0.2 * L, 0.9 * L)
    # the V of eta (model §4.4, §7 A16): the case's wave_speed_definition (older files: displacement)
    curv = ds.attrs.get("param_wave_speed_definition", "displacement") == "curvature"
    V = V_curv if curv else V_disp
    Ycod = Yw
    if ds.attrs.get("param_cod_frame", "com") == "body_line":   # model §7 A23
        Ycod = remove_body_line(ds["body_x"].values[:-1].T.astype(float), Yw)
    zeta, energy = cod.travelling_index(Ycod[1:])   # head tip excluded (§5 step 1)
    vx, vy = ds["com_vx"].values, ds["com_vy"].values
    v_fwd = vx * e[0] + vy * e[1]
    v_lat = -vx * e[1] + vy * e[0]
    dt = float(t[1] - t[0])
    n_cyc = max(round(duration * f), 1)
    W = ds["work_muscle"].values
    Wf = ds["work_fluid"].values
    Wd = ds["work_damping"].values
    Emech = ds["mechanical_energy"].values
    work = W[-1] - W[0]
    fluid = Wf[-1] - Wf[0]
    damp = Wd[-1] - Wd[0]
    dE = Emech[-1] - Emech[0]
    bal = (work - fluid - damp - dE) / work if work != 0 else float("nan")
    amp = 0.5 * (by.max(axis=0) - by.min(axis=0))
    keff = float(ds["k_eff_min_N_m2"]) if "k_eff_min_N_m2" in ds else float("nan")
    out = {
        "speed_BL_per_s": U / L,
        "speed_m_per_s": U,
        "wave_speed_BL_per_s": V / L,
        "wave_speed_disp_BL_per_s": V_disp / L,
        "wave_speed_curv_BL_per_s": V_curv / L,
        "efficiency": lighthill_efficiency(U, V),
        "traveling_index": zeta,
        "cod_energy_fraction": float(energy[0]),
        "lateral_com_freq_Hz": _resolved_frequency(v_lat, dt, f * float(amp[-1])),
        "forward_com_freq_Hz": _resolved_frequency(v_fwd, dt, f * float(amp[-1])),
        "muscle_work_per_cycle_J": work / n_cyc,
        "fluid_dissipation_per_cycle_J": fluid / n_cyc,
        "damping_per_cycle_J": damp / n_cyc,
        "energy_balance_rel_error": bal,
        "k_eff_min_N_m2": keff,
        # |psi| = |curvature| h, and h = s of the first joint
        "max_joint_angle_rad": float(np.abs(ds["curvature"].values).max()
                                     * float(ds["s_joint"].values[0])),
        "tail_amplitude_m": float(amp[-1]),
        "head_amplitude_m": float(amp[0]),
    }
    return {k: float(v) for k, v in out.items()}
