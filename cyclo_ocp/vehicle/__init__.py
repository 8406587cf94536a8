"""The vehicle: configuration files, the 6-DOF CasADi model, trim and the depth autopilot."""

from .config import VehicleConfig, VehicleConfigError, load_vehicle_config
from .model import ControlChannel, VehicleModel, build_model, get_model, model_for

__all__ = ["VehicleConfig", "VehicleConfigError", "load_vehicle_config", "ControlChannel", "VehicleModel",
           "build_model", "get_model", "model_for"]
