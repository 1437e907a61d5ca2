"""The MuJoCo plant: MJCF models, the velocity-servoed robot and platform execution models."""

from mm_phri_env.sim.base_models import BaseModel, IdealBase, LaggedBase, make_base_model
from mm_phri_env.sim.plant import ASSETS_DIR, PlanarPlant

__all__ = ["ASSETS_DIR", "BaseModel", "IdealBase", "LaggedBase", "PlanarPlant", "make_base_model"]
