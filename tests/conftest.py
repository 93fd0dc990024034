import signal
from functools import cache

import numpy as np
import pytest

from slosh.plant import Plant
from slosh.vehicle.schedule import Schedule


def random_case(rng, plant):
    """A random state, input and parameter set with every load active."""
    n = plant.modes
    quat = rng.normal(size=4)
    x = np.concatenate([
        [rng.uniform(-1e4, 1e4), rng.uniform(-1e3, 1e3), rng.uniform(-4e4, 0)],
        quat / np.linalg.norm(quat),
        rng.uniform(-300, 300, 3),
        rng.uniform(-0.5, 0.5, 3),
        rng.uniform(-0.3, 0.3, 2 * n),
        rng.uniform(-1, 1, 2 * n),
    ])
    u = rng.uniform(-0.1, 0.1, 2)
    values = dict(
        m=rng.uniform(1e4, 1e5), I_xx=rng.uniform(1e4, 1e5), I_yy=rng.uniform(1e5, 1e6),
        I_zz=rng.uniform(1e5, 1e6), T=rng.uniform(1e5, 2e6), x_g=rng.uniform(-15, -2),
        S_ref=rng.uniform(1, 10), C_A=rng.uniform(0.1, 0.5), C_N_alpha=rng.uniform(1, 4),
        x_cp=rng.uniform(-5, 15), rho=rng.uniform(0.01, 1.2), wind_x=rng.uniform(-20, 20),
        wind_y=rng.uniform(-20, 20), wind_z=rng.uniform(-5, 5), g0=9.80665, R_e=6.371e6,
    )
    for i in range(1, n + 1):
        values.update({
            f"m_s{i}": rng.uniform(100, 5000), f"x_s{i}": rng.uniform(-10, 10),
            f"omega_y{i}": rng.uniform(1, 8), f"omega_z{i}": rng.uniform(1, 8),
            f"zeta_y{i}": rng.uniform(0, 0.1), f"zeta_z{i}": rng.uniform(0, 0.1),
        })
    return x, u, plant.params(**values)


def pytest_collection_modifyitems(items):
    """The tests marked ``long`` first. pytest-xdist's worksteal (pyproject.toml) splits the list in two and lets a
    worker that runs out take the tail of the other's share: the short tests fill in around the long ones and no
    worker is left running a long test alone at the end."""
    items.sort(key=lambda item: item.get_closest_marker("long") is None)


@pytest.fixture(scope="session", params=[1, 2], ids=["1mode", "2modes"])
def plant(request):
    return Plant(modes=request.param)


@cache
def shared_schedule(name):
    """One Schedule per vehicle for the whole pytest run (flying its trajectory is the slow part); never modified."""
    return Schedule(name)


@pytest.fixture(scope="session")
def default_schedule():
    return shared_schedule("default")


@pytest.fixture(scope="session")
def textbook_schedule():
    return shared_schedule("textbook")


class Flew(BaseException):
    """Raised where a flight would begin: a refusal must come before (it is not an Exception, so the
    command line's handler of internal errors does not catch it)."""


@pytest.fixture
def no_flight(monkeypatch):
    """The nominal trajectory cannot be flown: an input refused after that work fails the test with Flew."""
    import slosh.vehicle.schedule as schedule

    def fly(*args, **kwargs):
        raise Flew("the nominal trajectory was flown: the input was not refused before the work")

    monkeypatch.setattr(schedule, "fly", fly)


_nominals = {}


@pytest.fixture(scope="module")
def nominal_once():
    """Within a module, :func:`slosh.campaign.batch.nominal` of a campaign is computed once in this process (its
    schedule, design and PID-alone flight are the slow part of a small campaign): the same campaign file text and
    label get the object the first call made, as a campaign's client ships its one nominal to every worker."""
    import slosh.campaign.batch as batch

    compute = batch.nominal

    def nominal(campaign):
        key = (campaign.digest, campaign.label)
        if key not in _nominals:
            _nominals[key] = compute(campaign)
        return _nominals[key]

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(batch, "nominal", nominal)
        yield


def default_sigint():
    """``preexec_fn`` of a child that a test interrupts as Ctrl-C does: SIGINT back to its default action.

    A shell without job control starts background commands with SIGINT ignored, and a child inherits that: its
    Python would then install no KeyboardInterrupt handler and the signal would do nothing (a CI job started with
    ``&`` is such a parent)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
