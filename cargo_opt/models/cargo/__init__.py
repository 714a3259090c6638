"""The Cargo one-legged parallel-elastic hopper (seed paper; the model is described in docs/model.md)."""

from cargo_opt.models.cargo.actuation import FourierTorque, SineTorque
from cargo_opt.models.cargo.model import DESIGN_PARAMETERS, MODES, STANCE_MODES, CargoModel
from cargo_opt.models.cargo.parameters import CargoParameters, ParameterError

__all__ = ["CargoModel", "CargoParameters", "DESIGN_PARAMETERS", "FourierTorque", "MODES", "ParameterError",
           "STANCE_MODES", "SineTorque"]
