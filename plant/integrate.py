"""Integrators for the fast state, kept apart from the model (python-control style).

Generic over the state record: any NamedTuple (or tuple) of floats whose
derivative function returns a sequence of the same length. The step for a given
length is generated once, unrolled (as ``collections.namedtuple`` generates its
methods): at 288,000 steps per simulated 8 h, a loop, ``zip`` or a numpy array
per stage would cost more than the physics itself. The new state keeps the
caller's record type and is built with ``tuple.__new__``, without the
keyword-parsing NamedTuple constructor.
"""
from __future__ import annotations

from functools import lru_cache
from typing import Callable, TypeVar

X = TypeVar("X", bound=tuple)
Stepper = Callable[[Callable, float, X, object, object, float], X]


@lru_cache(maxsize=None)
def heun_stepper(n: int) -> Stepper:
    """Explicit trapezoidal (Heun) RK2 step for states of length ``n``; second order.

    ``step(f, t, x, u, p, dt)`` advances dx/dt = f(t, x, u, p) by dt with u held:
    x1 = x + dt k1, x(t + dt) = x + dt/2 (k1 + k2). ``f`` may return any sequence
    of the state's length and must accept the stage state x1 as a plain tuple in
    the record's field order; the result has the type of ``x``.
    """
    if n < 1:
        raise ValueError(f"state length must be >= 1, got {n}")
    xs = [f"x{i}" for i in range(n)]
    k1s = [f"a{i}" for i in range(n)]
    k2s = [f"b{i}" for i in range(n)]
    lhs = "".join(f"{v}, " for v in xs)  # trailing comma: a one-element state unpacks too
    euler = "".join(f"{x} + dt * {a}, " for x, a in zip(xs, k1s))
    trapezoid = "".join(f"{x} + h * ({a} + {b}), " for x, a, b in zip(xs, k1s, k2s))
    src = (f"def heun_step_{n}(f, t, x, u, p, dt):\n"
           f"    {lhs} = x\n"
           f"    {''.join(a + ', ' for a in k1s)} = k1 = f(t, x, u, p)\n"
           f"    {''.join(b + ', ' for b in k2s)} = f(t + dt, ({euler}), u, p)\n"
           f"    h = 0.5 * dt\n"
           f"    return _new(type(x), ({trapezoid}))\n")
    namespace = {"_new": tuple.__new__}
    exec(compile(src, f"<heun_step_{n}>", "exec"), namespace)
    return namespace[f"heun_step_{n}"]


def heun_step(f: Callable, t: float, x: X, u, p, dt: float) -> X:
    """One Heun step of dx/dt = f(t, x, u, p) for a state of any length (see :func:`heun_stepper`)."""
    return heun_stepper(len(x))(f, t, x, u, p, dt)
