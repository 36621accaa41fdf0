"""The MuJoCo robot that behaves like Pepper's hardware: model from the URDF, actuation, touches, truth.

``SimRobot`` runs in lockstep (one ``step`` per control cycle); the Zenoh process around it lives
elsewhere. ``taskqp.sim.video.Recorder`` needs the optional ``video`` extra.
"""

from taskqp.sim.config import SimConfig
from taskqp.sim.model import SimModel, build_model
from taskqp.sim.robot import SimRobot, Truth
from taskqp.sim.scenario import Scenario, Touch

__all__ = ["Scenario", "SimConfig", "SimModel", "SimRobot", "Touch", "Truth", "build_model"]
