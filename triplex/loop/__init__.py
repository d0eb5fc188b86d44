"""The closed loop: plant (eq. 1-2), control law, on-line identification, robustness bounds.

:mod:`~triplex.loop.config` (the frozen configuration), :mod:`~triplex.loop.plant` (eq. 1-2),
:mod:`~triplex.loop.control` (the sampled-data control law and the HDC design),
:mod:`~triplex.loop.identification` (on-line identification of ``K_op``, ``C_op``),
:mod:`~triplex.loop.robustness` (small-gain bounds, eq. 5-6), :mod:`~triplex.loop.closed_loop`
(disturbances and the single-channel loop simulation), :mod:`~triplex.loop.metrics`.
"""

from triplex.loop.closed_loop import (
    Disturbance,
    Harmonic,
    LoopResult,
    Manoeuvre,
    identification_config,
    measurement_filter_response,
    paper_disturbance,
    simulate_loop,
)

__all__ = [
    "Disturbance",
    "Harmonic",
    "LoopResult",
    "Manoeuvre",
    "identification_config",
    "measurement_filter_response",
    "paper_disturbance",
    "simulate_loop",
]
