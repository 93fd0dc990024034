"""Symbolic derivation of the launch-vehicle / fuel-slosh equations of motion.

The energies (paper eqs. 2, 4, 5) are built in :mod:`.energies`, turned into
equations by the generic quasi-coordinate Lagrange operator of
:mod:`.quasi_lagrange` (paper eq. 6) with the loads of :mod:`.loads`, and put in
mass-matrix form by :mod:`.vehicle`.  The emitters write the result into
``generated/``; run ``make derive`` (``python -m slosh.derive``) to regenerate.
"""
