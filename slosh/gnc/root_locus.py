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

__all__ = ["track", "match", "unambiguous", "CLEAR", "MAX_STRIDE", "AMBIGUITY"]

#: Smallest gap between a pole's nearest and second-nearest candidate for which the nearest one is taken as
#: the assignment: far above the rounding of the costs, so it is the unique optimum the assignment solver finds.
CLEAR = 1e-9

#: Most grid points one gain step of :func:`track` strides.
MAX_STRIDE = 16

#: A strided step is taken when each pole's nearest eigenvalue is nearer than this fraction of its second-nearest.
AMBIGUITY = 0.25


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

    The gains are points of the grid ``i / steps``; a step may stride several of
    them while it is :func:`unambiguous`, and halves back towards one grid step
    where it is not, so the branches are those the whole grid would follow at a
    fraction of its eigenvalue calls. The eigenvalues of every time are one
    batched call per gain, matched to the last gain's poles by :func:`match`.

    Parameters
    ----------
    loop : tuple of ndarray
        ``(A, B, C, D)`` of the sampled loop batched over ``T`` times
        (:func:`slosh.gnc.sampled_loop.loop_matrices`).
    start : ndarray of complex, shape ``(T, m)``
        The open-loop poles to follow, in the z-plane (e.g. the slosh poles ``exp(s dt)``).
    steps : int
        Points of the gain grid from 0 to 1.

    Returns
    -------
    tracked : ndarray of complex, shape ``(T, m)``
        Where each branch ends at gain 1.
    closed : ndarray of complex, shape ``(T, s)``
        Every closed-loop pole at gain 1.
    """
    current = match(start, np.linalg.eigvals(loop[0]), upper=False)
    i, stride = 0, MAX_STRIDE
    while i < steps:
        j = min(i + stride, steps)
        eig = np.linalg.eigvals(sampled_loop.closed_loop_matrix(loop, j / steps))
        if stride > 1 and not unambiguous(current, eig):
            stride //= 2
            continue
        current, i, stride = match(current, eig, upper=True), j, min(2 * stride, MAX_STRIDE)
    return current, eig


def unambiguous(previous, eig):
    """Whether every pole's nearest eigenvalue (``imag >= 0``) is nearer than :data:`AMBIGUITY` times the next.

    Parameters
    ----------
    previous : ndarray of complex, shape ``(T, m)``
    eig : ndarray of complex, shape ``(T, s)``

    Returns
    -------
    bool
        True when each pole moved less than a fraction of the distance to any
        other candidate, so no nearby branch can have taken its place.
    """
    cost = np.abs(previous[:, :, None] - eig[:, None, :])
    cost[np.broadcast_to(eig.imag[:, None, :] < 0, cost.shape)] = np.inf
    two = np.sort(cost, axis=2)[:, :, :2]
    return bool(np.all(two[:, :, 0] < AMBIGUITY * two[:, :, 1]))
