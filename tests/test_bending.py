"""Bending modes: the finite-element beam against closed forms, the vehicle's beam, and its input rules."""

import numpy as np
import pytest
from conftest import shared_schedule
from scipy.optimize import brentq

import slosh.vehicle.schedule
from slosh.cli import main
from slosh.errors import InputError
from slosh.vehicle.bending import Beam, beam_mass, bending_modes
from slosh.vehicle.definition import VEHICLE_DIR, load, loads
from slosh.vehicle.mass_properties import mass_properties

L, EI, MU = 10.0, 2.0e6, 50.0  # uniform test beam: m, N m^2, kg/m
SOURCE = "vehicles/x.toml"
DEFAULT = (VEHICLE_DIR / "default.toml").read_text()
TEXTBOOK = (VEHICLE_DIR / "textbook.toml").read_text()


def roots(f, count, start=0.5, stop=20.0):
    """The first ``count`` roots of ``f`` above ``start``, bracketed on a fine grid and refined by brentq."""
    grid = np.arange(start, stop, 0.01)
    values = f(grid)
    brackets = np.flatnonzero(np.sign(values[:-1]) != np.sign(values[1:]))[:count]
    return np.array([brentq(f, grid[i], grid[i + 1], xtol=1e-14) for i in brackets])


def uniform(elements=80):
    return Beam([0.0, L], [EI, EI], [MU, MU], elements)


def frequency(beta_l, length=L):
    """omega = (beta L)^2 sqrt(EI / (m L^4)) of the uniform beam."""
    return beta_l**2 * np.sqrt(EI / (MU * length**4))


# cos(bL) cosh(bL) = 1, divided by cosh to keep it of order one
FREE_FREE = roots(lambda b: 1 / np.cosh(b) - np.cos(b), 3)


def test_free_free_roots_are_the_published_ones():
    np.testing.assert_allclose(FREE_FREE, [4.7300, 7.8532, 10.9956], atol=5e-5)


def test_uniform_free_free_beam_matches_the_closed_form():
    beam = uniform()
    modes = beam.modes(beam.mass, 3)
    error = modes.omega / frequency(FREE_FREE) - 1
    assert np.abs(error).max() < 0.005  # the target
    assert np.abs(error).max() < 1e-6  # what 80 Hermite elements give
    # shapes and slopes between the nodes, against cosh + cos - s (sinh + sin), scaled to 1 at the aft end
    x = np.array([0.0, 0.37, 2.2, 5.0, 6.91, L])
    for j, bl in enumerate(FREE_FREE):
        b = bl / L
        s = (np.cosh(bl) - np.cos(bl)) / (np.sinh(bl) - np.sin(bl))
        shape = (np.cosh(b * x) + np.cos(b * x) - s * (np.sinh(b * x) + np.sin(b * x))) / 2
        slope = b * (np.sinh(b * x) - np.sin(b * x) - s * (np.cosh(b * x) + np.cos(b * x))) / 2
        phi, sigma = beam.deflection(modes.vectors[:, j : j + 1], x)
        np.testing.assert_allclose(phi[0], shape, atol=1e-6)
        np.testing.assert_allclose(sigma[0], slope, atol=1e-5)
        # with |phi| = 2 at the free ends the modal mass is m L; here the ends are at 1
        assert modes.modal_mass[j] == pytest.approx(MU * L / 4, rel=1e-6)


def test_curvature_matches_the_closed_form_and_gives_the_moment_that_balances_the_inertia():
    """EI phi'' against the closed form; and at mid-span the bending moment of a freely vibrating mode is the
    moment of its inertia forces m omega^2 phi on the half beam aft of the cut (a second, integral route)."""
    beam = uniform()
    modes = beam.modes(beam.mass, 2)
    x = np.array([0.37, 2.2, 5.0, 6.91, 9.5])
    for j, bl in enumerate(FREE_FREE[:2]):
        b = bl / L
        s = (np.cosh(bl) - np.cos(bl)) / (np.sinh(bl) - np.sin(bl))
        exact = b**2 * (np.cosh(b * x) - np.cos(b * x) - s * (np.sinh(b * x) - np.sin(b * x))) / 2
        kappa = beam.curvature(modes.vectors[:, j : j + 1], x)[0]
        # cubic elements: the curvature is linear in each element, second order in h (h = L / 80)
        assert np.abs(kappa - exact).max() <= 1e-3 * np.abs(exact).max()
        xs = np.linspace(0.0, L / 2, 2001)
        phi, _ = beam.deflection(modes.vectors[:, j : j + 1], xs)
        inertia = np.trapezoid(MU * modes.omega[j] ** 2 * phi[0] * (L / 2 - xs), xs)
        moment = EI * beam.curvature(modes.vectors[:, j : j + 1], [L / 2])[0, 0]
        assert moment == pytest.approx(inertia, rel=2e-3, abs=2e-3 * abs(EI * exact).max())


def test_modes_are_mass_orthogonal_and_carry_no_momentum():
    beam = uniform()
    modes = beam.modes(beam.mass, 3)
    v, mass = modes.vectors, beam.mass
    gram = v.T @ mass @ v
    scale = np.sqrt(np.outer(np.diag(gram), np.diag(gram)))
    assert np.abs(gram / scale - np.eye(3)).max() < 1e-10
    np.testing.assert_allclose(np.diag(gram), modes.modal_mass, rtol=1e-12)
    # rigid translation (w = 1) and rotation (w = x, slope 1): no linear or angular momentum in an elastic mode
    rigid = np.zeros((2 * len(beam.nodes), 2))
    rigid[0::2, 0] = 1
    rigid[0::2, 1], rigid[1::2, 1] = beam.nodes - L / 2, 1
    coupling = rigid.T @ mass @ v / np.sqrt(np.outer(np.diag(rigid.T @ mass @ rigid), np.diag(gram)))
    assert np.abs(coupling).max() < 1e-10


def test_normalization_is_unit_largest_deflection_positive_aft():
    beam = Beam([0.0, 4.0, L], [EI, 3 * EI, EI / 2], [MU, 2 * MU, MU / 3], 60)
    modes = beam.modes(beam.mass + beam.point_mass([8.3], [400.0]), 4)
    deflection = modes.vectors[0::2]
    np.testing.assert_allclose(np.abs(deflection).max(axis=0), 1.0, rtol=1e-14)
    assert (deflection[0] > 0).all()
    np.testing.assert_allclose(np.diag(modes.vectors.T @ (beam.mass + beam.point_mass([8.3], [400.0]))
                                       @ modes.vectors), modes.modal_mass, rtol=1e-12)


def test_tip_mass_matches_the_frequency_equation():
    """Free-free beam with a point mass M at x = L (no rotary inertia). With w = A (cos + cosh) + B (sin + sinh),
    which frees x = 0, the end x = L has w'' = 0 and EI w''' = -omega^2 M w; the determinant is
    1 - cos l cosh l + mu l (sin l cosh l - cos l sinh l) = 0, l = beta L, mu = M / (m L)."""
    mu = 0.5
    lam = roots(lambda b: 1 / np.cosh(b) - np.cos(b) + mu * b * (np.sin(b) - np.cos(b) * np.tanh(b)), 3)
    assert 3.9266 < lam[0] < FREE_FREE[0]  # between the pinned-free and the free-free beam
    beam = uniform()
    modes = beam.modes(beam.mass + beam.point_mass([L], [mu * MU * L]), 3)
    np.testing.assert_allclose(modes.omega, frequency(lam), rtol=1e-6)


def test_mid_span_mass_inside_an_element():
    """A point mass M at mid-span, inside the middle one of 81 elements. Antisymmetric modes do not move it and
    keep their frequency. Symmetric ones: on the half beam 0 .. a = L/2, w'(a) = 0 and EI w'''(a) =
    -omega^2 (M/2) w(a), so (S - s)(C - c + mu l (s + S)) - (c + C)(s + S + mu l (c + C)) = 0, l = beta a,
    mu = M / (m L), with s, c, S, C the sine, cosine, sinh and cosh of l."""
    mu = 0.3

    def half(b):
        s, c, S, C = np.sin(b), np.cos(b), np.sinh(b), np.cosh(b)
        return ((S - s) * (C - c + mu * b * (s + S)) - (c + C) * (s + S + mu * b * (c + C))) / C**2

    lam = roots(half, 2)
    bare = uniform(81)
    loaded = bare.modes(bare.mass + bare.point_mass([L / 2], [mu * MU * L]), 3)
    # the shear jump at the mass falls inside an element, which converges more slowly than at a node
    np.testing.assert_allclose(loaded.omega[[0, 2]], frequency(2 * lam), rtol=1e-5)
    assert loaded.omega[1] == pytest.approx(bare.modes(bare.mass, 2).omega[1], rel=1e-8)  # rounding only


def test_mesh_convergence_is_fourth_order():
    beam = lambda n: Beam([0.0, L], [EI, EI / 4], [MU, MU / 2], n)  # noqa: E731 (a tapered beam, nested meshes)
    omega = np.array([(b := beam(n)).modes(b.mass, 3).omega for n in (10, 20, 40, 80)])
    assert (np.diff(omega, axis=0) < 0).all()  # conforming elements, consistent mass: upper bounds
    ratio = (omega[:-2] - omega[1:-1]) / (omega[1:-1] - omega[2:])
    assert (ratio > 2**3.5).all() and (ratio < 2**4.5).all()


def test_vehicle_mesh_convergence():
    vehicle = load("default")
    t = [0.0, 60.0, 150.0]
    fine = bending_modes(vehicle, t, elements=160).omega
    error = [np.abs(bending_modes(vehicle, t, elements=n).omega / fine - 1).max() for n in (10, 20, 40)]
    assert error[0] < 1e-3 and error[1] < 1e-4 and error[2] < 1e-5
    assert error[0] > 4 * error[1] > 16 * error[2]


def test_vehicle_beam_carries_the_rigid_parts_liquid():
    vehicle = load("default")
    b = vehicle.bending
    beam = Beam(b.station, b.EI, b.mass_per_length)
    x, m = b.station, b.mass_per_length
    h = np.diff(x)
    # the piecewise-linear table's mass and first moment, exactly
    dry = np.sum(h * (m[1:] + m[:-1]) / 2) + sum(p.mass for p in b.point_masses)
    dry_moment = (np.sum(h / 6 * (m[:-1] * (2 * x[:-1] + x[1:]) + m[1:] * (x[:-1] + 2 * x[1:])))
                  + sum(p.mass * p.station for p in b.point_masses))
    items = sum(i.mass for i in vehicle.structure)
    items_moment = sum(i.mass * i.x_cg for i in vehicle.structure)
    rigid = np.zeros((2 * len(beam.nodes), 2))
    rigid[0::2, 0] = 1
    rigid[0::2, 1], rigid[1::2, 1] = beam.nodes, 1
    for t in (0.0, 47.0, 120.0, 150.0):
        mp = mass_properties(vehicle, t)
        mass = beam_mass(vehicle, beam, t)
        total, moment = rigid[:, 0] @ mass @ rigid
        assert total == pytest.approx(mp.m - items + dry, rel=1e-12)
        assert moment == pytest.approx(mp.m * mp.x_cg - items_moment + dry_moment, rel=1e-12)
        modes = beam.modes(mass, 2)
        coupling = rigid.T @ mass @ modes.vectors
        assert np.abs(coupling).max() < 1e-10 * np.sqrt(total * modes.modal_mass.max()) * L


def test_default_vehicle_first_mode_is_that_of_a_real_stage():
    vehicle = load("default")
    modes = bending_modes(vehicle, np.linspace(0.0, vehicle.burn_time, 16))
    f1 = modes.omega[0] / (2 * np.pi)
    assert 2.0 < f1.min() and f1.max() < 6.0
    assert (np.diff(f1) > 0).all()  # the beam stiffens relative to its mass as propellant drains
    assert (modes.omega[1] > modes.omega[0]).all() and modes.shape_slosh.shape == (2, 2, 16)
    # the gimbal and the gyro lie on the beam; the mode shapes are bounded by the normalization
    assert np.abs(modes.shape_gimbal).max() <= 1 and np.abs(modes.shape_gyro).max() <= 1


def test_textbook_flies_rigid_and_says_so(capsys, monkeypatch):
    monkeypatch.setattr(slosh.vehicle.schedule, "Schedule", shared_schedule)
    vehicle = load("textbook")
    assert vehicle.elastic_modes == 0
    with pytest.raises(ValueError, match="flies rigid"):
        bending_modes(vehicle, 0.0)
    assert main(["vehicle", "show", "textbook"]) == 0
    assert "no bending structure: the vehicle flies rigid" in capsys.readouterr().out


LUMPED_BENDING = """
[[lumped.bending]]
omega        = [20.0, 30.0]
zeta         = [0.005, 0.01]
modal_mass   = [3000.0, 2000.0]
shape_gimbal = [1.0, 0.8]
slope_gimbal = [-0.05, -0.04]
shape_gyro   = [0.3, 0.2]
slope_gyro   = [0.1, 0.12]
shape_slosh  = [[0.2, 0.1]]
slope_slosh  = [[0.02, 0.03]]
"""


def test_lumped_tables_are_interpolated_in_time():
    vehicle = loads(TEXTBOOK + LUMPED_BENDING, SOURCE)
    assert vehicle.elastic_modes == 1
    modes = bending_modes(vehicle, [25.0, 150.0])
    np.testing.assert_allclose(modes.omega, [[22.5, 30.0]])
    np.testing.assert_allclose(modes.zeta, [[0.00625, 0.01]])
    np.testing.assert_allclose(modes.modal_mass, [[2750.0, 2000.0]])
    np.testing.assert_allclose(modes.slope_gyro, [[0.105, 0.12]])
    np.testing.assert_allclose(modes.shape_slosh, [[[0.175, 0.1]]])
    np.testing.assert_allclose(modes.slope_slosh, [[[0.0225, 0.03]]])


def test_show_prints_and_plots_the_bending_modes(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(slosh.vehicle.schedule, "Schedule", shared_schedule)  # the flight is the slow part
    png = tmp_path / "default.png"
    assert main(["vehicle", "show", "default", "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "2 bending mode(s)" in out and "fb1 Hz" in out and "sig2_gyro" in out and "phi1_s2" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# (base text, text to replace, replacement, field named, part of the rule)
STATIONS = "station         = [0.0,    27.5,   28.5,   36.0,   37.0,   45.0]"
EI_ROW = "EI              = [4.58e9, 4.58e9, 4.58e9, 4.58e9, 4.58e9, 4.58e9]"
MASS_ROW = "mass_per_length = [193.0,  193.0,  2350.0, 2350.0, 250.0,  250.0]"
BAD = [
    (DEFAULT, EI_ROW, "EI = [4.58e9, 0.0, 4.58e9, 4.58e9, 4.58e9, 4.58e9]", "bending.EI[1]", "> 0"),
    (DEFAULT, EI_ROW, "EI = [4.58e9, 4.58e9]", "bending.EI", "6 entries"),
    (DEFAULT, MASS_ROW, "mass_per_length = [-193.0, 193.0, 2350.0, 2350.0, 250.0, 250.0]",
     "bending.mass_per_length[0]", "> 0"),
    (DEFAULT, MASS_ROW, "mass_per_length = [1930.0, 1930.0, 23500.0, 23500.0, 2500.0, 2500.0]",
     "bending.mass_per_length", "structure's 30000 kg"),
    (DEFAULT, STATIONS, "station = [0.0, 27.5, 26.5, 36.0, 37.0, 45.0]", "bending.station[2]", "strictly increasing"),
    (DEFAULT, STATIONS, "station = [0.0, 27.5, 28.5, 36.0, 37.0, 46.0]", "bending.station[5]", "<= 45"),
    (DEFAULT, STATIONS, "station = [-1.0, 27.5, 28.5, 36.0, 37.0, 45.0]", "bending.station[0]", ">= 0"),
    (DEFAULT, STATIONS, "station = [1.0, 27.5, 28.5, 36.0, 37.0, 45.0]", "bending.station[0]", "reach the gimbal"),
    (DEFAULT, STATIONS, "station = [0.0, 5.0, 10.0, 15.0, 18.0, 20.0]", "bending.station[5]",
     "reach the top of tanks[0]"),
    (DEFAULT, STATIONS, "station = [0.0]", "bending.station", "at least 2"),
    (DEFAULT, "gyro_station = 28.0", "gyro_station = 46.0", "bending.gyro_station", "on the structure"),
    (DEFAULT, "station = 1.0 ", "station = 45.5 ", "bending.point_masses[0].station", "on the structure"),
    (DEFAULT, "mass = 2500.0 ", "mass = 0.0 ", "bending.point_masses[0].mass", "> 0"),
    (DEFAULT, "modes = 2  ", "modes = 0  ", "bending.modes", ">= 1"),
    (DEFAULT, "modes = 2  ", "modes = 11  ", "bending.modes", "<= 10"),
    (DEFAULT, "damping = 0.005              #", "damping = 1.0 #", "bending.damping", "< 1"),
    (DEFAULT, "gyro_station = 28.0", "gyro = 28.0", "bending.gyro", "unknown key"),
    (TEXTBOOK + LUMPED_BENDING, "omega        = [20.0, 30.0]", "omega = [20.0, 30.0, 40.0]",
     "lumped.bending[0].omega", "2 entries"),
    (TEXTBOOK + LUMPED_BENDING, "[3000.0, 2000.0]", "[3000.0, 0.0]", "lumped.bending[0].modal_mass[1]", "> 0"),
    (TEXTBOOK + LUMPED_BENDING, "[[0.2, 0.1]]", "[[0.2, 0.1], [0.3, 0.1]]", "lumped.bending[0].shape_slosh",
     "1 array(s), one per slosh mode"),
    (TEXTBOOK + LUMPED_BENDING, "[[0.02, 0.03]]", "[[0.02]]", "lumped.bending[0].slope_slosh[0]",
     "2 numbers, one per time"),
    (TEXTBOOK + LUMPED_BENDING, "[[0.2, 0.1]]", '[[0.2, "x"]]', "lumped.bending[0].shape_slosh[0][1]", "a number"),
    (TEXTBOOK + LUMPED_BENDING, "shape_gyro   = [0.3, 0.2]\n", "", "lumped.bending[0].shape_gyro", "required"),
]


@pytest.mark.parametrize("base, old, new, field, rule", BAD, ids=[case[3] for case in BAD])
def test_bad_bending_input_names_file_field_value_rule(base, old, new, field, rule):
    assert base.count(old) == 1
    with pytest.raises(InputError) as error:
        loads(base.replace(old, new), SOURCE)
    message = str(error.value)
    assert error.value.field == field and rule in error.value.rule
    assert message.startswith(f"{SOURCE}: {field} = ") and "\n" not in message


def test_bad_bending_table_exits_2_with_one_line(tmp_path, capsys):
    bad = tmp_path / "x.toml"
    bad.write_text(DEFAULT.replace("gyro_station = 28.0", "gyro_station = 46.0"))
    assert main(["vehicle", "show", str(bad)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err == f"{bad}: bending.gyro_station = 46.0: must lie on the structure, stations 0 .. 45 m\n"
