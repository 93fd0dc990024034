"""Shared benchmark helpers: timing and the flight-like operating point."""

import os
import time

import numpy as np

REPEATS = int(os.environ.get("BENCH_REPEATS", "5"))  # at least 5 for the published figures


def timed(fn, repeats=REPEATS):
    """Median and spread of ``fn()`` wall times in seconds, and the last result."""
    times, result = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t0)
    return {"median": float(np.median(times)), "min": float(min(times)), "max": float(max(times))}, result


def typical_point(plant):
    """A flight-like state and parameter set: 8 km up, 400 m/s, thrust, gravity and aero on."""
    values = dict(m=6.0e4, I_xx=5e4, I_yy=5e6, I_zz=5e6, T=1.8e6, x_g=-12.0, S_ref=7.07, C_A=0.3,
                  C_N_alpha=2.5, x_cp=8.0, rho=0.4, wind_x=10.0, wind_y=0.0, wind_z=0.0, g0=9.80665, R_e=6.371e6)
    for i in range(1, plant.modes + 1):
        values.update({f"m_s{i}": 4000.0, f"x_s{i}": 3.0, f"omega_y{i}": 5.0, f"omega_z{i}": 5.0,
                       f"zeta_y{i}": 0.005, f"zeta_z{i}": 0.005})
    x = np.zeros(len(plant.state_names))
    x[2], x[3], x[5], x[7], x[9], x[11] = -8000.0, np.cos(0.5), np.sin(0.5), 400.0, 5.0, -0.02
    x[13:13 + 2 * plant.modes] = 0.01
    return x, np.array([0.01, 0.0]), plant.params(**values)
