"""The MuJoCo robot that behaves like Pepper's hardware: model from the URDF, actuation, touches, truth.

``SimRobot`` advances one control cycle per ``step`` (or ``command`` then ``advance``, which lets
the robot process overlap physics with the controller); the Zenoh process around it is
``taskqp.sim.process``. ``taskqp.sim.video.Recorder`` needs the optional ``video`` extra.
"""

from taskqp.sim.config import SimConfig
from taskqp.sim.model import SimModel, build_model
from taskqp.sim.robot import SimRobot, Truth
from taskqp.sim.scenario import Scenario, Touch

__all__ = ["Scenario", "SimConfig", "SimModel", "SimRobot", "Touch", "Truth", "build_model"]
