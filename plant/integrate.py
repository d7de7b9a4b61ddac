"""Integrators for the fast state, kept apart from the model (python-control style).

Generic over the state record: any NamedTuple (or tuple) of floats, whose
derivative function returns a record of the same length. The new state is
built with ``tuple.__new__(type(x), ...)``, so it keeps the caller's record type
without the keyword-parsing NamedTuple constructor; at 288,000 steps per
simulated 8 h a numpy array per stage would cost more than the physics itself.
"""
from __future__ import annotations

from typing import Callable, TypeVar

X = TypeVar("X", bound=tuple)
_new = tuple.__new__


def heun_step(f: Callable, t: float, x: X, u, p, dt: float) -> X:
    """Explicit trapezoidal (Heun) RK2 step of dx/dt = f(t, x, u, p); second order."""
    cls = type(x)
    k1 = f(t, x, u, p)
    x1 = _new(cls, [a + dt * b for a, b in zip(x, k1)])
    k2 = f(t + dt, x1, u, p)
    h = 0.5 * dt
    return _new(cls, [a + h * (b + c) for a, b, c in zip(x, k1, k2)])
