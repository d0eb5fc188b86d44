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
- :mod:`~triplex.system.config`, :mod:`~triplex.system.simulation`: the configuration,
  :class:`Simulation` (frame by frame, with your own recorders) and :func:`simulate`.

Every streaming part has the same shape: built from a configuration for a batch of ``B`` runs,
one step per frame that takes the frame's inputs and returns its outputs, all state in plain
arrays, and ``reset(mask)`` to restart some runs while the others go on. The functional parts
(:class:`~triplex.actuators.servovalve.TriplexServovalve`,
:class:`~triplex.loop.control.DiscreteController`) take and return their state
(``initial_state(batch)``, ``step(state, ...)``, ``reset(state, mask)``); the detectors and
filters keep theirs, as STYLE.md asks (river's ``update(x)`` then read, filterpy's
``predict``/``update``): :class:`~triplex.sensors.monitor.SensorMonitor`, the GLR detectors,
:class:`~triplex.sensors.kalman.KalmanFilter`, :class:`~triplex.processors.voting.MajorityVoter`,
the demodulator and identifier of :mod:`triplex.loop.identification`, and the system's
:class:`~triplex.system.channel.Channel`, :class:`~triplex.system.node.VotingNode` and
:class:`~triplex.system.physics.Physics`.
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
