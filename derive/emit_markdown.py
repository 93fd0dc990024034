"""The equations document: Markdown with LaTeX, to be read next to the paper."""

import sympy as sp

from .emitter import Emitter, header_lines

__all__ = ["EquationsEmitter"]

_MEANING = {
    "x_I": "position of O in I, downrange (m)", "y_I": "cross-range (m)", "z_I": "down (m); altitude h = -z_I",
    "q_w": "attitude quaternion, scalar part", "q_x": "quaternion, x", "q_y": "quaternion, y",
    "q_z": "quaternion, z", "u": "velocity of O, body x (m/s)", "v": "velocity of O, body y (m/s)",
    "w": "velocity of O, body z (m/s)", "p": "roll rate (rad/s)", "q": "pitch rate (rad/s)", "r": "yaw rate (rad/s)",
    "delta_p": "TVC pitch gimbal angle (rad)", "delta_y": "TVC yaw gimbal angle (rad)",
    "m": "rigid-part mass (kg)", "I_xx": "rigid-part roll inertia about O (kg m^2)",
    "I_yy": "rigid-part pitch inertia about O (kg m^2)", "I_zz": "rigid-part yaw inertia about O (kg m^2)",
    "T": "thrust (N)", "x_g": "gimbal station rel. O, + forward (m)", "S_ref": "reference area (m^2)",
    "C_A": "axial-force coefficient", "C_N_alpha": "normal-force slope (1/rad)",
    "x_cp": "centre of pressure rel. O, + forward (m)", "rho": "air density (kg/m^3)",
    "wind_x": "wind, inertial x (m/s)", "wind_y": "wind, inertial y (m/s)", "wind_z": "wind, inertial z (m/s)",
    "g0": "surface gravity (m/s^2)", "R_e": "Earth radius (m)",
    "dd_delta_p": "TVC pitch gimbal angular acceleration (rad/s^2)",
    "dd_delta_y": "TVC yaw gimbal angular acceleration (rad/s^2)",
    "S_e": "engine static moment about the gimbal, mass times CG distance aft (kg m)",
    "J_e": "engine inertia about the gimbal (kg m^2)",
}
_MODE_MEANING = {
    "e_y": "slosh displacement, body y (m)", "e_z": "slosh displacement, body z (m)",
    "de_y": "slosh rate, body y (m/s)", "de_z": "slosh rate, body z (m/s)",
    "m_s": "slosh mass (kg)", "x_s": "slosh station rel. O, + forward (m)",
    "omega_y": "slosh natural frequency, y (rad/s)", "omega_z": "slosh natural frequency, z (rad/s)",
    "zeta_y": "slosh damping ratio, y", "zeta_z": "slosh damping ratio, z",
    "eta": "bending modal coordinate (m)", "deta": "bending modal rate (m/s)",
    "M_b": "bending modal mass (kg)", "omega_b": "bending natural frequency (rad/s)",
    "zeta_b": "bending damping ratio", "phi_g": "bending mode shape at the gimbal",
    "sigma_g": "bending mode slope at the gimbal (1/m)", "sigma_gyro": "bending mode slope at the rate gyro (1/m)",
}


def _meaning(name):
    if name in _MEANING:
        return _MEANING[name]
    if name.startswith("phi_s"):
        slosh, bending = name[5:].split("_b")
        return f"bending mode {bending} shape at slosh mass {slosh}"
    if name.startswith(("eta", "deta", "M_b", "omega_b", "zeta_b", "phi_g", "sigma_g")):
        return _MODE_MEANING[name.rstrip("0123456789")] + f", bending mode {name[len(name.rstrip('0123456789')):]}"
    return _MODE_MEANING[name.rstrip("0123456789")] + f", mode {name[len(name.rstrip('0123456789')):]}"


def _symbol_names(eom):
    names = {}
    for s in eom.x + eom.u + eom.p:
        if s.name.startswith("de_"):
            names[s] = rf"\dot{{e}}_{{{s.name[3:]}}}"
        elif s.name.startswith("deta"):
            names[s] = rf"\dot{{\eta}}_{{{s.name[4:]}}}"
        elif s.name.startswith("dd_delta_"):
            names[s] = rf"\ddot{{\delta}}_{{{s.name[9:]}}}"
        elif s.name.startswith("phi_s"):
            names[s] = rf"\phi_{{s{s.name[5:].replace('_b', ',')}}}"
    for s, a in zip(eom.x[7:13] + eom.x[13 + 2 * eom.modes + eom.bending:], eom.accelerations):
        if s.name.startswith("de_"):
            names[a] = rf"\ddot{{e}}_{{{s.name[3:]}}}"
        elif s.name.startswith("deta"):
            names[a] = rf"\ddot{{\eta}}_{{{s.name[4:]}}}"
        else:
            names[a] = rf"\dot{{{s.name}}}"
    names.update({q: rf"Q_{{e_{{{q.name[4:]}}}}}" if q.name.startswith("Q_e_") else rf"Q_{{\eta_{{{q.name[5:]}}}}}"
                  for q in eom.Q_sym})
    names.update({sp.Symbol("C_N_alpha", real=True): r"C_{N\alpha}"})
    return names


class EquationsEmitter(Emitter):
    """Emit ``equations_<n>.md``."""

    def filename(self, name):
        return f"equations_{name}.md"

    def render(self, model, digest):
        eom, pitch = model.eom, model.pitch
        names = _symbol_names(eom)
        tex = lambda e: sp.latex(e, symbol_names=names)  # noqa: E731
        n, k = eom.modes, eom.bending
        nu = list(eom.x[7:13]) + list(eom.x[13 + 2 * n + k:])
        out = [f"<!-- {line} -->" for line in header_lines(digest, model.ops)]
        out += [
            f"# Equations of motion: launch vehicle with {n} slosh mode(s)"
            + (f" and {k} bending mode(s)" if k else ""),
            "",
            "Derived by SymPy from the energies with the quasi-coordinate Lagrange equations",
            "(Jafari, Khoshnood & Roshanian, eqs. 2-9). Frames, signs and names follow",
            "`docs/conventions.md`. Nothing here was typed by hand.",
            "",
            "## Symbols",
            "",
            "| symbol | code name | meaning |",
            "| --- | --- | --- |",
        ]
        out += [f"| ${tex(s)}$ | `{s.name}` | {_meaning(s.name)} |" for s in eom.x + eom.u + eom.p]
        out += [
            "",
            "Generalized loads: $F$ (force), $M$ (moment about O) and $Q_{e}$ (on the slosh",
            "coordinates); $g_B$ is gravity in body axes and $F_a$ the aerodynamic force.",
            "",
            "### The paper's matrices",
            "",
            "With $r_{0i} = [x_{si}, 0, 0]$ the neutral point of slosh mass *i* and",
            "$e_i = [0, e_{yi}, e_{zi}]$ its displacement, $\\rho_i = r_{0i} + e_i$:",
            "",
            "- $S = \\tilde r_{0}\\tilde r_{0}^T$: the slosh mass's inertia at its neutral point,",
            "  $m_s S$ adds $m_s x_s^2$ to the pitch and yaw entries of M.",
            "- $G = \\tilde e\\,\\tilde e^T$: the inertia of the displacement, the $m_s e^2$ terms of M.",
            "- $D$: the $r_0$-$e$ cross products, the $-m_s x_s e_y$ and $-m_s x_s e_z$ entries",
            "  of M (the rows of $\\omega$ with $\\omega$).",
            "- $\\Omega = \\mathrm{diag}(2 m_s \\zeta \\omega)$: the damping, "
            "$\\partial \\mathcal{D}/\\partial \\dot e$.",
            "- $K = \\mathrm{diag}(m_s \\omega^2)$: the stiffness, $\\partial U/\\partial e$.",
            "",
            "## Energies (paper eqs. 2, 4, 5)",
            "",
            f"$$T = {tex(eom.T)}$$",
            "",
            f"$$U = {tex(eom.U)}$$",
            "",
            f"$$\\mathcal{{D}} = {tex(eom.D)}$$",
            "",
        ]
        if k:
            out += _bending_section()
        groups = (
            ("Translation (paper eq. 8)", eom.translation, eom.F_sym),
            ("Rotation (paper eq. 9)", eom.rotation, eom.M_sym),
            ("Slosh (paper eq. 7)", eom.slosh, eom.Q_sym[:2 * n, :]),
        ) + ((("Bending", eom.elastic, eom.Q_sym[2 * n:, :]),) if k else ())
        for title, residual, loads in groups:
            out += [f"## {title}", ""]
            for k in range(residual.rows):
                out += [f"$${tex(sp.expand(residual[k] + loads[k]))} = {tex(loads[k])}$$", ""]
        out += ["## Generalized loads", ""]
        for sym, expr in zip(list(eom.F_sym) + list(eom.M_sym) + list(eom.Q_sym), eom.loads):
            out += [f"$${tex(sym)} = {tex(expr)}$$", ""]
        out += ["with", ""]
        for sym, expr in eom.load_terms.items():
            out += [f"$${tex(sym)} = {tex(expr)}$$", ""]
        out += [
            "## Mass-matrix form",
            "",
            "$M(e)\\,\\dot\\nu = f(x, u, p)$ with $\\nu = [" + ", ".join(tex(s) for s in nu) + "]$",
            "and $f = f_{inertial} + [F, M, Q_e]$.",
            "",
            "### M (upper triangle; M is symmetric)",
            "",
        ]
        for i in range(eom.M.rows):
            for j in range(i, eom.M.cols):
                out += [f"$$M_{{{i + 1},{j + 1}}} = {tex(eom.M[i, j])}$$", ""]
        out += ["### f_inertial", ""]
        for i in range(eom.f_inertial.rows):
            out += [f"$$f_{{{i + 1}}} = {tex(sp.expand(eom.f_inertial[i]))}$$", ""]
        out += ["## Kinematics", ""]
        rates = ["x_I", "y_I", "z_I", "q_w", "q_x", "q_y", "q_z"]
        for name, expr in zip(rates, eom.kinematics):
            out += [f"$$\\dot{{{tex(sp.Symbol(name, real=True))}}} = {tex(expr)}$$", ""]
        out += _pitch_section(pitch, tex)
        out += ["## Operation counts after CSE", "", "| function | ops |", "| --- | --- |"]
        out += [f"| `{name}` | {ops} |" for name, ops in model.ops.items()]
        out.append("")
        return "\n".join(out)


def _bending_section():
    return [
        "## The flexible structure (`docs/bending.md`)",
        "",
        "The structure deflects along body z by $w(x) = \\sum_j \\phi_j(x)\\,\\eta_j$ (pitch plane only). Its",
        "free-free modes carry no momentum, so the body axes are mean axes: $T$, $U$ and",
        "$\\mathcal{D}$ gain $\\frac{1}{2} M_{bj} \\dot\\eta_j^2$, $\\frac{1}{2} M_{bj} \\omega_{bj}^2 \\eta_j^2$ and",
        "$\\zeta_{bj} \\omega_{bj} M_{bj} \\dot\\eta_j^2$. Slosh mass *i* rides on its deflected tank station,",
        "$\\rho_i = [x_{si}, e_{yi}, e_{zi} + \\sum_j \\phi_{si,j} \\eta_j]$. The thrust acts at the deflected",
        "gimbal $[x_g, 0, \\sum_j \\phi_{gj} \\eta_j]$ with the pitch angle measured from the local axis,",
        "$\\delta_p + \\sum_j \\sigma_{gj} \\eta_j$; the engine's inertia reacts there with the force",
        "$S_e [0, -\\ddot\\delta_y, \\ddot\\delta_p]$ and the couple $J_e [0, \\ddot\\delta_p, \\ddot\\delta_y]$, on a",
        "section turned by $[0, -\\sum_j \\sigma_{gj} \\eta_j, 0]$. No aerodynamic load acts on the modes.",
        "$Q_{\\eta_j}$ is the generalized force on $\\eta_j$.",
        "",
    ]


def _pitch_section(pitch, tex):
    n = (len(pitch.states) - 2) // 2
    out = [
        "## Pitch-plane linearization (paper eq. 10)",
        "",
        "About $u = u_0$ with every other velocity, rate and slosh coordinate zero and",
        "$\\delta = 0$; thrust and drag act, gravity-attitude coupling is neglected. The",
        "reference accelerates along the axis at",
        "",
        f"$$a_x = {tex(pitch.a_x_definition)}$$",
        "",
        "and $E\\,\\dot x = A x + B \\delta_p$, $q = C x$, with $x = ["
        + ", ".join(tex(s) for s in pitch.states) + "]$.",
        "",
    ]
    for label, mat in (("E", pitch.E), ("A", pitch.A), ("B", pitch.B)):
        out += [f"$${label} = {tex(mat)}$$", ""]
    if pitch.B_dd is not None:
        out += [
            "The flexible model adds the gimbal's angular acceleration,",
            "$E\\,\\dot x = A x + B \\delta_p + B_{dd} \\ddot\\delta_p$, and reads the rate gyro, $y = C x$:",
            "",
            f"$$B_{{dd}} = {tex(pitch.B_dd)}$$",
            "",
            f"$$C = {tex(pitch.C)}$$",
            "",
            "$$\\frac{y}{\\delta_p} = \\frac{C\\,\\mathrm{adj}(sE - A)\\,(B + s^2 B_{dd})}{\\det(sE - A)}$$",
            "",
            f"a ratio of degree {2 * n + 3} over degree {2 * n + 2} in $s$ when the engine has inertia (improper:",
            "the actuator's own dynamics make the loop proper), formed numerically (`slosh.gnc.linear`).",
            "",
        ]
        return out
    if pitch.num is None:
        out += [
            "$$\\frac{q}{\\delta_p} = \\frac{C\\,\\mathrm{adj}(sE - A)\\,B}{\\det(sE - A)}$$",
            "",
            f"a ratio of degree {2 * n + 1} over degree {2 * n + 2} in $s$. Its coefficients are formed",
            "numerically from E, A and B (`slosh.gnc.linear`); expanding them symbolically swells.",
            "",
        ]
        return out
    out += [
        "$$\\frac{q}{\\delta_p} = \\frac{a_{n1} s^3 + a_{n2} s^2 + a_{n3} s + a_{n4}}"
        "{a_{d1} s^4 + a_{d2} s^3 + a_{d3} s^2 + a_{d4} s + a_{d5}}$$",
        "",
    ]
    out += [f"$$a_{{n{k + 1}}} = {tex(c)}$$\n" for k, c in enumerate(pitch.num)]
    out += [f"$$a_{{d{k + 1}}} = {tex(c)}$$\n" for k, c in enumerate(pitch.den)]
    return out
