"""The Gymnasium environments: :class:`TidalKiteEnv` and the native vector env
:class:`TidalKiteVectorEnv`, both thin over one batch of kites (:class:`~kite_env.envs.batch.KiteBatch`)
and its compiled step."""

from kite_env.envs.tidal_kite_env import TidalKiteEnv
from kite_env.envs.vector_env import TidalKiteVectorEnv

__all__ = ["TidalKiteEnv", "TidalKiteVectorEnv"]
