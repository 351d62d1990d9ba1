"""The metrics of a swimmer run: names, units and meanings, declared once.

The order of :data:`METRICS` is the column order of the compiled kernels' metric
array (:data:`aquarom.swimmer.kernels.layout.METRIC`, built from it) and of every
table of metrics.
"""

from __future__ import annotations

__all__ = ["METRIC_UNITS", "METRIC_DOCS", "METRICS", "BATCH_EXTRA_UNITS"]

_TABLE: tuple[tuple[str, str, str], ...] = (
    (
        "forward_displacement_m",
        "m",
        "net displacement of the central link's centroid along the initial body axis (+ towards the head)",
    ),
    ("lateral_displacement_m", "m", "net displacement across the initial body axis (+ to the left)"),
    ("displacement_m", "m", "length of the net displacement"),
    ("direction_rad", "rad", "direction of the net displacement from the initial body axis, atan2(lateral, forward)"),
    ("mean_speed_m_s", "m/s", "displacement / duration (from rest)"),
    ("last_stroke_speed_m_s", "m/s", "displacement during the last stroke / period"),
    ("heading_change_rad", "rad", "change of the central link's heading (+ counter-clockwise)"),
    ("heading_change_per_stroke_rad", "rad", "heading change / strokes"),
    ("peak_torque_n_m", "N m", "largest |joint torque| over the output samples (SC)"),
    ("peak_power_w", "W", "largest total positive joint power over the output samples (SC)"),
    ("positive_work_j", "J", "integral of the positive joint power (SC)"),
    ("net_work_j", "J", "integral of the joint power (SC)"),
    ("drag_dissipation_j", "J", "energy dissipated by drag (SC)"),
    ("cost_of_transport", "-", "positive work / (robot weight * displacement) (SC)"),
    ("reynolds", "-", "mean speed * robot length / kinematic viscosity"),
    ("max_joint_angle_rad", "rad", "largest |joint angle| reached (SC) or commanded (PF)"),
    ("duration_s", "s", "simulated time"),
)

#: metric name -> unit, in the order of the kernels' metric columns
METRIC_UNITS: dict[str, str] = {name: unit for name, unit, _ in _TABLE}
#: metric name -> what it means (the docs' metrics table, CLI help)
METRIC_DOCS: dict[str, str] = {name: doc for name, _, doc in _TABLE}
#: the metric names, in column order
METRICS: tuple[str, ...] = tuple(METRIC_UNITS)

#: the per-run solver figures a batch adds to the metrics (``BatchResult.metrics``), with their units
BATCH_EXTRA_UNITS: dict[str, str] = {"t_reached_s": "s", "nfev": "-"}
