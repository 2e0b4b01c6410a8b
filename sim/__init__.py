"""Soft-disk molecular dynamics of the paper's tapped bed (Sec. II and IV).

Public API: Scene, load_scene, Simulation, SineTap, ConfigError, SimulationError.
"""
from sim.box import SineTap
from sim.errors import ConfigError, SimulationError
from sim.scene import REFERENCE, Scene, contact_duration, load_scene, max_stable_dt, restitution
from sim.simulation import CONTACT, Simulation

__all__ = ["CONTACT", "REFERENCE", "ConfigError", "Scene", "SimulationError", "SineTap", "Simulation",
           "contact_duration", "load_scene", "max_stable_dt", "restitution"]
