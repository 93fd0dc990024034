# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Your own vehicle
#
# A vehicle is a TOML file (`docs/vehicles.md` lists every key). This tutorial writes one,
# looks at it with `slosh vehicle show`, follows its SP-106 slosh over the flight, trims and
# linearizes it at maximum dynamic pressure, and asks python-control for the Bode plot and
# the margins of its autopilot loop.
#
# The `slosh ...` commands below are what you would type in a terminal; `run` runs one and
# prints what it prints.

# %%
import shlex
import subprocess
import sysconfig
import tempfile
from pathlib import Path

import control
import matplotlib.pyplot as plt
import numpy as np

import slosh
from slosh.gnc.autopilot import LoopConfig
from slosh.gnc.design import design
from slosh.gnc.stability import open_loop

SLOSH = Path(sysconfig.get_path("scripts")) / "slosh"  # the console command installed with the package


def run(command):
    """Run ``slosh COMMAND`` as a terminal would, print its output, fail if it fails."""
    done = subprocess.run([SLOSH, *shlex.split(command)], capture_output=True, text=True)
    print(done.stdout + done.stderr, end="")
    done.check_returncode()


work = Path(tempfile.mkdtemp(prefix="slosh-vehicle-"))
print("working in", work)

# %% [markdown]
# ## The vehicle file
#
# A 2.4 m, 57 t two-tank stage with LOX forward of RP-1. Stations are measured from the base,
# forward; the tanks' slosh comes from their radius, fill and the axial acceleration (NASA
# SP-106), so the file gives geometry, not frequencies.

# %%
(work / "my_stage.toml").write_text('''\
form = "physical"
description = "my 2.4 m two-tank stage"

[vehicle]
length = 36.0        # m
diameter = 2.4       # m

[[structure]]
name = "upper stage + payload"
mass = 9000.0        # kg
x_cg = 28.0          # m, station of its CG
I_xx = 6480.0        # kg m^2 about its own CG
I_yy = 51240.0
I_zz = 51240.0

[[structure]]
name = "dry structure"
mass = 4500.0
x_cg = 10.0
I_xx = 6480.0
I_yy = 184700.0
I_zz = 184700.0

[[tanks]]
name = "LOX"
radius = 1.2         # m
bottom = 12.0        # m, station of the flat bottom
length = 7.0         # m
density = 1141.0     # kg/m^3
mass = 30000.0       # kg at lift-off
damping = 0.005      # slosh damping ratio

[[tanks]]
name = "RP-1"
radius = 1.2
bottom = 3.0
length = 5.0
density = 820.0
mass = 13000.0
damping = 0.005

[engine]
thrust = 9.0e5       # N
mass_flow = 300.0    # kg/s: burnout at 143 s
gimbal_station = 0.5 # m

[actuator]
gimbal_limit_deg = 6.0
rate_limit_deg_s = 20.0
natural_frequency = 30.0   # rad/s
damping = 0.7

[aero]
S_ref = 4.52                                              # m^2
mach      = [0.0,  0.6,  0.9,  1.0,  1.2,  1.5,  2.0,  3.0,  5.0,  8.0]
C_A       = [0.28, 0.27, 0.33, 0.42, 0.45, 0.40, 0.34, 0.28, 0.22, 0.20]
C_N_alpha = [2.3,  2.35, 2.5,  2.7,  2.8,  2.7,  2.55, 2.45, 2.4,  2.4]   # 1/rad
x_cp      = [21.2, 21.1, 20.8, 20.3, 20.2, 20.5, 20.8, 21.0, 21.2, 21.3] # m, station

[sensors]
gyro_noise_density = 5.0e-5  # rad/s/sqrt(Hz)
gyro_bias = 1.0e-4           # rad/s
sample_period = 0.01         # s: the autopilot's step

[pitch_program]
vertical_rise = 8.0
kick_deg = 3.0
kick_duration = 4.0
time      = [30.0, 60.0, 90.0, 120.0, 140.0]
pitch_deg = [75.0, 56.0, 43.0, 35.0, 30.0]
''')
run(f"vehicle show {work / 'my_stage.toml'}")

# %% [markdown]
# ## The slosh over the flight
#
# `slosh.Schedule` flies the nominal trajectory and gives every plant parameter against time.
# The `tank f` rows above are each tank's SP-106 spring-mass frequency *alone*; coupled to the
# rigid body in pitch, the slosh poles sit higher. `slosh.linearize` over an array of times
# gives those poles:

# %%
schedule = slosh.Schedule(work / "my_stage.toml")
t = np.linspace(schedule.t_start, schedule.t_end - 5.0, 40)
p = dict(zip(schedule.param_names, schedule.params(t)))
poles = slosh.linearize(schedule, t)

fig, axes = plt.subplots(1, 2, figsize=(11, 4))
for i, label in enumerate(schedule.mode_labels, start=1):
    line, = axes[0].plot(t, p[f"omega_z{i}"] / (2 * np.pi), label=f"{label}: tank alone (SP-106)")
    axes[0].plot(t, poles.slosh_frequency[:, i - 1], "--", color=line.get_color(), label=f"{label}: pole in pitch")
    axes[1].plot(t, p[f"m_s{i}"], label=label)
axes[0].set(xlabel="flight time (s)", ylabel="frequency (Hz)", title="slosh frequencies")
axes[1].set(xlabel="flight time (s)", ylabel="slosh mass (kg)", title="SP-106 slosh masses")
axes[0].legend(fontsize=8)
axes[1].legend(fontsize=8)
fig.tight_layout()

# %% [markdown]
# ## Trim and linearize at maximum dynamic pressure
#
# `slosh.linearize` gives python-control objects: `pitch_tf` and `pitch_tf_rigid` are `q/δ_p`
# with and without the slosh, `ss` the Jacobian of the full 6-DOF plant. On the command line,
# `slosh linearize --vehicle FILE --t T` prints the same transfer function, poles and zeros.

# %%
t_grid = np.linspace(schedule.t_start, schedule.t_end, 601)
t_max_q = float(t_grid[np.argmax(schedule.qbar(t_grid))])
trimmed = slosh.trim(schedule, t_max_q)
print(f"max q at {t_max_q:.1f} s: {schedule.qbar(t_max_q) / 1e3:.1f} kPa")
print(f"trim: gimbal {np.degrees(trimmed.delta_p):.3f} deg, angle of attack {np.degrees(trimmed.alpha_air):.3f} deg, "
      f"static slosh {np.round(trimmed.e_z * 1e3, 2)} mm")
lin = slosh.linearize(schedule, t_max_q)
print("unstable rigid pole (aerodynamic divergence):", round(lin.pitch_tf_rigid.poles().real.max(), 3), "1/s")
for label, f, zeta in zip(schedule.mode_labels, lin.slosh_frequency, lin.slosh_damping):
    print(f"{label}: slosh pole in pitch {f:.3f} Hz, damping {zeta:.4f}")

# %%
fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True, squeeze=False)
control.bode_plot([lin.pitch_tf_rigid, lin.pitch_tf], np.logspace(-1, 2, 1000), Hz=True, dB=True, ax=axes,
                  label=["rigid", "with slosh"])
fig.suptitle(f"q/δ_p at max q, t = {t_max_q:.1f} s")

# %% [markdown]
# ## The autopilot loop and its margins
#
# `slosh.gnc.design.design` places the PID gains on the rigid model; `open_loop` builds the
# sampled loop broken at the actuator (actuator, plant, gyro and bending filters, PID,
# computation delay). python-control reads the margins off its frequency response; the
# vehicle is aerodynamically unstable, so the loop has a gain-*reduction* margin as well.

# %%
config = LoopConfig(dt=schedule.vehicle.sensors.sample_period)
gains = design(schedule, config, times=[t_max_q])
kp, ki, kd = gains.at(t_max_q)
print(f"gains at max q: kp {kp:.3f}, ki {ki:.3f} 1/s, kd {kd:.3f} s")

nyquist = np.pi / config.dt
w = np.logspace(-2, np.log10(nyquist) - 0.01, 4000)
margins = {}
for name, tf in (("rigid", lin.pitch_tf_rigid), ("with slosh", lin.pitch_tf)):
    loop = control.frd(open_loop(tf, schedule.vehicle.actuator, (kp, ki, kd), config), w, name=name)
    gm, pm, _, w_gm, w_pm, _ = control.stability_margins(loop, returnall=True)
    margins[name] = loop
    print(f"{name}: gain margins {np.round(20 * np.log10(gm), 2)} dB at {np.round(w_gm, 2)} rad/s; "
          f"phase margins {np.round(pm, 1)} deg at {np.round(w_pm, 2)} rad/s")

# the margins the design checked with slosh's own sampled-loop code: the smallest gain increase and
# decrease to instability; python-control's frequency response must give the same
rigid_gm = control.stability_margins(margins["rigid"], returnall=True)[0]
print(f"design check: +{gains.margins.gm_db[0]:.2f} dB, -{gains.margins.gm_low_db[0]:.2f} dB, "
      f"{gains.margins.pm_deg[0]:.1f} deg")
assert np.isclose(20 * np.log10(rigid_gm[rigid_gm > 1].min()), gains.margins.gm_db[0], atol=0.05)
assert np.isclose(-20 * np.log10(rigid_gm[rigid_gm < 1].max()), gains.margins.gm_low_db[0], atol=0.05)

# %%
fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True, squeeze=False)
control.bode_plot(list(margins.values()), dB=True, ax=axes, label=list(margins))
fig.suptitle("the sampled loop broken at the actuator, max q")

# %%
import shutil  # noqa: E402

shutil.rmtree(work)
