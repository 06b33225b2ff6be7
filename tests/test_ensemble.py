"""Ensemble integration (integrate.simulate_cases): several cases in one run, each with its own
step control, give exactly the numbers each case gets alone."""

import numpy as np
import pytest

from eelpipe.integrate import simulate_case, simulate_cases
from eelpipe.params import ModelParams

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
