"""Energy laws; pressure and sound speed are derived from them in ``thermo``."""
from .base import MATERIALS, Material, register_material
from .hertz import HertzMaterial
from .granular import GranularMaterial
from .ideal_gas import IdealGas

__all__ = ["MATERIALS", "Material", "register_material", "HertzMaterial", "GranularMaterial", "IdealGas"]
