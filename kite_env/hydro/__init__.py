"""Hydrodynamics: coefficient tables, the response surface fitted to them and its compiled
evaluation, and (with the ``[hydro]`` extra) the AeroSandbox analysis that makes the tables."""

from kite_env.hydro.surface import CoefficientTable, ResponseSurface, fit_response_surface

__all__ = ["CoefficientTable", "ResponseSurface", "fit_response_surface"]
