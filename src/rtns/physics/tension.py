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


@njit(cache=True, inline="always")
def tension(law_id, params, axial_stiffness, strain, strain_rate):
    """Tension (N) of one element: zero when slack (eq. 39); eq. (41) scales the contracting branch by a.

    ``params`` is the law's parameter row as a tuple of floats (scalars, not an array view: passing arrays
    into a kernel costs reference counting on every call), ``strain`` = (l - l0)/l0, ``strain_rate`` =
    (dl/dt)/l0, ``axial_stiffness`` = EA.
    """
    # written without early returns: strains hover around zero in slack spans, and unpredictable branches
    # cost more than the arithmetic
    force = axial_stiffness * max(strain, 0.0)
    if law_id == PAPER_HYSTERESIS and strain_rate < 0.0:
        force *= params[0]
    return force
