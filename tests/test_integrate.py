"""Short swimming runs of the full model (Hill muscle, water on)."""

import functools
import json
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from eelpipe.model.params import ModelParams
from eelpipe.results import casedata, io
from eelpipe.run.integrate import simulate_case
from eelpipe.run.restart import force_free_speed_change
from eelpipe.run.steady import remaining_speed_change

F_HZ = 1.0


@pytest.fixture(scope="module")
def short_run():
    p = ModelParams(freq_Hz=F_HZ, avg_cycles=3, t_min_s=0.0, min_cycles=1)
    res = simulate_case(p, t_end_s=5.0)
    return res, casedata.build_dataset(res)


def test_swims_head_first(short_run):
    res, ds = short_run
    assert res.status == "ok"
    # COM displacement over the window points from the tail towards the head
    d = np.array([ds.com_x.values[-1] - ds.com_x.values[0], ds.com_y.values[-1] - ds.com_y.values[0]])
    head = np.array([ds.midline_x.values[:, 0].mean(), ds.midline_y.values[:, 0].mean()])
    tail = np.array([ds.midline_x.values[:, -1].mean(), ds.midline_y.values[:, -1].mean()])
    assert d @ (head - tail) > 0
    assert d[0] < 0                                   # starts pointing to +x, swims toward -x
    assert float(ds.speed_BL_per_s) > 0.02


def test_lateral_com_velocity_oscillates_at_f(short_run):
    """The lateral COM velocity's largest harmonic over the 3-cycle window is f, the forward
    one's 2 f (the window's harmonics are f/3 apart, so a neighbour would be 33 % off)."""
    _, ds = short_run
    assert float(ds.lateral_com_freq_Hz) == pytest.approx(F_HZ, rel=1e-6)
    assert float(ds.forward_com_freq_Hz) == pytest.approx(2 * F_HZ, rel=1e-6)


def test_energy_balance_over_a_cycle(short_run):
    """Muscle work = fluid dissipation + internal damping (+ change of mechanical energy)."""
    res, ds = short_run
    W = ds.cycle_muscle_work.values[-1]
    out = ds.cycle_fluid_dissipation.values[-1] + ds.cycle_damping_dissipation.values[-1]
    ch = res.chain
    yc = res.y_cycle[-2:]
    Emech = ch.kinetic_energy(yc[:, :ch.nq], yc[:, ch.nq:2 * ch.nq]) + ch.elastic_energy(yc[:, :ch.nq])
    assert W > 0 and out > 0
    assert abs(W - out - (Emech[1] - Emech[0])) <= 0.01 * W
    assert abs(W - out) <= 0.01 * W                 # a late cycle is close to periodic
    assert abs(float(ds.energy_balance_rel_error)) < 0.01


def test_case_file_is_self_describing(short_run, tmp_path):
    _, ds = short_run
    path = io.write_case(ds, tmp_path / "case.nc")
    back = xr.open_dataset(path, engine="netcdf4")
    try:
        for name, var in {**back.data_vars, **back.coords}.items():
            assert "units" in var.attrs and "long_name" in var.attrs, name
        assert back.attrs["status"] == "ok"
        assert back.attrs["param_E_Pa"] == 1.0e5
        assert np.allclose(np.diff(back.time.values), 1e-3)
        assert float(back.speed_BL_per_s) == pytest.approx(float(ds.speed_BL_per_s))
    finally:
        back.close()
    assert not [p for p in tmp_path.iterdir() if ".tmp" in p.name]   # hidden temporary files


def test_rewriting_gives_identical_bytes(short_run, tmp_path):
    _, ds = short_run
    a = io.write_case(ds, tmp_path / "a.nc").read_bytes()
    b = io.write_case(ds, tmp_path / "b.nc").read_bytes()
    assert a == b


def _cli(*args, check=False):
    return subprocess.run([sys.executable, "-m", "eelpipe.cli", *args], capture_output=True,
                          text=True, check=check)


def test_cli_simulate_and_metrics(tmp_path):
    out = tmp_path / "c.nc"
    r = _cli("simulate", "--E-Pa", "1.0e5", "--D", "0.01", "--freq-Hz", "2", "--t-end-s", "1.5",
             "--set", "avg_cycles=2", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "cycle" in r.stderr                      # progress shown
    m = json.loads(_cli("metrics", str(out), check=True).stdout)
    for key in ("speed_BL_per_s", "wave_speed_BL_per_s", "efficiency", "traveling_index", "status"):
        assert key in m
    assert m["status"] == "ok" and m["speed_BL_per_s"] > 0


@pytest.mark.parametrize(("args", "needle"), [
    (["--E-Pa", "-5"], "E_Pa"), (["--D", "2"], "'D'"), (["--n-links", "3"], "n_links"),
    (["--set", "muscle_model=hil"], "muscle_model"), (["--set", "nosuch=1"], "nosuch"),
    (["--set", "E_Pa"], "NAME=VALUE"),
])
def test_cli_bad_arguments(tmp_path, args, needle):
    r = _cli("simulate", *args, "--out", str(tmp_path / "x.nc"))
    assert r.returncode == 2
    assert needle in r.stderr
    assert not (tmp_path / "x.nc").exists()


@pytest.mark.parametrize(("rule", "extra", "needle"),
                         [("keff", "moment=linear", "K_eff"),     # Eq. 11's tension term
                          ("fold", "psi_fold_rad=0.5", "folded")])
def test_buckling_case_is_recorded_not_crashed(tmp_path, rule, extra, needle):
    out = tmp_path / "b.nc"
    # a soft body driven with an absolute stress (D sigma_ref / E = 180) folds its tail
    r = _cli("simulate", "--E-Pa", "2e3", "--D", "0.18", "--freq-Hz", "1", "--t-end-s", "4",
             "--set", f"buckling_rule={rule}", "--set", extra, "--set", "force_scaling=absolute",
             "--out", str(out))
    assert r.returncode == 0, r.stderr
    m = json.loads(_cli("metrics", str(out), check=True).stdout)
    assert m["status"] == "buckled"
    assert needle in m["message"]
    assert m["speed_BL_per_s"] is None


@pytest.mark.slow
def test_speed_converges_in_solver_tolerance():
    """The default tolerances (rtol 1e-3, the atol floors of integrate.absolute_tolerances) give
    the same COM displacement as rtol 1e-5 with 100x smaller atol, within 0.1 %."""
    out = {}
    for key, kw in (("default", {}), ("tight", {"rtol": 1e-5, "atol_scale": 1e-2})):
        res = simulate_case(ModelParams(t_min_s=0.0, min_cycles=1, **kw), t_end_s=2.0)
        ch = res.chain
        x, y = ch.com(res.y_cycle[:, :ch.nq])
        out[key] = np.hypot(x[-1] - x[0], y[-1] - y[0])
    assert out["default"] == pytest.approx(out["tight"], rel=1e-3)


@pytest.mark.parametrize("kw", [{}, {"muscle_model": "caf_only", "moment": "exact"}])
def test_fast_path_agrees_with_the_textbook_path(kw):
    """The ensemble Radau stepper (stage-exact Newton) and the textbook solve_ivp(Radau)
    integrate the same equations: the COM displacement over 0.6 s agrees to the tolerance
    level."""
    disp = {}
    for name, over in (("radau", {}), ("reference", {"solver": "reference"})):
        res = simulate_case(ModelParams(**kw, **over), t_end_s=0.6)
        assert res.status == "ok", res.message
        ch = res.chain
        x, y = ch.com(res.y[[0, -1], :ch.nq])
        disp[name] = np.hypot(x[1] - x[0], y[1] - y[0])
    assert disp["radau"] == pytest.approx(disp["reference"], rel=2e-3)


def test_xarray_free_writer_gives_the_same_file(tmp_path):
    """`eelpipe simulate` writes CaseData with netCDF4 directly (no xarray import); the file is
    byte-identical to writing the equivalent xarray Dataset with to_netcdf."""
    res = simulate_case(ModelParams(freq_Hz=3.0), t_end_s=0.4)
    a = io.write_case(casedata.build_case(res), tmp_path / "direct.nc")
    b = io.write_case(casedata.build_dataset(res), tmp_path / "xarray.nc")
    assert a.read_bytes() == b.read_bytes()
    ds = io.read_case(a)
    assert ds["com_x"].attrs["units"] == "m"


def test_a_run_that_settles_does_not_depend_on_t_max():
    """t_max_s only bounds runs that do not settle: a run that stops at its steady criterion gives
    the same samples whatever the bound (so raising the default from 40 to 60 s changed only the
    cases that had ended not_steady)."""
    p = ModelParams(freq_Hz=2.0, t_min_s=1.0, min_cycles=2, avg_cycles=1, steady_tol=0.5,
                    speed_restarts=0)
    a = simulate_case(p.replace(t_max_s=3.0))
    b = simulate_case(p.replace(t_max_s=6.0))
    assert a.status == b.status == "ok"
    assert a.stats["t_end_s"] < 3.0
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.y, b.y)


@functools.cache
def _relaxed_from_rest(case):
    """80 s from rest with no restart and no stop (the converged reference)."""
    return simulate_case(ModelParams(**dict(case), speed_restarts=0), t_end_s=80.0)


@pytest.mark.slow
@pytest.mark.parametrize("rule", ["force_balance", "aitken"])
@pytest.mark.parametrize("case", [{"freq_Hz": 1.0}, {"freq_Hz": 5.0},
                                  {"E_Pa": 1.0e6, "D": 0.05, "freq_Hz": 3.5}],
                         ids=["baseline", "f5", "stiff_slow_relaxing"])
def test_speed_restart_reaches_the_steady_state_of_a_run_from_rest(case, rule):
    """Both speed-restart rules and the extrapolated steady criterion (docs/model.md §4.3)
    change the way to the periodic orbit, not the orbit: U, eta, zeta within eelpipe check's
    tolerances of an 80 s run from rest with no stop, in far fewer simulated seconds. At 5 Hz
    and in the stiff case the speed relaxes slowly (time constants of ~8 s: a 40 s run from
    rest is still 0.6 % low at 5 Hz); MODEL_VERSION 6's criterion (|U(k) - U(k-m)| <=
    steady_tol U) stopped the stiff case 1.1 % low, beyond the speed tolerance. On the 80 s
    run's last cycle, a periodic orbit, the force-balance rule predicts no change."""
    p = ModelParams(**case, speed_restart_rule=rule,
                    **({"speed_restarts": 2} if rule == "aitken" else {}))
    fast = simulate_case(p)
    assert fast.status == "ok", fast.message
    assert fast.stats["speed_restart_dU_m_s"] != 0.0                 # a restart happened
    if rule == "aitken":
        assert f"over {p.span_cycles} cycle(s)" in fast.message
    else:
        assert "force balance" in fast.message, fast.message
    slow = _relaxed_from_rest(tuple(sorted(case.items())))
    a, b = io.scalar_metrics(casedata.build_case(fast)), io.scalar_metrics(casedata.build_case(slow))
    assert fast.stats["t_end_s"] < 0.15 * slow.stats["t_end_s"]
    assert a["speed_BL_per_s"] == pytest.approx(b["speed_BL_per_s"], rel=5e-3)
    assert a["efficiency"] == pytest.approx(b["efficiency"], abs=5e-3)
    assert a["traveling_index"] == pytest.approx(b["traveling_index"], abs=1e-2)
    # the restart's fixed point is the periodic orbit itself: over the 80 s run's last 12
    # cycles its predicted change averages to zero. Single cycles scatter (measured: up to
    # 4.2e-3 at 5 Hz, where the cycle's change of momentum is a small difference of two
    # velocities; 0.4-1.7e-3 in the stiff case, 2026-12-23), docs/model-choices.md §14.4.
    ch, T = slow.chain, slow.params.period_s
    rel = []
    for k in range(len(slow.t_cycle) - 12, len(slow.t_cycle)):
        sel = (slow.t >= slow.t_cycle[k - 1] - 1e-9) & (slow.t <= slow.t_cycle[k] + 1e-9)
        x, y = ch.com(slow.y[sel][:, :ch.nq])
        d = np.array([x[-1] - x[0], y[-1] - y[0]])
        U = float(np.hypot(*d)) / T
        rel.append(force_free_speed_change(ch, slow.t[sel], slow.y[sel], d / np.hypot(*d), U) / U)
    assert abs(np.mean(rel)) < 0.5 * p.steady_tol, rel


def test_remaining_speed_change_sees_a_slow_approach():
    """The steady criterion's prediction (docs/model.md §4.3): a geometric approach with span
    ratio r leaves d2 r/(1-r) to go; noise about a converged value (not monotone) counts as
    its last change; a ratio >= 0.95 (a steady drift) counts as 19 spans of it."""
    U_inf, a, r = 0.3, 0.01, 0.85
    U = [U_inf - a * r**j for j in range(3)]
    remaining = (U_inf - U[2]) / U[2]
    assert remaining_speed_change(*U) == pytest.approx(remaining, rel=1e-12)
    assert abs(U[2] - U[1]) / U[2] < 0.3 * remaining          # the last change alone is small
    assert remaining_speed_change(1.0, 1.001, 1.0005) == pytest.approx(0.0005 / 1.0005)
    assert remaining_speed_change(1.0, 1.001, 1.002) == pytest.approx(19 * 0.001 / 1.002)
    assert remaining_speed_change(1.0, 1.0, 1.0) == 0.0


def test_simulate_cases_writes_what_simulate_writes(tmp_path):
    """`eelpipe simulate-cases` (one ensemble) and `eelpipe simulate` (one case per process)
    write the same variables for every case."""
    ids = ["E100000_D0.01_f2_mu3000_N40_water", "E1e+06_D0.05_f3_mu3000_N40_water"]
    sets = ["--set", "t_max_s=0.6", "--set", "avg_cycles=1"]
    run = [sys.executable, "-m", "eelpipe.cli"]
    subprocess.run([*run, "simulate-cases", *ids, *sets, "--quiet", "--out-dir",
                    str(tmp_path / "many")], check=True)
    for cid, args in zip(ids, (["--E-Pa", "100000", "--D", "0.01", "--freq-Hz", "2"],
                               ["--E-Pa", "1e+06", "--D", "0.05", "--freq-Hz", "3"]),
                         strict=True):
        one = tmp_path / f"{cid}.nc"
        subprocess.run([*run, "simulate", *args, *sets, "--quiet", "--out", str(one)],
                       check=True)
        a, b = io.read_case(tmp_path / "many" / f"{cid}.nc"), io.read_case(one)
        assert set(a.variables) == set(b.variables)
        for name in a.variables:
            np.testing.assert_array_equal(a[name].values, b[name].values, err_msg=name)
        assert a.attrs["status"] == b.attrs["status"]


def test_simulate_cases_refuses_a_case_axis_in_set_and_a_non_canonical_id(tmp_path):
    run = [sys.executable, "-m", "eelpipe.cli", "simulate-cases"]
    res = subprocess.run([*run, "E100000_D0.01_f2_mu3000_N40_water", "--set", "E_Pa=5",
                          "--out-dir", str(tmp_path)], capture_output=True, text=True,
                         check=False)
    assert res.returncode == 2 and "E_Pa" in res.stderr
    res = subprocess.run([*run, "E1e5_D0.01_f2_mu3000_N40_water", "--out-dir", str(tmp_path)],
                         capture_output=True, text=True, check=False)
    assert res.returncode == 2 and "E100000_D0.01_f2_mu3000_N40_water" in res.stderr


def test_a_body_that_does_not_swim_ends_stationary_with_its_metrics():
    """The steady test's absolute floor (steady_floor_BL_per_s, docs/model.md §4.3): without
    muscle drive the body does not move, and the run ends 'stationary' after three span
    points, with metrics (speed ~ 0), instead of running to t_max_s as 'not_steady'."""
    p = ModelParams(D=0.0, t_max_s=20.0)
    res = simulate_case(p)
    assert res.status == "stationary", res.message
    assert "does not swim" in res.message
    assert res.t_cycle[-1] == pytest.approx(3.0)        # cycle 3 m (m = 1 at 1 Hz)
    m = io.scalar_metrics(casedata.build_case(res))
    assert abs(m["speed_BL_per_s"]) < 1e-3
    # the floor off: the same run cannot be declared steady by the relative test
    res0 = simulate_case(p.replace(steady_floor_BL_per_s=0.0, t_max_s=4.0))
    assert res0.status != "stationary"


@pytest.mark.slow
def test_a_slow_body_still_accelerating_is_not_stationary():
    """The floor needs the predicted final speed below it too: a soft, weakly driven body at
    3 Hz swims at 0.008 BL/s after 2.3 s and still accelerates (a first version of the floor
    stopped it there as 'stationary'); it reaches its steady state at ~0.045 BL/s (E = 3 kPa)
    and ~0.020 BL/s (E = 2 kPa), twice the floor."""
    from eelpipe.model.params import parse_case_id

    p = ModelParams().replace(**parse_case_id("E3000_D0.03_f3_mu3000_N40_water"))
    res = simulate_case(p)
    assert res.status == "ok", res.message
    # the second version (prediction from cycle 2 m + 1) was fooled by the start-up cycle here
    p = ModelParams().replace(**parse_case_id("E2000_D0.03_f3_mu3000_N40_water"))
    res = simulate_case(p)
    assert res.status == "ok", res.message
    U = io.scalar_metrics(casedata.build_case(res))["speed_BL_per_s"]
    assert 1.5 * p.steady_floor_BL_per_s < U
