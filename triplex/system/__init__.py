"""The triplex system: three segregated channels, the voting node and the physics, run by an engine.

The paper's figure 14 as parts that exchange only 12-bit words:

- :mod:`~triplex.system.words`: what crosses a channel boundary and how it is framed;
- :mod:`~triplex.system.channel`: one channel (sensor lane and ADC, its own sensor monitor, its
  processor, its controller and DAC), alone or stacked;
- :mod:`~triplex.system.node`: the majority-voting node of plane 2;
- :mod:`~triplex.system.physics`: the servovalve, the plant and the noise streams;
- :mod:`~triplex.system.engines`: the frame loop and the batched engine;
  :mod:`~triplex.system.processes`: the process engine (three OS processes);
- :mod:`~triplex.system.recorders`: metrics and traces from each frame's reports;
- :mod:`~triplex.system.config`, :mod:`~triplex.system.simulation`: the configuration and
  :func:`simulate`.
"""

from triplex.system.config import SystemConfig, reference_system, servo_response
from triplex.system.engines import ENGINES
from triplex.system.processes import ChannelProcess, EngineError, EngineWarning
from triplex.system.recorders import fault_labels
from triplex.system.simulation import Simulation, SimulationError, SimulationResult, simulate
from triplex.system.words import GainCodec

__all__ = [
    "ENGINES",
    "ChannelProcess",
    "EngineError",
    "EngineWarning",
    "GainCodec",
    "Simulation",
    "SimulationError",
    "SimulationResult",
    "SystemConfig",
    "fault_labels",
    "reference_system",
    "servo_response",
    "simulate",
]
