"""The ceiling: the optimal periodic orbit of the plant at a steady flow (:doc:`/ceiling`).

:mod:`~kite_env.ceiling.casadi_model` writes the compiled right-hand side
(:func:`kite_env.plant.kernel.rhs`) in CasADi, :mod:`~kite_env.ceiling.baseline_orbit` cuts the
baseline's periodic figure eight as the starting point, :mod:`~kite_env.ceiling.collocation`
solves the periodic optimal-control problem and :mod:`~kite_env.ceiling.replay` flies its rudder
history on the compiled plant. CasADi is imported lazily (the ``[hydro]`` extra): the core
``kite_env`` never needs it.
"""

from __future__ import annotations


def require_casadi():
    """The ``casadi`` module, or an ImportError naming the extra that brings it."""
    try:
        import casadi
    except ImportError:
        raise ImportError("kite_env.ceiling needs casadi: pip install 'kite-env[hydro]'") from None
    return casadi
