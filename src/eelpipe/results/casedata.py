"""The case file's contents: the self-describing record of one run, built from it.

Layout: docs/case-file.md. ``build_dataset`` turns a raw :class:`~eelpipe.run.integrate.SimResult`
into the Dataset (time series in the analysis window every dt_out, a 10 ms record of the whole
run, per-cycle values, scalar metrics, every parameter as an attribute). Nothing time-dependent
(dates, hostnames) is stored, not even in CF's ``history`` attribute. Units are UDUNITS-2
strings (CF-1.12), the time coordinates carry ``standard_name``/``axis``, the 0/1 stimulus
``flag_values``/``flag_meanings``.

``build_case`` is ``build_dataset`` without xarray: the same variables as plain numpy arrays in
a :class:`CaseData` (``build_dataset(res)`` is ``build_case(res).to_dataset()``), which
:func:`eelpipe.results.io.write_case` writes with netCDF4-python directly. ``eelpipe simulate``
uses that path, so a sweep job never imports xarray and pandas (~0.3 s); nor does importing
this module (xarray is imported where a Dataset is made). Reading and writing case files:
:mod:`eelpipe.results.io`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from .. import MODEL_VERSION, __version__
from ..model.params import ModelParams, case_id
from ..run.status import WITH_METRICS
from .metrics import METRIC_UNITS, body_frame, case_metrics, mean_speed, nan_metrics

if TYPE_CHECKING:
    import xarray as xr

    from ..run.integrate import SimResult  # typing only: reading a case file needs no solver

# ``eelpipe.model.muscle`` (stimulus) is imported inside build_case: it pulls in scipy.integrate
# (~0.4 s), which readers of case files (``eelpipe metrics``, figures) do not need.

FULL_RECORD_DT_S = 0.01


#: plot-only time series stored in single precision (everything the metrics use stays float64)
FLOAT32_VARS = ("midline_x", "midline_y", "body_x", "active_moment", "muscle_force_left",
                "muscle_force_right")


class Var:
    """One variable of a :class:`CaseData`: dims, numpy values, attrs (like an xr.Variable)."""

    __slots__ = ("attrs", "dims", "values")

    def __init__(self, dims: tuple[str, ...] | str, values: Any, attrs: dict[str, Any]) -> None:
        self.dims = (dims,) if isinstance(dims, str) else tuple(dims)
        self.values = np.asarray(values)
        self.attrs = attrs
        if self.values.ndim != len(self.dims):
            raise ValueError(f"dims {self.dims} do not match shape {self.values.shape}")

    @property
    def ndim(self) -> int:
        return self.values.ndim

    @property
    def dtype(self) -> np.dtype:
        return self.values.dtype

    def astype(self, dtype: Any) -> Var:
        return Var(self.dims, self.values.astype(dtype), self.attrs)

    def __float__(self) -> float:
        return float(self.values)


class CaseData:
    """A case as numpy arrays, without xarray: ``data_vars`` (dimensioned), ``coords``, then
    ``scalars`` (the 0-d metrics), and ``attrs``. ``case[name]`` (a :class:`Var`, with
    ``.values``), ``name in case`` and ``case.attrs`` work as on the Dataset, which is what
    :func:`eelpipe.results.metrics.case_metrics` and :func:`scalar_metrics` use."""

    def __init__(self, data_vars: dict[str, Var], coords: dict[str, Var],
                 scalars: dict[str, Var], attrs: dict[str, Any]) -> None:
        self.data_vars, self.coords, self.scalars, self.attrs = data_vars, coords, scalars, attrs

    @property
    def variables(self) -> dict[str, Var]:
        """All variables in the order xarray holds (and writes) them for :meth:`to_dataset`."""
        return {**self.data_vars, **self.coords, **self.scalars}

    def __getitem__(self, name: str) -> Var:
        for group in (self.data_vars, self.coords, self.scalars):
            if name in group:
                return group[name]
        raise KeyError(name)

    def __contains__(self, name: object) -> bool:
        return name in self.data_vars or name in self.coords or name in self.scalars

    def to_dataset(self) -> xr.Dataset:
        """The xarray Dataset (what :func:`build_dataset` returns)."""
        import xarray as xr

        def xv(v: Var) -> xr.Variable:
            return xr.Variable(v.dims, v.values, dict(v.attrs))

        ds = xr.Dataset({k: xv(v) for k, v in self.data_vars.items()},
                        coords={k: xv(v) for k, v in self.coords.items()}, attrs=dict(self.attrs))
        # one merge for all scalars (assigning them one by one re-aligns the dataset every time)
        return ds.assign({k: xv(v) for k, v in self.scalars.items()})


#: CF attributes of the two time coordinates (seconds since the start from rest, t = 0)
TIME_ATTRS = {"standard_name": "time", "axis": "T"}

#: CF flag attributes of the 0/1 stimulus variables (int8, like the data)
STIMULUS_FLAGS = {"flag_values": np.array([0, 1], dtype=np.int8), "flag_meanings": "off on"}

#: the reference study and the model description, the global ``references`` attribute
REFERENCES = ("Cui, Z. and Zhang, X. (2023): Computational Study of Stiffness-Tuning Strategies in "
              "Anguilliform Fish, Biomimetics 8(2), 263, doi:10.3390/biomimetics8020263; the "
              "model as simulated: eelpipe docs/model.md")


def _var(dims: tuple[str, ...] | str, data: Any, units: str, long_name: str,
         **extra: Any) -> Var:
    return Var(dims, data, {"units": units, "long_name": long_name, **extra})


def _series(res: SimResult, idx: np.ndarray) -> dict[str, np.ndarray]:
    """Derived time series at sample indices ``idx`` of a SimResult."""
    ch = res.chain
    nq = ch.nq
    Y = res.y[idx]
    t = res.t[idx]
    q, qd = Y[:, :nq], Y[:, nq:2 * nq]
    cx, cy = ch.com(q)
    vx, vy = ch.velocities(q, qd)
    return {"t": t, "com_x": cx, "com_y": cy,
            "com_vx": vx @ ch.m / ch.M_tot, "com_vy": vy @ ch.m / ch.M_tot}


def build_dataset(res: SimResult) -> xr.Dataset:
    """Dataset of one run (docs/case-file.md)."""
    return build_case(res).to_dataset()


def build_case(res: SimResult) -> CaseData:
    """The variables of :func:`build_dataset` as a :class:`CaseData` (no xarray involved)."""
    from ..model.muscle import stimulus

    p: ModelParams = res.params
    ch = res.chain
    L, T = p.length_m, p.period_s
    nq = ch.nq
    ok = res.status in WITH_METRICS and res.t_cycle.size >= 2
    # ---- analysis window: the last max(avg_cycles, ceil(analysis_span_s f)) whole cycles -----
    n_cyc = res.t_cycle.size - 1
    k_avg = min(p.analysis_cycles, n_cyc) if ok else 0
    if k_avg >= 1:
        t0w = res.t_cycle[-1 - k_avg]
        t1w = res.t_cycle[-1]
        # a uniform dt_out grid over the window, its ends on the exact cycle boundaries (when
        # T/dt is an integer the grid is the solver's sample grid itself)
        n_per = round(T / p.dt_out_s)
        if abs(n_per * p.dt_out_s - T) < 1e-9:
            tw = t0w + np.arange(n_per * k_avg + 1) * p.dt_out_s
        else:
            tw = np.linspace(t0w, t1w, round((t1w - t0w) / p.dt_out_s) + 1)
        Yw = _interp_rows(res.t, res.y, tw, res.t_cycle, res.y_cycle)
    else:
        tw = res.t[-1:]
        Yw = res.y[-1:]
    q, qd = Yw[:, :nq], Yw[:, nq:2 * nq]
    cx, cy = ch.com(q)
    vx, vy = ch.velocities(q, qd)
    com_vx, com_vy = vx @ ch.m / ch.M_tot, vy @ ch.m / ch.M_tot
    px, py = ch.midline(q)
    if k_avg >= 1:
        _, e = mean_speed(np.array([cx[0], cy[0]]), np.array([cx[-1], cy[-1]]), tw[-1] - tw[0])
    else:
        e = np.array([-1.0, 0.0])
    bx, by = body_frame(px, py, cx, cy, e)
    psi = q[:, 3:] - q[:, 2:-1]
    jt = ch.joint_terms(tw, q, qd, Yw[:, ch.i_lc:ch.i_en])
    fL, fR, Mmus = jt["fL"], jt["fR"], jt["M_mus"]
    keff = ch.k_eff(fL, fR)
    stimL = np.zeros(fL.shape, dtype=np.int8)
    stimR = np.zeros(fL.shape, dtype=np.int8)
    stimL[:, ch.active] = stimulus(tw[:, None], ch.lag_L[None, :], p)
    stimR[:, ch.active] = stimulus(tw[:, None], ch.lag_R[None, :], p)
    W = Yw[:, ch.i_en:ch.i_en + 3]
    Emech = ch.kinetic_energy(q, qd) + ch.elastic_energy(q)
    # ---- whole run, every 10 ms -------------------------------------------------------------
    stride = max(round(FULL_RECORD_DT_S / p.dt_out_s), 1)
    idx = np.arange(0, res.t.size, stride)
    full = _series(res, idx)
    vfwd = full["com_vx"] * e[0] + full["com_vy"] * e[1]
    vlat = -full["com_vx"] * e[1] + full["com_vy"] * e[0]
    # ---- per cycle ---------------------------------------------------------------------------
    yc = res.y_cycle
    ccx, ccy = ch.com(yc[:, :nq])
    cyc_speed = np.hypot(np.diff(ccx), np.diff(ccy)) / T
    cyc_W = np.diff(yc[:, ch.i_en:ch.i_en + 3], axis=0)

    b = ch.body
    s_point = np.concatenate([[0.0], b.s_joint, [L]])
    coords = {
        "time": _var("time", tw, "s", "simulation time (analysis window)", **TIME_ATTRS),
        "time_full": _var("time_full", full["t"], "s", "simulation time (whole run)",
                          **TIME_ATTRS),
        "cycle": _var("cycle", np.arange(cyc_speed.size), "1", "activation cycle index"),
        "s_point": _var("point", s_point, "m", "arclength of midline point from the head tip"),
        "s_link": _var("link", b.s_link, "m", "arclength of link centre"),
        "s_joint": _var("joint", b.s_joint, "m", "arclength of joint"),
    }
    data = {
        "com_x": _var("time", cx, "m", "centre-of-mass x (lab frame)"),
        "com_y": _var("time", cy, "m", "centre-of-mass y (lab frame)"),
        "com_vx": _var("time", com_vx, "m s-1", "centre-of-mass velocity x"),
        "com_vy": _var("time", com_vy, "m s-1", "centre-of-mass velocity y"),
        "com_x_full": _var("time_full", full["com_x"], "m", "centre-of-mass x, whole run"),
        "com_y_full": _var("time_full", full["com_y"], "m", "centre-of-mass y, whole run"),
        "com_vx_full": _var("time_full", full["com_vx"], "m s-1", "COM velocity x, whole run"),
        "com_vy_full": _var("time_full", full["com_vy"], "m s-1", "COM velocity y, whole run"),
        "forward_speed_full": _var("time_full", vfwd, "m s-1",
                                   "COM velocity along the mean swimming direction"),
        "lateral_speed_full": _var("time_full", vlat, "m s-1",
                                   "COM velocity perpendicular to the mean swimming direction"),
        "midline_x": _var(("time", "point"), px, "m", "midline x (lab frame)"),
        "midline_y": _var(("time", "point"), py, "m", "midline y (lab frame)"),
        "body_x": _var(("time", "point"), bx, "m",
                       "midline along the swimming direction, COM frame"),
        "body_y": _var(("time", "point"), by, "m", "lateral displacement of the midline, COM frame"),
        "phi": _var(("time", "link"), q[:, 2:], "rad", "link angle"),
        "curvature": _var(("time", "joint"), psi / ch.link_m, "m-1", "discrete curvature psi/h"),
        "active_moment": _var(("time", "joint"), Mmus, "N m", "muscle part of the joint moment"),
        "muscle_force_left": _var(("time", "joint"), fL, "N", "left muscle force f_L"),
        "muscle_force_right": _var(("time", "joint"), fR, "N", "right muscle force f_R"),
        "stimulus_left": _var(("time", "joint"), stimL, "1", "left stimulus (square pulse)",
                              **STIMULUS_FLAGS),
        "stimulus_right": _var(("time", "joint"), stimR, "1", "right stimulus (square pulse)",
                               **STIMULUS_FLAGS),
        "work_muscle": _var("time", W[:, 0], "J", "cumulative muscle work since t = 0"),
        "work_fluid": _var("time", W[:, 1], "J", "cumulative fluid dissipation since t = 0"),
        "work_damping": _var("time", W[:, 2], "J", "cumulative viscous body dissipation"),
        "mechanical_energy": _var("time", Emech, "J", "kinetic + elastic energy"),
        "cycle_speed": _var("cycle", cyc_speed, "m s-1", "COM displacement per cycle / period"),
        "cycle_muscle_work": _var("cycle", cyc_W[:, 0], "J", "muscle work per cycle"),
        "cycle_fluid_dissipation": _var("cycle", cyc_W[:, 1], "J", "fluid dissipation per cycle"),
        "cycle_damping_dissipation": _var("cycle", cyc_W[:, 2], "J",
                                          "body-viscosity dissipation per cycle"),
    }
    for name in FLOAT32_VARS:
        data[name] = data[name].astype(np.float32)
    case = CaseData(data, coords, {}, _attrs(res))
    metrics = case_metrics(case) if k_avg >= 1 else nan_metrics()
    if k_avg >= 1:
        metrics["k_eff_min_N_m2"] = float(keff.min())
    case.scalars = {k: _var((), v, *METRIC_UNITS[k]) for k, v in metrics.items()}
    return case


def _interp_rows(t: np.ndarray, y: np.ndarray, t_new: np.ndarray, t_cyc: np.ndarray,
                 y_cyc: np.ndarray) -> np.ndarray:
    """Rows of y at t_new: exact where t_new hits a sample or a cycle boundary, else linear.

    Only the samples from the last one before t_new[0] to the first one after t_new[-1] take
    part (t and t_cyc are increasing): the same neighbours, so the same numbers, as with all of
    them, without copying and sorting the whole run.
    """
    i0 = max(int(np.searchsorted(t, t_new.min())) - 1, 0)
    i1 = int(np.searchsorted(t, t_new.max(), side="right")) + 1
    j0 = max(int(np.searchsorted(t_cyc, t_new.min())) - 1, 0)
    j1 = int(np.searchsorted(t_cyc, t_new.max(), side="right")) + 1
    tt = np.concatenate([t[i0:i1], t_cyc[j0:j1]])
    yy = np.concatenate([y[i0:i1], y_cyc[j0:j1]])
    order = np.argsort(tt, kind="stable")
    tt, yy = tt[order], yy[order]
    tt, first = np.unique(tt, return_index=True)
    yy = yy[first]
    i = np.clip(np.searchsorted(tt, t_new), 1, tt.size - 1)
    t0, t1 = tt[i - 1], tt[i]
    w = np.where(t1 > t0, (t_new - t0) / np.where(t1 > t0, t1 - t0, 1.0), 0.0)
    exact = np.isclose(t_new, t1, rtol=0, atol=1e-9)
    w = np.where(exact, 1.0, w)
    return yy[i - 1] * (1 - w)[:, None] + yy[i] * w[:, None]


def _attrs(res: SimResult) -> dict[str, Any]:
    p: ModelParams = res.params
    attrs: dict[str, Any] = {
        "Conventions": "CF-1.12",
        "title": "eelpipe anguilliform swimming simulation",
        # CF's source / history / references, without dates (the same case gives the same file)
        "source": f"eelpipe {__version__} simulator, MODEL_VERSION {MODEL_VERSION}",
        # the module named is the case-file writer by its name when the format was fixed (now
        # eelpipe.results.casedata and .io); kept so that a case file stays the same byte for byte
        "history": f"simulated from rest and written by eelpipe {__version__} (eelpipe.io)",
        "references": REFERENCES,
        "case_id": case_id(p.E_Pa, p.D, p.freq_Hz, p.mu_b_Pa_s, p.n_links, p.fluid),
        "status": res.status,
        "message": res.message,
        "eelpipe_version": __version__,
        "model_version": MODEL_VERSION,
    }
    for k in ("nfev", "njev", "nlu", "n_steps", "n_rejected", "n_newton_fail", "n_newton_iter",
              "wall_time_s", "t_end_s", "speed_restart_t_s", "speed_restart_dU_m_s"):
        attrs[k] = float(res.stats.get(k, float("nan")))
    for k, v in p.as_dict().items():
        attrs[f"param_{k}"] = int(v) if isinstance(v, bool) else v
    return attrs
