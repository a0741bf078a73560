"""Hydrodynamics: coefficient tables (:mod:`~kite_env.hydro.table`), the basis
(:mod:`~kite_env.hydro.basis`) and fit (:mod:`~kite_env.hydro.fit`) of the response surface and the
surface with its compiled evaluation (:mod:`~kite_env.hydro.surface`), and (with the ``[hydro]``
extra) the AeroSandbox analysis that makes the tables (:mod:`~kite_env.hydro.analysis`)."""

from kite_env.hydro.fit import fit_response_surface
from kite_env.hydro.surface import ResponseSurface
from kite_env.hydro.table import CoefficientTable

__all__ = ["CoefficientTable", "ResponseSurface", "fit_response_surface"]
