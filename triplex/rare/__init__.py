"""Rare events: importance sampling of the detectors' false alarms and missed detections.

:mod:`~triplex.rare.tilt` (tilted Gaussian noise streams and each run's exact likelihood ratio),
:mod:`~triplex.rare.estimate` (the weighted estimate, its interval, effective sample size and rate
per flight hour), :mod:`~triplex.rare.sampling` (runs under a tilt, scored), and
:mod:`~triplex.rare.cross_entropy` (choosing a tilt by multilevel cross-entropy),
:mod:`~triplex.rare.signature` (the whole system's plane-1 false alarms: a mixture over every
GLR candidate's sphere of dominating points), :mod:`~triplex.rare.missed` (a sensor fault's
missed detection: the cross-entropy tilt fitted on the system's sensor monitor);
:mod:`~triplex.rare.glr` drives plane 1's GLR tests and sensor monitor with such draws and gives
their closed-form tilts. The method and its validation: ``docs/explanation/rare-events.md``.
"""

from __future__ import annotations

from triplex.rare.cross_entropy import CrossEntropy, CrossEntropyResult, cross_entropy
from triplex.rare.estimate import (
    Estimate,
    binomial_estimate,
    per_step_estimate,
    weighted_estimate,
)
from triplex.rare.glr import (
    MonitorTrace,
    fault_score,
    glr_statistics,
    jump_tilt,
    monitor_trace,
    pair_functionals,
)
from triplex.rare.missed import MISSED_LEVEL, SensorMiss, miss_score, missed_detection_tilt
from triplex.rare.sampling import Score, ScoredRuns, estimate_event, sample_scores
from triplex.rare.signature import SignatureDraws, SignatureTilt, sensor_patterns
from triplex.rare.tilt import (
    Seed,
    Tilt,
    TiltedDraws,
    apply_tilt,
    choose_components,
    log_weights,
    run_children,
    run_log_weights,
    run_seeds,
    standard_normals,
    tilted_normals,
)

__all__ = [
    "MISSED_LEVEL",
    "CrossEntropy",
    "CrossEntropyResult",
    "Estimate",
    "MonitorTrace",
    "Score",
    "ScoredRuns",
    "Seed",
    "SensorMiss",
    "SignatureDraws",
    "SignatureTilt",
    "Tilt",
    "TiltedDraws",
    "apply_tilt",
    "binomial_estimate",
    "choose_components",
    "cross_entropy",
    "estimate_event",
    "fault_score",
    "glr_statistics",
    "jump_tilt",
    "log_weights",
    "miss_score",
    "missed_detection_tilt",
    "monitor_trace",
    "pair_functionals",
    "per_step_estimate",
    "run_children",
    "run_log_weights",
    "run_seeds",
    "sample_scores",
    "sensor_patterns",
    "standard_normals",
    "tilted_normals",
    "weighted_estimate",
]
