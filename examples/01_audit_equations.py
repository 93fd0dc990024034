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
# # Audit the equations
#
# Every equation slosh integrates was derived by SymPy in `slosh.derive` and written into
# `slosh.generated` by a code generator. This tutorial derives the vehicle with **one** slosh
# mode, shows the energies (paper eqs. 2, 4, 5), the mass matrix of `M(e) ν̇ = f(x, u, p)`,
# the pitch transfer function `q/δ_p` (eq. 10), and checks two entries by hand. Then it
# evaluates the symbolic transfer function and the generated code at the same flight
# condition: they must be the same function.
#
# Symbols and frames are those of `docs/conventions.md`: `O` is the rigid part's centre of
# mass, `x` points forward, the slosh mass `i` sits at `[x_si, e_yi, e_zi]` in the body frame.

# %%
import matplotlib.pyplot as plt
import numpy as np
import sympy as sp
from slosh.derive.equations_of_motion import derive
from slosh.derive.pitch_linear import a_x_symbol, linearize_pitch, s_symbol, u0_symbol

import slosh

eom = derive(1)  # about two seconds: the quasi-Lagrange operator (eq. 6) on T - U with dissipation D
sym = {s.name: s for s in eom.x + eom.u + eom.p}

# %% [markdown]
# ## The energies
#
# Kinetic energy `T` of the rigid part plus the slosh mass (eq. 2), the spring potential `U`
# (eq. 4) and the Rayleigh dissipation `D` (eq. 5), as the derivation builds them:

# %%
eom.T

# %%
sp.Eq(sp.Symbol("U"), eom.U), sp.Eq(sp.Symbol("D"), eom.D)

# %% [markdown]
# ## The mass matrix
#
# The generalized speeds are `ν = [u, v, w, p, q, r, ė_y1, ė_z1]`; the mass matrix multiplies
# their rates:

# %%
print("nu_dot =", eom.accelerations)
eom.M

# %% [markdown]
# **Check by hand.** The slosh mass moves with velocity `V + ω × ρ + ė` with `ρ = [x_s, e_y, e_z]`.
# Its `z` component is `w + p e_y − q x_s + ė_z`, so `T` holds `½ m_s (w − q x_s + …)²` and
# the entry coupling `ẇ` and `q̇` is `∂²T/∂w∂q = −m_s x_s`: a slosh mass forward of `O`
# (`x_s > 0`) couples plunge and pitch negatively. The derived matrix and the second
# derivative of the derived energy must both say so:

# %%
w, q, m_s1, x_s1 = sym["w"], sym["q"], sym["m_s1"], sym["x_s1"]
by_hand = -m_s1 * x_s1
assert sp.expand(eom.M[2, 4] - by_hand) == 0
assert sp.expand(sp.diff(eom.T, w, q) - by_hand) == 0
eom.M[2, 4]

# %% [markdown]
# ## The pitch transfer function (10)
#
# Frozen in time about a straight flight at axial speed `u0`, the pitch plane is
# `E ẋ = A x + B δ_p` with `x = [w, q, e_z1, ė_z1]` (the slosh row is written per unit slosh
# mass). By Cramer's rule `q/δ_p = num(s)/den(s)` with `den = det(sE − A)`:

# %%
pitch = linearize_pitch(eom)
pitch.E, pitch.A, pitch.B

# %%
s = s_symbol
num = sum(c * s ** (len(pitch.num) - 1 - k) for k, c in enumerate(pitch.num))
den = sum(c * s ** (len(pitch.den) - 1 - k) for k, c in enumerate(pitch.den))
sp.Eq(sp.Symbol("q") / sp.Symbol("delta_p"), num / den)

# %% [markdown]
# `a_x` is the reference motion's axial acceleration:

# %%
sp.Eq(a_x_symbol, pitch.a_x_definition)

# %% [markdown]
# **Check by hand.** The leading coefficients are determinants of `E` (for `den`) and of `E`
# with its `q` column replaced by `B` (for `num`). In `E`, subtract `m_s1` times the slosh row
# `[1, −x_s1, 0, 1]` from the plunge row and add `m_s1 x_s1` times it to the pitch row: the
# rows become `[m, 0, 0, 0]` and `[0, I_yy, 0, 0]`, so `det E = m I_yy`. The same steps on the
# numerator's matrix, whose `q` column is `B = [T, −T x_g, 0, 0]`, give `−T x_g m`. Hence far
# above the slosh and the aerodynamics `q/δ_p → (−T x_g / I_yy) / s`: the gimbal's moment about
# `O` over the rigid part's inertia. The slosh mass is not in it: at high frequency the spring
# cannot move it.

# %%
m, I_yy, T, x_g = sym["m"], sym["I_yy"], sym["T"], sym["x_g"]
assert sp.expand(pitch.den[0] - m * I_yy) == 0
assert sp.expand(pitch.num[0] - (-T * x_g * m)) == 0
pitch.num[0] / pitch.den[0]

# %% [markdown]
# ## The derivation and the generated code agree
#
# Take the masses of the one-mode textbook vehicle (`vehicles/textbook.toml`) and give it an
# aerodynamic flight condition of our own (the textbook vehicle has none), then evaluate (10)
# from the SymPy coefficients and from `slosh.pitch_tf`, which runs the generated code of
# `slosh.generated.plant_1`:

# %%
params = dict(m=15000.0, I_yy=9.0e5, T=9.0e5, x_g=-6.0,  # kg, kg m^2, N, m: the textbook vehicle
              m_s1=1000.0, x_s1=3.0, omega_z1=2.0, zeta_z1=0.005,
              S_ref=7.0, C_N_alpha=2.5, x_cp=4.0, rho=0.4, C_A=0.3)  # m^2, 1/rad, m, kg/m^3: made up
u0 = 300.0  # m/s

values = {sym[name]: value for name, value in params.items()} | {u0_symbol: u0}
values[a_x_symbol] = float(pitch.a_x_definition.xreplace(values))
num_coefficients = [float(c.xreplace(values)) for c in pitch.num]
den_coefficients = [float(c.xreplace(values)) for c in pitch.den]

generated = slosh.pitch_tf(params, u0, modes=1)  # a control.TransferFunction
omega = np.logspace(-1, 3, 400)  # rad/s
from_sympy = np.polyval(num_coefficients, 1j * omega) / np.polyval(den_coefficients, 1j * omega)
from_code = generated(1j * omega)
print("largest relative difference:", np.max(np.abs(from_code - from_sympy) / np.abs(from_sympy)))
assert np.allclose(from_code, from_sympy, rtol=1e-9, atol=0)

# %%
high_frequency = -params["T"] * params["x_g"] / params["I_yy"]  # the hand check, rad/s^2
fig, ax = plt.subplots(figsize=(7, 4))
ax.loglog(omega, np.abs(from_sympy), lw=3, alpha=0.5, label="SymPy coefficients of (10)")
ax.loglog(omega, np.abs(from_code), "k", lw=1, label="slosh.pitch_tf (generated code)")
ax.loglog(omega, high_frequency / omega, "--", label=r"$-T x_g / (I_{yy}\,\omega)$, by hand")
ax.axvline(params["omega_z1"], color="0.6", lw=0.8)
ax.text(params["omega_z1"] * 1.05, ax.get_ylim()[0] * 3, "tank frequency", color="0.4")
ax.set(xlabel="ω (rad/s)", ylabel="|q / δ_p| (1/s)", title="Pitch transfer function, one slosh mode")
ax.legend()
fig.tight_layout()
