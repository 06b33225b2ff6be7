"""Ensemble integration (integrate.simulate_cases): several cases in one run, each with its own
step control, give exactly the numbers each case gets alone."""

import numpy as np
import pytest

from eelpipe.model.params import ModelParams
from eelpipe.run.integrate import simulate_case, simulate_cases

T_END_S = 0.4
#: different E, D, f (one ensemble), a different N (its own ensemble), no water
CASES = [ModelParams(), ModelParams(E_Pa=1e6, D=0.05, freq_Hz=3.0),
         ModelParams(E_Pa=2e3, D=0.18, freq_Hz=1.0), ModelParams(E_Pa=6e3, freq_Hz=5.0),
         ModelParams(n_links=20, freq_Hz=2.0), ModelParams(fluid=False, freq_Hz=2.0)]


def _same(a, b):
    assert a.status == b.status and a.message == b.message
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.y, b.y)            # bit for bit
    np.testing.assert_array_equal(a.y_cycle, b.y_cycle)
    for k in ("nfev", "njev", "nlu", "n_steps", "n_rejected", "n_newton_fail"):
        assert a.stats[k] == b.stats[k], k


@pytest.fixture(scope="module")
def alone():
    return [simulate_case(p, t_end_s=T_END_S) for p in CASES]


def test_a_case_gets_the_same_bits_alone_in_a_pair_and_in_a_batch(alone):
    batch = simulate_cases(CASES, t_end_s=T_END_S)
    for a, b in zip(alone, batch, strict=True):
        _same(a, b)
    pair = simulate_cases(CASES[1:3], t_end_s=T_END_S)
    for a, b in zip(alone[1:3], pair, strict=True):
        _same(a, b)
    # the order of the batch does not matter either
    rev = simulate_cases(CASES[::-1], t_end_s=T_END_S)
    for a, b in zip(alone, rev[::-1], strict=True):
        _same(a, b)


@pytest.mark.parametrize("chunk", [1, 3])
def test_stage_systems_in_chunks_give_the_same_bits(alone, monkeypatch, chunk):
    """The stage systems are assembled and factored a few cases at a time
    (eelpipe.model.newton.STAGE_CHUNK, 8): with chunks of 1 or 3 the 4-case ensemble of the
    N = 40 water cases spans several chunks, and every case still gets the bits it has alone."""
    from eelpipe.model import newton

    monkeypatch.setattr(newton, "STAGE_CHUNK", chunk)
    batch = simulate_cases(CASES, t_end_s=T_END_S)
    for a, b in zip(alone, batch, strict=True):
        _same(a, b)


def test_a_case_that_stops_early_leaves_its_batch_mates_alone(alone):
    """A case that folds stops; the others run on unchanged (bits as alone)."""
    fold = ModelParams(E_Pa=2e3, D=0.18, buckling_rule="fold", psi_fold_rad=0.2)
    alone_fold = simulate_case(fold, t_end_s=T_END_S)
    assert alone_fold.status == "buckled"
    batch = simulate_cases([CASES[0], fold, CASES[1]], t_end_s=T_END_S)
    _same(batch[1], alone_fold)
    _same(batch[0], alone[0])
    _same(batch[2], alone[1])


def test_reference_solver_is_refused_in_an_ensemble():
    with pytest.raises(ValueError, match="reference"):
        simulate_cases([ModelParams(solver="reference")])


# ---- the steady stop and the speed restart inside a batch -------------------------------------
# The fixed-end-time tests above never reach the code that runs only without t_end_s: the speed
# restart (integrate._CaseRun._restart -> EnsembleRadau.restart of some cases of the batch) and
# the steady stop (the case retires while its batch-mates run on). Here a case does both, beside
# two cases of other cost that end at other times. Half-second spans (steady_span_s = 0.5, so
# m = 1 cycle at 2 Hz) make the restarts come from 0.5 s on; measured alone (MODEL_VERSION 9,
# force-balance restarts): the target stops steady at 3.5 s after its last restart at 2.0 s
# (246 steps), the 3 Hz mate (m = 2) stops steady at 4.67 s after its last restart at 2.33 s,
# the 1 Hz mate restarts at 1.0 s and runs to its t_max_s = 2.5 s (not_steady, last whole cycle
# at 2 s); 15 s for this test. With EnsembleRadau.restart() mutated to also clear every
# batch-mate's step history (h_abs_old, err_old) this test fails (the 1 Hz mate takes 222 steps
# in the batch instead of its 225 alone) while the t_end_s tests above pass. The window spans at
# least the half-second span too (analysis_span_s = 0.5, MODEL_VERSION 10's rule at this span):
# with MODEL_VERSION 11's one-cycle window the target and the 3 Hz mate both stop at 3.0 s, and
# the test needs them to retire at different times.
SPAN = {"steady_span_s": 0.5, "analysis_span_s": 0.5}
RESTART_TARGET = ModelParams(E_Pa=1e4, D=0.11, freq_Hz=2.0, **SPAN)
RESTART_MATES = [ModelParams(E_Pa=1e4, D=0.05, freq_Hz=3.0, **SPAN),
                 ModelParams(t_max_s=2.5, **SPAN)]


def _same_run(a, b):
    """Every output of the run bit for bit: samples, cycle states, status, counters, restarts."""
    _same(a, b)
    np.testing.assert_array_equal(a.t_cycle, b.t_cycle)
    assert a.stats.keys() == b.stats.keys()
    for k in a.stats.keys() - {"wall_time_s"}:
        np.testing.assert_array_equal(a.stats[k], b.stats[k], err_msg=k)   # NaN == NaN here


@pytest.mark.slow
def test_a_case_with_a_speed_restart_and_a_steady_stop_gets_the_same_bits_in_a_batch():
    cases = [RESTART_TARGET, *RESTART_MATES]
    alone = [simulate_case(p) for p in cases]
    target, mate3, mate1 = alone
    # what this test is about: the target restarts and stops on the steady criterion ...
    assert target.status == "ok" and target.message.startswith("steady after"), target.message
    assert np.isfinite(target.stats["speed_restart_t_s"])
    assert target.stats["speed_restart_dU_m_s"] != 0.0
    # ... while the 3 Hz mate runs on past the target's last restart, restarts itself before the
    # target stops and stops steady after it; the 1 Hz mate ends at t_max_s, after the target's
    # third cycle (1.5 s) and before its stop
    assert mate3.status == "ok" and mate3.message.startswith("steady after"), mate3.message
    assert target.stats["speed_restart_t_s"] < mate3.stats["t_end_s"]
    assert mate3.stats["speed_restart_t_s"] < target.stats["t_end_s"]
    assert mate1.status == "not_steady"
    assert mate1.stats["t_end_s"] > 3 * RESTART_TARGET.span_cycles * RESTART_TARGET.period_s
    ends = [r.stats["t_end_s"] for r in alone]
    assert mate1.stats["t_end_s"] < target.stats["t_end_s"] < mate3.stats["t_end_s"], ends
    batch = simulate_cases(cases)
    for a, b in zip(alone, batch, strict=True):
        _same_run(a, b)
    # and in the other order (the target last)
    rev = simulate_cases(cases[::-1])
    for a, b in zip(alone, rev[::-1], strict=True):
        _same_run(a, b)
