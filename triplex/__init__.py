"""triplex: triplex (three-channel) fault-tolerant redundancy management.

The public API is re-exported here; each name lives in a small module named for what it is, in
one subpackage per part of the architecture: plane 1 (:mod:`triplex.sensors`: Kalman filters,
GLR tests, the three-sensor monitor), plane 2 (:mod:`triplex.processors`: parity equations and
majority voting), plane 3 (:mod:`triplex.actuators`: the triplex servovalve), the loop
(:mod:`triplex.loop`: configuration, plant, control law, identification, robustness), the system
(:mod:`triplex.system`: words, channels, voting node, physics, engines, recorders) and the
applications (:mod:`triplex.apps`: command line, demo, paper figures; the library never imports
matplotlib). Shared primitives: :mod:`~triplex.quantizer` (12-bit converters and words),
:mod:`~triplex.midvalue`, :mod:`~triplex.health` (the count of transient events that
isolates an intermittent unit), :mod:`~triplex.errors`.
"""

from __future__ import annotations

from faults.model import Fault, FaultError

from . import _threading  # noqa: F401  (TBB for numba, before any parallel kernel runs)
from ._version import __version__ as __version__
from .actuators.servovalve import (
    LaneFaults,
    ServoStatus,
    ServovalveConfig,
    ServovalveOutput,
    TriplexServovalve,
    simulate_servovalve,
)
from .errors import (
    ConfigError,
    DimensionError,
    NonFiniteError,
    ScenarioError,
    ThresholdError,
    TriplexError,
)
from .health import EventCounter, HealthConfig
from .loop.closed_loop import (
    Disturbance,
    Harmonic,
    LoopResult,
    Manoeuvre,
    open_loop_response,
    paper_disturbance,
    simulate_loop,
)
from .loop.config import (
    ControllerConfig,
    ConverterConfig,
    LoopConfig,
    PlantConfig,
    SensorConfig,
    load_config,
    reference_config,
)
from .loop.control import DiscreteController, HdcGains, controller_step, solve_hdc_gains
from .loop.identification import IdentificationConfig, IdentificationResult, OnlineIdentifier
from .loop.metrics import fit_harmonic, fit_harmonics, isolation_db
from .loop.plant import TwoMassPlant
from .loop.robustness import (
    additive_bound,
    closed_loop_poles,
    frequency_response,
    harmonic_bounds,
    inverse_sensitivity,
    mu_upper_bound,
    multiplicative_bound,
    principal_gains,
    stability_margins,
)
from .midvalue import mid_value_select
from .processors.parity import isolate, isolate_paper, parity_flags, parity_residuals
from .processors.voting import MajorityVoter, VoteResult, VoterStatus
from .quantizer import Quantizer
from .sensors.glrt import (
    GLRDetector,
    GLRResult,
    ThresholdCalibration,
    VarianceGLRDetector,
    bias_jump_signature,
    calibrate_threshold,
    glr_threshold,
    harmonic_signature,
    variance_glr_threshold,
)
from .sensors.kalman import KalmanFilter, steady_state_filter
from .sensors.monitor import SensorMonitor, SensorMonitorConfig, SensorMonitorResult, SensorStatus
from .system import (
    ChannelProcess,
    GainCodec,
    Simulation,
    SimulationError,
    SimulationResult,
    SystemConfig,
    reference_system,
    simulate,
)

__all__ = [
    "ChannelProcess",
    "ConfigError",
    "ControllerConfig",
    "ConverterConfig",
    "DimensionError",
    "DiscreteController",
    "Disturbance",
    "EventCounter",
    "Fault",
    "FaultError",
    "GLRDetector",
    "GLRResult",
    "GainCodec",
    "Harmonic",
    "HdcGains",
    "HealthConfig",
    "IdentificationConfig",
    "IdentificationResult",
    "KalmanFilter",
    "LaneFaults",
    "LoopConfig",
    "LoopResult",
    "MajorityVoter",
    "Manoeuvre",
    "NonFiniteError",
    "OnlineIdentifier",
    "PlantConfig",
    "Quantizer",
    "ScenarioError",
    "SensorConfig",
    "SensorMonitor",
    "SensorMonitorConfig",
    "SensorMonitorResult",
    "SensorStatus",
    "ServoStatus",
    "ServovalveConfig",
    "ServovalveOutput",
    "Simulation",
    "SimulationError",
    "SimulationResult",
    "SystemConfig",
    "ThresholdCalibration",
    "ThresholdError",
    "TriplexError",
    "TriplexServovalve",
    "TwoMassPlant",
    "VarianceGLRDetector",
    "VoteResult",
    "VoterStatus",
    "additive_bound",
    "bias_jump_signature",
    "calibrate_threshold",
    "closed_loop_poles",
    "controller_step",
    "fit_harmonic",
    "fit_harmonics",
    "frequency_response",
    "glr_threshold",
    "harmonic_bounds",
    "harmonic_signature",
    "inverse_sensitivity",
    "isolate",
    "isolate_paper",
    "isolation_db",
    "load_config",
    "mid_value_select",
    "mu_upper_bound",
    "multiplicative_bound",
    "open_loop_response",
    "paper_disturbance",
    "parity_flags",
    "parity_residuals",
    "principal_gains",
    "reference_config",
    "reference_system",
    "simulate",
    "simulate_loop",
    "simulate_servovalve",
    "solve_hdc_gains",
    "stability_margins",
    "steady_state_filter",
    "variance_glr_threshold",
]
