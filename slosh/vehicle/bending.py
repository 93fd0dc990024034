"""Bending modes of the vehicle: a free-free Euler–Bernoulli beam by finite elements.

At each time the vehicle without its slosh masses is a free-free beam along its
axis: bending stiffness ``EI(x)`` and mass per length ``m(x)`` from the
vehicle's ``[bending]`` table (linear between its stations), point masses such
as the engine, and the fixed (non-sloshing) liquid of every tank spread evenly
over the solid cylinder that :mod:`slosh.vehicle.mass_properties` gives it (the
fill height, centred at the SP-106 fixed-mass station), so that the beam
carries the same liquid mass and first moment as the rigid part. The slosh
masses are left out: in a flexible plant they are separate coordinates riding
on the deflected tank station.

The beam is meshed with Hermite cubic elements (deflection and slope at every
node), with consistent mass matrices; every table station is a node, so
Gauss–Legendre quadrature of four points integrates each element exactly
(the stiffness integrand is cubic and the mass integrand of degree seven).
SciPy's generalized symmetric eigensolver gives ``K v = omega^2 M v``; a
free-free beam has two rigid-body modes of zero frequency (translation and
rotation), which are skipped: the first elastic mode is the third eigenpair.
Euler–Bernoulli means no shear deformation and no rotary inertia of the
cross-sections; Timoshenko's estimate of what they would take off,
``1/2 (beta r)^2 (1 + E / (kappa G))`` with ``r`` the section's radius of
gyration, is 3.9 % for the default vehicle's first mode (``docs/bending.md``).

Normalization: each mode shape ``phi_j`` has its largest nodal deflection
equal to 1 in magnitude, with a positive deflection at the aft end of the
structure; the modal (generalized) mass is then ``M_j = phi_j^T M phi_j``, kg.
Deflection is along body ``z`` (the pitch plane; an axisymmetric vehicle has the
same modes in yaw), the slope ``sigma = d phi / dx`` is per metre of station,
+ forward.
"""

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from threadpoolctl import ThreadpoolController

from slosh.vehicle.mass_properties import fill_height, mass_properties, propellant_mass, tank_slosh

__all__ = ["ELEMENTS", "Beam", "BeamModes", "BendingModes", "bending_modes", "beam_mass"]

#: Elements of the vehicle's beam mesh (each table segment gets its share by length, at least one). Finer meshes
#: gain nothing in double precision: the frequencies of the default vehicle move by about 1e-6 from 80 to 160
#: elements, and rounding grows with the stiffness's spread of scales (about the fourth power of the count).
ELEMENTS = 80

_BLAS = ThreadpoolController()  # inspected once: each threadpool_limits() scans the loaded libraries again

_GAUSS_XI, _GAUSS_W = np.polynomial.legendre.leggauss(4)
_GAUSS_XI, _GAUSS_W = (_GAUSS_XI + 1) / 2, _GAUSS_W / 2  # on [0, 1], weights summing to 1


def _hermite(xi, h):
    """Hermite cubic shape functions at ``xi`` (in [0, 1]) of elements of length ``h``: N, dN/ds, d2N/ds2.

    Each has shape ``(4,) + broadcast(xi, h)``, in the order (w_1, theta_1, w_2, theta_2).
    """
    xi, h = np.broadcast_arrays(np.asarray(xi, float), np.asarray(h, float))
    n = np.array([1 - 3 * xi**2 + 2 * xi**3, h * (xi - 2 * xi**2 + xi**3), 3 * xi**2 - 2 * xi**3, h * (xi**3 - xi**2)])
    dn = np.array([(-6 * xi + 6 * xi**2) / h, 1 - 4 * xi + 3 * xi**2, (6 * xi - 6 * xi**2) / h, 3 * xi**2 - 2 * xi])
    ddn = np.array([(-6 + 12 * xi) / h**2, (-4 + 6 * xi) / h, (6 - 12 * xi) / h**2, (-2 + 6 * xi) / h])
    return n, dn, ddn


@dataclass(frozen=True)
class BeamModes:
    """Elastic modes of a free-free beam, lowest first.

    Attributes
    ----------
    omega : numpy.ndarray, shape (n_b,)
        Natural frequencies, rad/s.
    modal_mass : numpy.ndarray, shape (n_b,)
        ``phi_j^T M phi_j`` with the module's normalization, kg.
    vectors : numpy.ndarray, shape (2 n_nodes, n_b)
        Normalized mode shapes, nodal (deflection, slope) pairs, node 0 first.
    """

    omega: np.ndarray
    modal_mass: np.ndarray
    vectors: np.ndarray


class Beam:
    """A free-free Euler–Bernoulli beam meshed with Hermite cubic elements.

    Parameters
    ----------
    station : array_like, shape (k,)
        Strictly increasing stations, m, k >= 2; the beam spans the first to the last.
    EI : array_like, shape (k,)
        Bending stiffness at the stations, N m^2, > 0, linear between them.
    mass_per_length : array_like, shape (k,)
        Distributed mass at the stations, kg/m, >= 0, linear between them.
    elements : int
        Elements over the whole length, shared among the table's segments by their
        length (at least one each); every station is a node.

    Attributes
    ----------
    nodes : numpy.ndarray, shape (n_nodes,)
        Node stations, m.
    stiffness : numpy.ndarray, shape (2 n_nodes, 2 n_nodes)
        Stiffness matrix over the nodal (deflection, slope) pairs, node 0 first.
    mass : numpy.ndarray, shape (2 n_nodes, 2 n_nodes)
        Consistent mass matrix of ``mass_per_length`` alone, same ordering.
    """

    def __init__(self, station, EI, mass_per_length, elements=ELEMENTS):
        station = np.asarray(station, float)
        per = np.maximum(1, np.round(elements * np.diff(station) / (station[-1] - station[0])).astype(int))
        self.nodes = np.concatenate([np.linspace(a, b, k, endpoint=False) for a, b, k in
                                     zip(station[:-1], station[1:], per)] + [station[-1:]])
        self._start, self._length = self.nodes[:-1], np.diff(self.nodes)
        x = self._start[:, None] + self._length[:, None] * _GAUSS_XI  # (elements, gauss)
        n, _, ddn = _hermite(_GAUSS_XI, self._length[:, None])  # (4, elements, gauss)
        w = self._length[:, None] * _GAUSS_W
        self.stiffness = self._assemble(np.einsum("eg,ieg,jeg->eij", w * np.interp(x, station, EI), ddn, ddn))
        self.mass = self._assemble(np.einsum("eg,ieg,jeg->eij", w * np.interp(x, station, mass_per_length), n, n))

    def _assemble(self, blocks):
        """Global matrix of per-element 4 x 4 ``blocks``, shape (elements, 4, 4)."""
        size = 2 * len(self.nodes)
        dofs = 2 * np.arange(len(self._length))[:, None] + np.arange(4)
        out = np.zeros((size, size))
        np.add.at(out, (dofs[:, :, None], dofs[:, None, :]), blocks)
        return out

    def point_mass(self, station, mass):
        """Consistent mass matrix of point masses on the beam.

        Parameters
        ----------
        station : array_like, shape (k,)
            Stations, m, on the beam.
        mass : array_like, shape (k,)
            Masses, kg.

        Returns
        -------
        numpy.ndarray, shape (2 n_nodes, 2 n_nodes)
        """
        out = np.zeros_like(self.mass)
        for x, m in zip(np.atleast_1d(station), np.atleast_1d(mass)):
            dofs, n = self._at(x)
            out[np.ix_(dofs, dofs)] += m * np.outer(n, n)
        return out

    def segment_mass(self, start, end, mass_per_length):
        """Consistent mass matrix of a uniform mass per length over ``[start, end]``.

        Parameters
        ----------
        start, end : float
            Stations, m, ``start <= end``; the part off the beam is ignored.
        mass_per_length : float
            kg/m.

        Returns
        -------
        numpy.ndarray, shape (2 n_nodes, 2 n_nodes)
        """
        lo = np.clip(start, self._start, self._start + self._length)
        span = np.clip(end, self._start, self._start + self._length) - lo  # overlap with each element
        xi = (lo[:, None] + span[:, None] * _GAUSS_XI - self._start[:, None]) / self._length[:, None]
        n, _, _ = _hermite(xi, self._length[:, None])
        return self._assemble(np.einsum("eg,ieg,jeg->eij", mass_per_length * span[:, None] * _GAUSS_W, n, n))

    def _at(self, x):
        """Degrees of freedom of the element holding station ``x`` and the shape functions there."""
        e = int(np.clip(np.searchsorted(self.nodes, x, side="right") - 1, 0, len(self._length) - 1))
        n, _, _ = _hermite((x - self._start[e]) / self._length[e], self._length[e])
        return 2 * e + np.arange(4), n

    def modes(self, mass, count):
        """The first ``count`` elastic modes of the free-free beam with the mass matrix ``mass``.

        Parameters
        ----------
        mass : numpy.ndarray, shape (2 n_nodes, 2 n_nodes)
            Total consistent mass matrix (``self.mass`` plus any point or segment masses).
        count : int
            Elastic modes wanted, 1 <= count <= 2 n_nodes - 2.

        Returns
        -------
        BeamModes
        """
        # indices 0 and 1 are the rigid-body translation and rotation (zero frequency)
        with _BLAS.limit(limits=1, user_api="blas"):  # a few hundred unknowns: threads only contend
            eigenvalues, vectors = scipy.linalg.eigh(self.stiffness, mass, subset_by_index=[2, count + 1])
        # rounding leaves rigid motion in the vectors, about eps times the spread of the eigenvalues; an elastic
        # mode has none (no momentum), so it is projected out in the mass inner product
        rigid = np.zeros((len(vectors), 2))
        rigid[0::2, 0] = 1
        rigid[0::2, 1], rigid[1::2, 1] = self.nodes - self.nodes.mean(), 1
        vectors = vectors - rigid @ np.linalg.solve(rigid.T @ mass @ rigid, rigid.T @ mass @ vectors)
        deflection = vectors[0::2]
        vectors = vectors * (np.where(deflection[0] < 0, -1.0, 1.0) / np.abs(deflection).max(axis=0))
        return BeamModes(omega=np.sqrt(eigenvalues), modal_mass=np.einsum("ib,ij,jb->b", vectors, mass, vectors),
                         vectors=vectors)

    def deflection(self, vectors, station):
        """Shape and slope of mode ``vectors`` at stations on the beam (Hermite interpolation).

        Parameters
        ----------
        vectors : numpy.ndarray, shape (2 n_nodes, n_b)
            Nodal (deflection, slope) pairs of each mode, as :attr:`BeamModes.vectors`.
        station : array_like, shape (k,)
            Stations, m.

        Returns
        -------
        shape, slope : numpy.ndarray, shape (n_b, k)
            Deflection (as the vectors) and its slope, per metre.
        """
        station = np.atleast_1d(np.asarray(station, float))
        e = np.clip(np.searchsorted(self.nodes, station, side="right") - 1, 0, len(self._length) - 1)
        n, dn, _ = _hermite((station - self._start[e]) / self._length[e], self._length[e])  # (4, k)
        local = vectors[2 * e[:, None] + np.arange(4)]  # (k, 4, n_b)
        return np.einsum("ik,kib->bk", n, local), np.einsum("ik,kib->bk", dn, local)

    def curvature(self, vectors, station):
        """Curvature ``d2 phi / dx2`` of mode ``vectors`` at stations on the beam: ``EI`` times it is the
        bending moment per unit modal coordinate.

        Parameters
        ----------
        vectors : numpy.ndarray, shape (2 n_nodes, n_b)
            As :attr:`BeamModes.vectors`.
        station : array_like, shape (k,)
            Stations, m.

        Returns
        -------
        numpy.ndarray, shape (n_b, k)
            Per metre squared; linear along each element (cubic elements).
        """
        station = np.atleast_1d(np.asarray(station, float))
        e = np.clip(np.searchsorted(self.nodes, station, side="right") - 1, 0, len(self._length) - 1)
        _, _, ddn = _hermite((station - self._start[e]) / self._length[e], self._length[e])
        return np.einsum("ik,kib->bk", ddn, vectors[2 * e[:, None] + np.arange(4)])


@dataclass(frozen=True)
class BendingModes:
    """Elastic bending modes of a vehicle at the times ``t``, lowest first.

    Shapes and slopes follow the normalization of :mod:`slosh.vehicle.bending`
    (a lumped vehicle's tables carry their own).

    Attributes
    ----------
    t : numpy.ndarray, shape (n_t,)
        Flight time, s.
    omega : numpy.ndarray, shape (n_b, n_t)
        Natural frequencies, rad/s.
    zeta : numpy.ndarray, shape (n_b, n_t)
        Structural damping ratios.
    modal_mass : numpy.ndarray, shape (n_b, n_t)
        Generalized masses, kg.
    shape_gimbal, slope_gimbal : numpy.ndarray, shape (n_b, n_t)
        Mode shape (m per unit modal coordinate) and slope (1/m) at the gimbal.
    shape_gyro, slope_gyro : numpy.ndarray, shape (n_b, n_t)
        The same at the rate gyro.
    shape_slosh, slope_slosh : numpy.ndarray, shape (n_b, n_slosh, n_t)
        The same at each slosh mass's station, slosh modes in the schedule's order.
    """

    t: np.ndarray
    omega: np.ndarray
    zeta: np.ndarray
    modal_mass: np.ndarray
    shape_gimbal: np.ndarray
    slope_gimbal: np.ndarray
    shape_gyro: np.ndarray
    slope_gyro: np.ndarray
    shape_slosh: np.ndarray
    slope_slosh: np.ndarray


def bending_modes(vehicle, t, elements=ELEMENTS):
    """The vehicle's elastic modes at the times ``t``.

    Parameters
    ----------
    vehicle : slosh.vehicle.definition.Vehicle
        A flexible vehicle (``vehicle.elastic_modes > 0``).
    t : float or array_like, shape (n_t,)
        Flight time, s. A physical vehicle's beam is solved at every time; a lumped
        vehicle's tables are interpolated linearly, held outside their span.
    elements : int
        Beam elements (physical form).

    Returns
    -------
    BendingModes
        Arrays with a time axis of length ``n_t`` (1 for a scalar ``t``).

    Raises
    ------
    ValueError
        If the vehicle flies rigid.
    """
    t = np.atleast_1d(np.asarray(t, float))
    if not vehicle.elastic_modes:
        raise ValueError(f"vehicle {vehicle.name} has no bending structure: it flies rigid")
    if vehicle.form == "lumped":
        return _lumped(vehicle.lumped, t)
    b = vehicle.bending
    beam = Beam(b.station, b.EI, b.mass_per_length, elements)
    props = {name: np.zeros((b.modes, t.size)) for name in ("omega", "modal_mass", "shape_gimbal", "slope_gimbal",
                                                            "shape_gyro", "slope_gyro")}
    slosh_station = mass_properties(vehicle, t).slosh_station
    # an empty tank's slosh masses sit on its bottom, a station the beam holds
    slosh_station = np.clip(slosh_station, beam.nodes[0], beam.nodes[-1])
    shape_slosh, slope_slosh = np.zeros((2, b.modes, len(slosh_station), t.size))
    for k in range(t.size):
        modes = beam.modes(beam_mass(vehicle, beam, t[k]), b.modes)
        props["omega"][:, k], props["modal_mass"][:, k] = modes.omega, modes.modal_mass
        shape, slope = beam.deflection(modes.vectors, [vehicle.engine.gimbal_station, b.gyro_station])
        props["shape_gimbal"][:, k], props["shape_gyro"][:, k] = shape.T
        props["slope_gimbal"][:, k], props["slope_gyro"][:, k] = slope.T
        shape_slosh[:, :, k], slope_slosh[:, :, k] = beam.deflection(modes.vectors, slosh_station[:, k])
    return BendingModes(t=t, zeta=np.full((b.modes, t.size), b.damping), shape_slosh=shape_slosh,
                        slope_slosh=slope_slosh, **props)


def beam_mass(vehicle, beam, t):
    """Consistent mass matrix of a physical vehicle's beam at one time, slosh masses apart.

    Parameters
    ----------
    vehicle : slosh.vehicle.definition.Vehicle
        Physical form, with a ``bending`` table.
    beam : Beam
        The beam of ``vehicle.bending``.
    t : float
        Flight time, s.

    Returns
    -------
    numpy.ndarray, shape (2 n_nodes, 2 n_nodes)
        The dry mass per length, the point masses and the fixed liquid of every tank.
    """
    points = vehicle.bending.point_masses
    mass = beam.mass + beam.point_mass([p.station for p in points], [p.mass for p in points])
    for tank, analog, prop in zip(vehicle.tanks, tank_slosh(vehicle, t, 0.0), propellant_mass(vehicle, t)):
        h = float(fill_height(tank, prop))
        if h > 0:
            # the fixed liquid as mass_properties has it: the fill height centred at the fixed-mass station,
            # kept on the beam (a tank at the beam's end may push it past by a fraction of a metre)
            lo = max(tank.bottom + float(analog.fixed_height) - h / 2, beam.nodes[0])
            hi = min(lo + h, beam.nodes[-1])
            mass += beam.segment_mass(lo, hi, float(analog.fixed_mass) / (hi - lo))
    return mass


def _lumped(tables, t):
    """A lumped vehicle's bending tables at the times ``t``."""
    time = tables.time

    def at(name):
        return np.array([np.interp(t, time, getattr(mode, name)) for mode in tables.bending])

    def rows(name):
        return np.array([[np.interp(t, time, row) for row in getattr(mode, name)] for mode in tables.bending])

    return BendingModes(t=t, **{name: at(name) for name in ("omega", "zeta", "modal_mass", "shape_gimbal",
                                                            "slope_gimbal", "shape_gyro", "slope_gyro")},
                        shape_slosh=rows("shape_slosh"), slope_slosh=rows("slope_slosh"))
