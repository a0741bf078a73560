"""The water: tide, shear, frozen turbulence and measured site records."""

from kite_env.flow.site import SiteTable, load_site, read_site_table, resolve_site
from kite_env.flow.tidal_flow import TidalFlow

__all__ = ["TidalFlow", "SiteTable", "load_site", "read_site_table", "resolve_site"]
