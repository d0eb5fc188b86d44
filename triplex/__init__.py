"""triplex: triplex (three-channel) fault-tolerant redundancy management.

The public API is re-exported here; each name lives in a small module named for what it is:
plane 1 (:mod:`~triplex.kalman`, :mod:`~triplex.glrt`, :mod:`~triplex.sensor_monitor`), plane 2
(:mod:`~triplex.quantizer`, :mod:`~triplex.parity`, :mod:`~triplex.voting`), plane 3
(:mod:`~triplex.midvalue`, :mod:`~triplex.servovalve`), the loop (:mod:`~triplex.config`,
:mod:`~triplex.plant`, :mod:`~triplex.control`, :mod:`~triplex.identification`,
:mod:`~triplex.robustness`, :mod:`~triplex.loop`, :mod:`~triplex.metrics`).
"""

from __future__ import annotations

from faults.model import Fault, FaultError

from .config import (
    ControllerConfig,
    ConverterConfig,
    LoopConfig,
    PlantConfig,
    SensorConfig,
    load_config,
    reference_config,
)
from .control import DiscreteController, HdcGains, controller_step, solve_hdc_gains
from .errors import (
    ConfigError,
    DimensionError,
    NonFiniteError,
    ScenarioError,
    ThresholdError,
    TriplexError,
)
from .glrt import (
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
from .identification import IdentificationConfig, IdentificationResult, OnlineIdentifier
from .kalman import KalmanFilter, steady_state_filter
from .loop import (
    Disturbance,
    Harmonic,
    LoopResult,
    Manoeuvre,
    open_loop_response,
    paper_disturbance,
    simulate_loop,
)
from .metrics import fit_harmonic, fit_harmonics, isolation_db
from .midvalue import mid_value_select
from .parity import isolate, isolate_paper, parity_flags, parity_residuals
from .plant import TwoMassPlant
from .quantizer import Quantizer
from .robustness import (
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
from .sensor_monitor import SensorMonitor, SensorMonitorConfig, SensorMonitorResult, SensorStatus
from .servovalve import (
    LaneFaults,
    ServoStatus,
    ServovalveConfig,
    ServovalveOutput,
    TriplexServovalve,
    simulate_servovalve,
)
from .system import GainCodec, SimulationResult, SystemConfig, reference_system, simulate
from .voting import MajorityVoter, VoteResult, VoterStatus

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "ControllerConfig",
    "ConverterConfig",
    "DimensionError",
    "DiscreteController",
    "Disturbance",
    "Fault",
    "FaultError",
    "GLRDetector",
    "GLRResult",
    "GainCodec",
    "Harmonic",
    "HdcGains",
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
