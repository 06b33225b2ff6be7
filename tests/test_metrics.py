import numpy as np
import pytest

from eelpipe.metrics import (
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
    t = np.arange(0, 5.0, dt)
    x = 0.3 * np.sin(2 * np.pi * 1.0 * t) + 0.1 * np.sin(2 * np.pi * 2.0 * t)
    assert dominant_frequency(x, dt) == pytest.approx(1.0, abs=0.01)
    assert dominant_frequency(0.1 * np.cos(2 * np.pi * 3.0 * t + 0.4), dt) == pytest.approx(3.0,
                                                                                           abs=0.01)


def test_mean_speed_and_body_frame():
    U, e = mean_speed(np.array([0.1, 0.0]), np.array([0.04, 0.08]), 2.0)
    assert pytest.approx(0.05) == U
    np.testing.assert_allclose(e, [-0.6, 0.8])
    px = np.array([[0.0, 1.0]])
    py = np.array([[0.0, 0.0]])
    bx, by = body_frame(px, py, np.array([0.0]), np.array([0.0]), np.array([1.0, 0.0]))
    np.testing.assert_allclose(bx, [[0.0, 1.0]])
    np.testing.assert_allclose(by, [[0.0, 0.0]])
