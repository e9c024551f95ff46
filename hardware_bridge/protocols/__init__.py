"""Pure CAN protocols of the hardware bridge: no I/O, no python-can.

* :mod:`.base` -- :class:`Frame`, :class:`Setpoint`, :class:`Feedback`, the :class:`Driver` interface and
  :class:`FrameError`.
* :mod:`.mit` -- MIT mini-cheetah / CubeMars AK MIT mode (:class:`MitDriver`).
* :mod:`.odrive` -- ODrive CANSimple 0.6 / 0.5 (:class:`OdriveDriver`; frames in ``odrive_cansimple.dbc``).
* :mod:`.sensors` -- our boom / spring sensor board (:class:`SensorBoard`; ``walker_sensors.dbc``).
* :mod:`.emulated` -- pure device models of all of these for the bus emulator.

Example::

    from hardware_bridge.protocols import MitDriver, Setpoint
    drv = MitDriver("AK80-9")
    sp = Setpoint(position_rad=0.3, kp=20.0, kd=0.5)
    frames = drv.enable(1, "position") + drv.command(1, sp, "position")
"""

from .base import Driver, Feedback, Frame, FrameError, Setpoint, UnreadableValue
from .mit import MIT_MODELS, MitDriver, MitLimits
from .odrive import OdriveDriver, OdriveLimits
from .sensors import SensorBoard, SensorReading

__all__ = [
    "MIT_MODELS",
    "Driver",
    "Feedback",
    "Frame",
    "FrameError",
    "MitDriver",
    "MitLimits",
    "OdriveDriver",
    "OdriveLimits",
    "SensorBoard",
    "SensorReading",
    "Setpoint",
    "UnreadableValue",
]
