"""Physical consistency of a body's inertia: one test, with one tolerance rule, for the URDF loader, the
regressor's :meth:`liescrew.Robot.with_inertial_parameters` and identification.

A body is physically consistent when its mass is non-negative, a massless body has no first moment, its
rotational inertia about the centre of mass ``J_c`` is positive semidefinite and its principal moments
``I₁ ≤ I₂ ≤ I₃`` satisfy the triangle inequality ``I₁ + I₂ ≥ I₃`` (a density that is nowhere negative).

The tolerances are of rounding, relative to the largest principal moment, plus an absolute floor:

- a principal moment below ``−(PSD_RTOL · I₃ + INERTIA_ATOL)`` is a defect (not PSD);
- a triangle inequality broken by more than ``TRIANGLE_RTOL · I₃ + INERTIA_ATOL`` is a defect (six written
  digits round each moment by up to 5e-7 of itself, so smaller breaks are the file's rounding);
- moments below ``INERTIA_ATOL`` (kg m², a nanogram at a third of a millimetre) are zero.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from liescrew.lie import inertia

TRIANGLE_RTOL = 1e-5
PSD_RTOL = 1e-9
INERTIA_ATOL = 1e-16


def principal_moments(J: ArrayLike) -> np.ndarray:
    """``(3, 3) -> (3,)``: the eigenvalues of the symmetric part of ``J``, ascending."""
    J = np.asarray(J, dtype=float)
    return np.linalg.eigvalsh(0.5 * (J + J.T))


def not_psd(e: np.ndarray) -> bool:
    """Whether ascending eigenvalues ``e`` (of a 3x3 or 6x6 inertia) have one negative beyond rounding."""
    return bool(e[0] < -(PSD_RTOL * float(np.abs(e).max(initial=0.0)) + INERTIA_ATOL))


def defects(mass: float, J_c: ArrayLike, first_moment: ArrayLike | None = None) -> list[tuple[str, str]]:
    """What is physically impossible about a body of ``mass`` and rotational inertia ``J_c`` about its centre of
    mass (``first_moment``: ``m c`` about any point, checked against a zero mass): ``[(kind, message)]`` with
    ``kind`` one of ``"mass"``, ``"first moment"``, ``"psd"``, ``"triangle"``, ``"massless inertia"``."""
    out = []
    if not mass >= 0.0:
        out.append(("mass", f"negative mass {mass:.6g}"))
    h = np.zeros(3) if first_moment is None else np.asarray(first_moment, dtype=float)
    if mass <= 0.0 and np.abs(h).max() > INERTIA_ATOL:
        out.append(("first moment", f"a first moment {h.tolist()} without mass"))
    e = principal_moments(J_c)
    scale = float(np.abs(e).max(initial=0.0))
    moments = "principal moments " + ", ".join(f"{x:.6g}" for x in e) + " kg m²"
    if not_psd(e):
        out.append(("psd", f"a rotational inertia that is not positive semidefinite ({moments})"))
    elif e[0] + e[1] < e[2] - (TRIANGLE_RTOL * scale + INERTIA_ATOL):
        out.append(
            (
                "triangle",
                f"principal moments that violate the triangle inequality I₁ + I₂ ≥ I₃ ({moments}: "
                f"{e[0]:.6g} + {e[1]:.6g} < {e[2]:.6g})",
            )
        )
    if mass == 0.0 and scale > INERTIA_ATOL:
        out.append(("massless inertia", f"zero mass but a non-zero rotational inertia ({moments})"))
    return out


def parameter_defects(pi: ArrayLike) -> list[tuple[str, str]]:
    """:func:`defects` of one body's ten inertial parameters ``(m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz,
    I_yz, I_zz)`` (rotational inertia about the body frame's origin: ``J_c = J_o + m c̃ c̃``)."""
    p = np.asarray(pi, dtype=float)
    m, _, J_c = inertia.at_com(inertia.inertia_of(p))
    return defects(float(m), J_c, p[1:4])
