import numpy as np
import pytest

from eelpipe.results.metrics import (
    body_frame,
    dominant_frequency,
    lighthill_efficiency,
    mean_speed,
    wave_speed,
)


def test_wave_speed_of_a_synthetic_travelling_wave():
    L, f, lam = 0.2, 2.0, 0.9 * 0.2
    s = np.linspace(0, L, 41)
    t = np.arange(0, 3 / f, 1e-3)                          # 3 whole periods
    A = 0.01 + 0.05 * (s / L) ** 2
    Y = A[:, None] * np.sin(2 * np.pi * (s[:, None] / lam - f * t[None, :]))
    assert wave_speed(Y, s, t, f, 0.2 * L, 0.9 * L) == pytest.approx(f * lam, rel=1e-6)


def test_lighthill_efficiency():
    assert lighthill_efficiency(0.60, 1.05) == pytest.approx(0.7857, abs=1e-4)
    assert np.isnan(lighthill_efficiency(0.5, float("nan")))


def test_dominant_frequency():
    dt = 1e-3
    t = np.arange(5001) * dt                                  # 5 s, both ends sampled
    x = 0.3 * np.sin(2 * np.pi * 1.0 * t) + 0.1 * np.sin(2 * np.pi * 2.0 * t)
    assert dominant_frequency(x, dt) == pytest.approx(1.0, abs=1e-9)
    assert dominant_frequency(0.1 * np.cos(2 * np.pi * 3.0 * t + 0.4), dt) == pytest.approx(3.0,
                                                                                           abs=1e-9)


@pytest.mark.parametrize("f_Hz", [0.5, 1.0, 5.0])
def test_dominant_frequency_of_one_cycle_with_a_drift(f_Hz):
    """The analysis window is one cycle by default (MODEL_VERSION 11): the lateral COM velocity
    (at f) and the forward one (at 2 f, riding on an accelerating mean) are resolved exactly, as
    the harmonics of the window. The Hann-tapered peak search of MODEL_VERSION <= 10 ignored
    everything below 1.5 / window and put the first at 1.5 f."""
    n = 400
    dt = 1.0 / (f_Hz * n)
    t = np.arange(n + 1) * dt                                  # one period, both ends sampled
    phase = 2 * np.pi * f_Hz * t
    lateral = 0.02 * np.sin(phase + 0.3) + 0.004 * np.sin(3 * phase)
    forward = 0.1 + 0.5 * f_Hz * t + 0.003 * np.cos(2 * phase + 1.0) + 0.001 * np.sin(phase)
    assert dominant_frequency(lateral, dt) == pytest.approx(f_Hz, rel=1e-12)
    assert dominant_frequency(forward, dt) == pytest.approx(2 * f_Hz, rel=1e-12)
    # a quadratic drift is taken out whole: no oscillation is left, and on top of a periodic
    # signal the periodic part comes back (minus its mean)
    from eelpipe.results.metrics import window_oscillation
    drift = 0.1 + 0.5 * f_Hz * t - 2.0 * (f_Hz * t) ** 2
    np.testing.assert_allclose(window_oscillation(drift), 0.0, atol=1e-12)
    np.testing.assert_allclose(window_oscillation(lateral + drift),   # to the end slopes'
                               lateral[:-1] - lateral[:-1].mean(), atol=1e-6)  # differences
    assert dominant_frequency(forward - 2.0 * (f_Hz * t) ** 2, dt) == pytest.approx(2 * f_Hz)
    assert np.isnan(dominant_frequency(lateral[:4], dt))         # too short to say


def test_mean_speed_and_body_frame():
    U, e = mean_speed(np.array([0.1, 0.0]), np.array([0.04, 0.08]), 2.0)
    assert pytest.approx(0.05) == U
    np.testing.assert_allclose(e, [-0.6, 0.8])
    px = np.array([[0.0, 1.0]])
    py = np.array([[0.0, 0.0]])
    bx, by = body_frame(px, py, np.array([0.0]), np.array([0.0]), np.array([1.0, 0.0]))
    np.testing.assert_allclose(bx, [[0.0, 1.0]])
    np.testing.assert_allclose(by, [[0.0, 0.0]])


def test_remove_body_line_takes_out_rigid_yaw_and_heave_only():
    """cod_frame = body_line (model §7 A23): a rigid rotation and translation of every snapshot
    is removed exactly; a travelling wave keeps its travelling index (within the small change
    of removing its own best-fit line)."""
    from eelpipe.results import cod
    from eelpipe.results.metrics import remove_body_line

    L, f = 0.2, 1.0
    s = np.linspace(0, L, 41)
    t = np.arange(0, 2 / f, 2e-3)
    X = np.repeat(s[:, None], t.size, axis=1)
    heave = 0.01 * np.sin(2 * np.pi * f * t)
    yaw = 0.1 * np.cos(2 * np.pi * f * t)
    rigid = heave[None, :] + yaw[None, :] * (X - 0.4 * L)
    np.testing.assert_allclose(remove_body_line(X, rigid), 0.0, atol=1e-15)
    A = 0.01 * (0.2 + (s / L) ** 2)
    wave = A[:, None] * np.sin(2 * np.pi * (s[:, None] / (0.8 * L) - f * t[None, :]))
    zeta_wave, _ = cod.travelling_index(wave)
    zeta_sum, _ = cod.travelling_index(wave + rigid)
    zeta_line, _ = cod.travelling_index(remove_body_line(X, wave + rigid))
    zeta_line_wave, _ = cod.travelling_index(remove_body_line(X, wave))
    assert zeta_line == pytest.approx(zeta_line_wave, abs=1e-9)   # the rigid part is gone
    assert abs(zeta_sum - zeta_wave) > 0.05                       # it mattered in the COM frame
