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
    for j in range(1, plant.bending + 1):  # the default vehicle's first mode near max q, no engine inertia
        values.update({f"M_b{j}": 7800.0, f"omega_b{j}": 2 * np.pi * 3.4 * j, f"zeta_b{j}": 0.005,
                       f"phi_g{j}": 0.69, f"sigma_g{j}": -0.02, f"sigma_gyro{j}": 0.049})
        values.update({f"phi_s{i}_b{j}": 0.3 for i in range(1, plant.modes + 1)})
    if plant.bending:
        values.update(S_e=0.0, J_e=0.0)
    x = np.zeros(len(plant.state_names))
    x[2], x[3], x[5], x[7], x[9], x[11] = -8000.0, np.cos(0.5), np.sin(0.5), 400.0, 5.0, -0.02
    x[13:13 + 2 * plant.modes] = 0.01
    u = np.array([0.01, 0.0] + [0.0, 0.0] * bool(plant.bending))  # a flexible plant also takes the gimbal accelerations
    return x, u, plant.params(**values)
