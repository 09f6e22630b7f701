"""Tension laws of the force elements, eqs. (39)–(41).

One interface for every law: the configuration's law becomes an integer id and a row of parameters
(:func:`law_arrays`), and the kernel :func:`tension` maps (strain, strain rate, peak strain) to a tension.
A new law adds an id, its parameter row and one branch in :func:`tension`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

LINEAR = 0
PAPER_HYSTERESIS = 1

N_LAW_PARAMS = 4


def law_arrays(law) -> tuple[int, np.ndarray]:
    """(id, parameter row) of a configured tension law (a :mod:`rtns.config.schema` law model)."""
    params = np.zeros(N_LAW_PARAMS)
    if law.kind == "linear":
        return LINEAR, params
    if law.kind == "paper_hysteresis":
        params[0] = law.hysteresis_coefficient
        return PAPER_HYSTERESIS, params
    raise ValueError(f"unknown tension law {law.kind!r}")


@njit(cache=True)
def tension(law_id, params, axial_stiffness, strain, strain_rate):
    """Tension (N) of one element: zero when slack (eq. 39); eq. (41) scales the contracting branch by a.

    ``strain`` = (l - l0)/l0, ``strain_rate`` = (dl/dt)/l0, ``axial_stiffness`` = EA.
    """
    if strain <= 0.0:
        return 0.0
    force = axial_stiffness * strain
    if law_id == PAPER_HYSTERESIS and strain_rate < 0.0:
        force *= params[0]
    return force
