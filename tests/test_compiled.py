"""slosh.compiled: native code equals the CasADi VM, the disk cache is reused, no compiler falls back."""

import os
import subprocess
import sys
import warnings

import casadi as ca
import numpy as np
import pytest

import slosh.compiled as sc
from slosh.compiled import CompilerWarning, compiled
from slosh.plant import Plant

needs_cc = pytest.mark.skipif(sc.find_compiler() is None, reason="no C compiler on this machine")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A fresh, empty cache directory for one test."""
    monkeypatch.setenv("SLOSH_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache"


@pytest.fixture(scope="module")
def shared_cache(tmp_path_factory):
    path = tmp_path_factory.mktemp("cache")
    old = os.environ.get("SLOSH_CACHE")
    os.environ["SLOSH_CACHE"] = str(path)
    yield path
    if old is None:
        del os.environ["SLOSH_CACHE"]
    else:
        os.environ["SLOSH_CACHE"] = old


def random_point(plant, rng):
    """A random but physical state, input and parameter vector."""
    n = plant.modes
    quat = rng.normal(size=4)
    x = np.concatenate([
        rng.uniform(-1e4, 1e4, 2), [-rng.uniform(0, 5e4)], quat / np.linalg.norm(quat),
        [rng.uniform(50, 2000)], rng.uniform(-30, 30, 2), rng.uniform(-0.5, 0.5, 3),
        rng.uniform(-0.2, 0.2, 2 * n), rng.uniform(-1, 1, 2 * n),
    ])
    u = rng.uniform(-0.1, 0.1, 2)
    values = dict(m=rng.uniform(1e4, 1e5), I_xx=rng.uniform(1e4, 1e5), I_yy=rng.uniform(1e6, 1e7),
                  I_zz=rng.uniform(1e6, 1e7), T=rng.uniform(0, 3e6), x_g=rng.uniform(-20, -5),
                  S_ref=rng.uniform(1, 10), C_A=rng.uniform(0.1, 0.5), C_N_alpha=rng.uniform(1, 4),
                  x_cp=rng.uniform(-10, 10), rho=rng.uniform(0, 1.2), wind_x=rng.uniform(-30, 30),
                  wind_y=rng.uniform(-30, 30), wind_z=rng.uniform(-5, 5), g0=9.80665, R_e=6.371e6)
    for i in range(1, n + 1):
        values.update({f"m_s{i}": rng.uniform(100, 5000), f"x_s{i}": rng.uniform(-10, 10),
                       f"omega_y{i}": rng.uniform(1, 10), f"omega_z{i}": rng.uniform(1, 10),
                       f"zeta_y{i}": rng.uniform(0, 0.05), f"zeta_z{i}": rng.uniform(0, 0.05)})
    return x, u, plant.params(**values)


@needs_cc
@pytest.mark.parametrize("modes", [1, 2])
def test_compiled_rhs_equals_vm(modes, shared_cache):
    plant = Plant(modes=modes)
    vm = plant.casadi_rhs
    native = compiled(vm)
    assert native is not vm
    assert native.name_in() == vm.name_in() and native.name_out() == vm.name_out()
    rng = np.random.default_rng(modes)
    for _ in range(50):
        x, u, p = random_point(plant, rng)
        want = np.array(vm(x, u, p)).ravel()
        got = np.array(native(x, u, p)).ravel()
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


@needs_cc
def test_compiled_mapaccum_equals_vm(shared_cache):
    plant = Plant(modes=1)
    f = plant.casadi_rhs
    x, u, p = (ca.SX.sym(n, k) for n, k in (("x", 17), ("u", 2), ("p", 22)))
    h = 0.01
    k1 = f(x, u, p)
    k2 = f(x + h / 2 * k1, u, p)
    k3 = f(x + h / 2 * k2, u, p)
    k4 = f(x + h * k3, u, p)
    step = ca.Function("rk4_test", [x, u, p], [x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    flight = step.mapaccum("flight_test", 200, [0], [0])
    x0, u0, p0 = random_point(plant, np.random.default_rng(7))
    want = np.array(flight(x0, u0, p0))
    got = np.array(compiled(flight)(x0, u0, p0))
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())


@needs_cc
def test_second_call_hits_the_cache(cache):
    f = Plant(modes=1).casadi_rhs
    before = dict(sc.stats)
    compiled(f)
    libraries = list(cache.glob("*.so"))
    assert len(libraries) == 1 and libraries[0].name.startswith(f.name() + "_")
    assert sc.stats["compiles"] == before["compiles"] + 1
    mtime = libraries[0].stat().st_mtime_ns
    again = compiled(f)
    assert sc.stats["compiles"] == before["compiles"] + 1
    assert sc.stats["hits"] == before["hits"] + 1
    assert list(cache.glob("*")) == libraries  # no second library, no leftover temporary file
    assert libraries[0].stat().st_mtime_ns == mtime
    assert float(again(np.ones(17), np.zeros(2), np.ones(22))[0]) == float(f(np.ones(17), np.zeros(2), np.ones(22))[0])


@needs_cc
def test_another_process_reuses_the_library(cache):
    f = Plant(modes=1).casadi_rhs
    compiled(f)
    library = next(cache.glob("*.so"))
    mtime = library.stat().st_mtime_ns
    code = ("import slosh.compiled as sc; from slosh.plant import Plant; "
            "sc.compiled(Plant(modes=1).casadi_rhs); print(sc.stats['compiles'], sc.stats['hits'])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env=dict(os.environ, SLOSH_CACHE=str(cache)))
    assert out.stdout.split() == ["0", "1"]
    assert library.stat().st_mtime_ns == mtime


@needs_cc
def test_two_processes_compiling_at_once(cache):
    code = ("import sys, slosh.compiled as sc; from slosh.plant import Plant; "
            "import numpy as np; f = sc.compiled(Plant(modes=2).casadi_rhs); "
            "print(float(f(np.ones(21), np.zeros(2), np.ones(28))[0]))")
    env = dict(os.environ, SLOSH_CACHE=str(cache))
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True, env=env)
             for _ in range(2)]
    outs = [proc.communicate()[0] for proc in procs]
    assert [proc.returncode for proc in procs] == [0, 0]
    assert outs[0] == outs[1]
    assert len(list(cache.glob("*.so"))) == 1
    assert list(cache.glob(".build-*")) == []


def test_fallback_without_a_compiler(cache, tmp_path, monkeypatch):
    empty = tmp_path / "empty-bin"
    empty.mkdir()
    monkeypatch.setenv("PATH", str(empty))
    monkeypatch.delenv("CC", raising=False)
    monkeypatch.setattr(sc, "_warned_no_compiler", False)
    assert sc.find_compiler() is None
    f = Plant(modes=1).casadi_rhs
    with pytest.warns(CompilerWarning, match="no C compiler"):
        assert compiled(f) is f
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert compiled(f) is f  # warned once only
    assert not cache.exists()


def test_fallback_when_cc_names_no_program(cache, monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-slosh")
    monkeypatch.setattr(sc, "_warned_no_compiler", False)
    f = Plant(modes=1).casadi_rhs
    with pytest.warns(CompilerWarning):
        assert compiled(f) is f


def test_failing_compiler_raises(cache, monkeypatch):
    monkeypatch.setenv("CC", "false")
    if sc.find_compiler() is None:
        pytest.skip("no `false` program")
    with pytest.raises(RuntimeError, match="failed"):
        compiled(Plant(modes=1).casadi_rhs)
    assert list(cache.glob("*")) == []


def test_rejects_a_non_function():
    with pytest.raises(TypeError, match="casadi.Function"):
        compiled(lambda x: x)


def test_cache_dir_precedence(monkeypatch, tmp_path):
    monkeypatch.setenv("SLOSH_CACHE", str(tmp_path / "a"))
    assert sc.cache_dir() == tmp_path / "a"
    monkeypatch.delenv("SLOSH_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "b"))
    assert sc.cache_dir() == tmp_path / "b" / "slosh"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert sc.cache_dir() == sc.Path.home() / ".cache" / "slosh"
