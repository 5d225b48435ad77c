"""Steel reinforcement: bars of elastic-plastic steel trusses, embedded in the FE elements and bonded to the DE
spheres (`femdem.reinforcement.model` explains how; docs/reinforcement.md)."""

from femdem.reinforcement.bars import Bar, divide, layer_bars, spheres_in_bars
from femdem.reinforcement.bond import BondParams
from femdem.reinforcement.model import Reinforcement, SphereHost
from femdem.reinforcement.steel import SteelParams

__all__ = ["Bar", "BondParams", "Reinforcement", "SphereHost", "SteelParams", "divide", "layer_bars",
           "spheres_in_bars"]
