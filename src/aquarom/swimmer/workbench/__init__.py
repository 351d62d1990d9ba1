"""Gait design workbench for the Trident swimmer: sweeps, optimisation, pool trials, mocap comparison.

The generic machinery lives in :mod:`aquarom.sweeps` and :mod:`aquarom.optimize`;
this subpackage is the swimmer's glue, the layer above both:

* :mod:`.model` -- ``--vary``/``--param`` names resolved against the gait's fields,
  then the robot parameters (``_deg`` names in degrees), bounds, base gaits.
* :mod:`.evaluators` -- :class:`SwimEvaluator`, the picklable batch evaluator over the
  swimmer's ``simulate_batch`` (returns the core :class:`~aquarom.results.BatchResult`,
  model ids ``swimmer.sc``/``swimmer.pf``, solver options objects).
* :mod:`.pool` -- :class:`SimulatedPool`: a model plus measurement noise to
  rehearse the hardware-in-the-loop procedure.
* :mod:`.mocap` -- middle-link pose recordings (CSV/Parquet schema, Vicon-style
  exports), cleaning of gaps and dropouts, gait-clock strokes.
* :mod:`.compare` -- recordings against the models, stroke by stroke.
* :mod:`.models_compare` -- every swimmer model side by side: :func:`compare_models` (the table
  over the gait presets), :func:`disagreement_map` (each model pair over Fig. 5's timing grid);
  the registry :data:`COMPARED_MODELS`; its report section in :mod:`.models_reproduce`.
* :mod:`.polish` -- :func:`optimize_from_sweep`: an optimisation that also starts from a
  sweep's best grid point, so it never ends worse than the sweep.
* :mod:`.cli` -- ``aquarom swimmer trial|sweep|optimize|compare`` (see :func:`.cli.mount`; the
  CLI layer: nothing here imports it).
* :mod:`.reproduce` -- the claims of section IV-B (Fig. 5, the optimum), a
  :class:`~aquarom.claims.ClaimRegistry`.

Importing this package compiles nothing and imports neither matplotlib nor xarray.
"""

from __future__ import annotations

from .evaluators import SwimEvaluator, model_id
from .mocap import (
    RECORDING_SCHEMA,
    Recording,
    RecordingReport,
    StrokeComparison,
    StrokeSet,
    compare_strokes,
    load_recording,
    plot_comparison,
    segment_strokes,
    synthesize_recording,
)
from .model import PAPER_SPACE, Target, paper_space, resolve, valid_names
from .models_compare import (
    COMPARED_MODELS,
    ComparedModel,
    ModelComparison,
    compare_models,
    disagreement_map,
    plot_disagreement,
)
from .polish import optimize_from_sweep, sweep_start
from .pool import SimulatedPool

__all__ = [
    "RECORDING_SCHEMA",
    "Recording",
    "RecordingReport",
    "StrokeSet",
    "StrokeComparison",
    "load_recording",
    "segment_strokes",
    "compare_strokes",
    "plot_comparison",
    "synthesize_recording",
    "SwimEvaluator",
    "model_id",
    "Target",
    "resolve",
    "valid_names",
    "PAPER_SPACE",
    "paper_space",
    "SimulatedPool",
    "optimize_from_sweep",
    "sweep_start",
    "COMPARED_MODELS",
    "ComparedModel",
    "ModelComparison",
    "compare_models",
    "disagreement_map",
    "plot_disagreement",
]
