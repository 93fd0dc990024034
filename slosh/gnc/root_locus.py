"""Root-locus branches of a sampled loop: each closed-loop pole followed from its open-loop pole as the gain rises.

"The closed-loop pole nearest the open-loop slosh pole" picks the wrong pole once
a notch or a filter puts its own poles close by. Following the branch from gain 0
(where the closed-loop poles are the open-loop ones) to gain 1, matching each
step's eigenvalues by least total distance, does not
(:func:`slosh.gnc.stability.slosh_dampings` and the flexible margins use it).
"""

import numpy as np
from scipy.optimize import linear_sum_assignment

from slosh.gnc import sampled_loop

__all__ = ["track", "match", "CLEAR"]

#: Smallest gap between a pole's nearest and second-nearest candidate for which the nearest one is taken as
#: the assignment: far above the rounding of the costs, so it is the unique optimum the assignment solver finds.
CLEAR = 1e-9


def match(previous, eig, upper):
    """The eigenvalues that continue each row's poles: the assignment of least total distance.

    Where every pole's nearest eigenvalue is its own and nearer by :data:`CLEAR`
    than any other, that is the unique optimum and is taken without the solver;
    the other rows go to ``scipy.optimize.linear_sum_assignment``.

    Parameters
    ----------
    previous : ndarray of complex, shape ``(T, m)``
        The poles at the last step, ``m`` per row.
    eig : ndarray of complex, shape ``(T, s)``
        Every eigenvalue at this step, ``s >= m`` per row.
    upper : bool
        Match only the eigenvalues with ``imag >= 0`` (one of each conjugate pair).

    Returns
    -------
    ndarray of complex, shape ``(T, m)``
        Column ``j`` continues column ``j`` of ``previous``.
    """
    cost = np.abs(previous[:, :, None] - eig[:, None, :])
    if upper:
        cost[np.broadcast_to(eig.imag[:, None, :] < 0, cost.shape)] = np.inf
    nearest = np.argmin(cost, axis=2)
    best = np.take_along_axis(cost, nearest[:, :, None], axis=2)[:, :, 0]
    np.put_along_axis(cost, nearest[:, :, None], np.inf, axis=2)
    clear = np.all(cost.min(axis=2) - best > CLEAR, axis=1)
    clear &= np.all(np.diff(np.sort(nearest, axis=1), axis=1) > 0, axis=1)
    out = np.take_along_axis(eig, nearest, axis=1).astype(complex)
    for j in np.flatnonzero(~clear):
        e = eig[j][eig[j].imag >= 0] if upper else eig[j]
        rows, cols = linear_sum_assignment(np.abs(previous[j][:, None] - e[None, :]))
        out[j] = e[cols[np.argsort(rows)]]
    return out


def track(loop, start, steps=100):
    """Follow the closed-loop poles that start at ``start`` as the loop gain goes 0 -> 1.

    The eigenvalues of every time are one batched call per gain step, matched
    to the last step's poles by :func:`match`.

    Parameters
    ----------
    loop : tuple of ndarray
        ``(A, B, C, D)`` of the sampled loop batched over ``T`` times
        (:func:`slosh.gnc.sampled_loop.loop_matrices`).
    start : ndarray of complex, shape ``(T, m)``
        The open-loop poles to follow, in the z-plane (e.g. the slosh poles ``exp(s dt)``).
    steps : int
        Gain steps from 0 to 1.

    Returns
    -------
    tracked : ndarray of complex, shape ``(T, m)``
        Where each branch ends at gain 1.
    closed : ndarray of complex, shape ``(T, s)``
        Every closed-loop pole at gain 1.
    """
    current = match(start, np.linalg.eigvals(loop[0]), upper=False)
    for k in np.linspace(0, 1, steps + 1)[1:]:
        eig = np.linalg.eigvals(sampled_loop.closed_loop_matrix(loop, k))
        current = match(current, eig, upper=True)
    return current, eig
