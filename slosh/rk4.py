"""Classical fourth-order Runge-Kutta step, the one integrator of the project.

Written against ``+``, ``*`` only, so the same step runs on NumPy arrays and on
CasADi SX (the compiled closed loop) alike.
"""

__all__ = ["rk4_step"]


def rk4_step(f, x, h):
    """One classical RK4 step of ``x_dot = f(x, tau)`` (parameters held over the step).

    Parameters
    ----------
    f : callable
        ``f(x, tau) -> x_dot``, same shape as ``x``; ``tau`` is the time since
        the start of the step (0, ``h/2`` or ``h``), for right-hand sides that
        depend on time.
    x : ndarray or casadi.SX, shape ``(n,)`` (or ``(n, B)`` for a batch)
    h : float
        Step, s.

    Returns
    -------
    ndarray or casadi.SX, shape of ``x``
        The state after the step.
    """
    k1 = f(x, 0.0)
    k2 = f(x + h / 2 * k1, h / 2)
    k3 = f(x + h / 2 * k2, h / 2)
    k4 = f(x + h * k3, h)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
