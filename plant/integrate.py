"""Integrators for the fast state, kept apart from the model (python-control style).

The fast state is five plain floats: at 288,000 steps per simulated 8 h a
numpy array per stage would cost more than the physics itself.
"""
from __future__ import annotations

from typing import Callable


def heun_step(terms: Callable, t: float, x: tuple, u: tuple, p, dt: float) -> tuple:
    """Explicit trapezoidal (Heun) RK2 step for f = terms(...)[0:5]; second order."""
    k1 = terms(t, x, u, p)
    x1 = (x[0] + dt * k1[0], x[1] + dt * k1[1], x[2] + dt * k1[2], x[3] + dt * k1[3], x[4] + dt * k1[4])
    k2 = terms(t + dt, x1, u, p)
    h = 0.5 * dt
    return (x[0] + h * (k1[0] + k2[0]), x[1] + h * (k1[1] + k2[1]), x[2] + h * (k1[2] + k2[2]),
            x[3] + h * (k1[3] + k2[3]), x[4] + h * (k1[4] + k2[4]))


def rk4_step(terms: Callable, t: float, x: tuple, u: tuple, p, dt: float) -> tuple:
    """Classical RK4 step (reference for tests)."""
    def add(a, k, s):
        return tuple(a[i] + s * k[i] for i in range(5))
    k1 = terms(t, x, u, p)
    k2 = terms(t + dt / 2, add(x, k1, dt / 2), u, p)
    k3 = terms(t + dt / 2, add(x, k2, dt / 2), u, p)
    k4 = terms(t + dt, add(x, k3, dt), u, p)
    return tuple(x[i] + dt / 6 * (k1[i] + 2 * k2[i] + 2 * k3[i] + k4[i]) for i in range(5))
