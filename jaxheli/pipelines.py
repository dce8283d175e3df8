"""Ready-made functions of ``(heli, flight)`` for :func:`jaxheli.sweep` and for ``jit(vmap)``:
the roots of the longitudinal and lateral models with what a locus or a map needs."""

from __future__ import annotations

import jax

from jaxheli.model._flight import Flight
from jaxheli.model._helicopter import Helicopter
from jaxheli.validity import trim_converged

__all__ = [
    "READY_MADE_ROOTS_METHOD",
    "lateral_roots",
    "longitudinal_roots",
]


# ------------------------------------------------------------------------------- ready-made fns
#: Eigenvalue backend of the ready-made functions below: their matrices are 4x4, where the
#: closed form is about 10x faster than LAPACK (``benchmarks/roots.py`` measures both) at about
#: 1e-12 ||A||_F (module :mod:`jaxheli.eig`), far inside the model's own accuracy.
READY_MADE_ROOTS_METHOD = "closed"


def _roots_and_nondimensional(m) -> dict:
    from jaxheli.eig import roots

    lam = roots(m.A, method=READY_MADE_ROOTS_METHOD)
    # Bramwell's A_hat is t_hat D A D^-1 (D scales the states), so its roots are t_hat times
    # those of A, in the same order: no second eigenvalue solve.
    return {"roots": lam, "roots_hat": lam * m.t_hat}


def longitudinal_roots(heli: Helicopter, flight: Flight) -> dict[str, jax.Array]:
    """Roots of the longitudinal model, with what a locus or a map needs.

    Traceable: a ready-made function for :func:`jaxheli.sweep` and ``jit(vmap(...))``.

    Args:
        heli: the helicopter.
        flight: the flight condition.

    Returns:
        A dict: ``roots`` (of ``A``, complex, 1/s, in the order of :func:`jaxheli.roots`),
        ``roots_hat`` (of Bramwell's ``A_hat``, per unit of ``tau = t/t_hat``, same order),
        ``t_hat`` (s), ``A`` (4x4, states u, w, q, theta), ``B`` (4x2, inputs B1, theta0, per
        rad) and ``converged`` (whether the trim converged, boolean).
    """
    from jaxheli.linear._statespace import longitudinal

    m = longitudinal(heli, flight)
    return {
        **_roots_and_nondimensional(m),
        "t_hat": m.t_hat,
        "A": m.A,
        "B": m.B,
        "converged": trim_converged(m.trim),
    }


def lateral_roots(heli: Helicopter, flight: Flight) -> dict[str, jax.Array]:
    """Roots of the lateral model without heading, as :func:`longitudinal_roots`.

    Args:
        heli: the helicopter.
        flight: the flight condition.

    Returns:
        A dict with the keys of :func:`longitudinal_roots`; ``A`` 4x4, states v, p, r, phi;
        ``B`` 4x2, inputs A1, theta_t (per rad).
    """
    from jaxheli.linear._statespace import lateral

    m = lateral(heli, flight, heading=False)
    return {
        **_roots_and_nondimensional(m),
        "t_hat": m.t_hat,
        "A": m.A,
        "B": m.B,
        "converged": trim_converged(m.trim),
    }
