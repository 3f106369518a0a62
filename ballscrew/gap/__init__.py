"""The sim-to-real gap diagnosis (DESIGN 5): where the gap lies, which effect causes it, how far
it shrinks.

Public API
----------
- :func:`gap.measurements.load_campaign` (folder, spec) -> :class:`~gap.measurements.Campaign`;
  defects raise :class:`gap.errors.MeasurementError` (file, line, column).
- :data:`gap.effects.CATALOGUE`: the ten effects (id, stage, parameters with bounds and off
  value, description).
- :class:`gap.forward.ForwardModel` (the reduced model, default of the Python API and of
  ``ballscrew blindtest``: the 1D bar network of
  :func:`beam.thermal1d.part_network` with h frozen, as unit responses of
  :func:`beam.network1d.unit_responses`, and the rigid-body double nut of :mod:`gap.double_nut`
  with the Hertz constants of :mod:`beam.hertz`) and
  :class:`gap.pipeline_backend.PipelineForwardModel` (beam.thermal1d or fem3d + reduce, then
  beam.solve; ``"3d"`` is the default of ``ballscrew diagnose`` and ``synth``).
- :func:`gap.diagnose.diagnose` (spec, campaign) -> :class:`~gap.diagnose.Diagnosis`;
  :func:`gap.report.write_report` writes report.md, report.json and the plots.
- :func:`gap.synth.synthesize` and :func:`gap.blindtest.run_blindtest` for the blind check.
- :func:`gap.cli.add_subcommands` registers ``diagnose``, ``synth`` and ``blindtest``.
"""

from .diagnose import Diagnosis, diagnose
from .effects import CATALOGUE, EFFECT_IDS, EffectError
from .errors import MeasurementError
from .measurements import Campaign, load_campaign, write_campaign

__all__ = [
    "diagnose",
    "Diagnosis",
    "CATALOGUE",
    "EFFECT_IDS",
    "EffectError",
    "MeasurementError",
    "Campaign",
    "load_campaign",
    "write_campaign",
]
