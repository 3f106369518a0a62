"""The sim-to-real gap diagnosis (docs/diagnosis.md): where the gap lies, which unmodelled effect
causes it, how far it shrinks.

Public API
----------
- :func:`.measurements.load_campaign` (folder, spec) -> :class:`~.measurements.Campaign`;
  defects raise :class:`.errors.MeasurementError` (file, line, column).
- :data:`.effects.CATALOGUE`: the effects (id, stage, parameters with bounds and off value, one
  line of physics).
- :class:`.forward.ForwardModel`: the project's own stages per test, the 1D or 3D thermal model
  (:mod:`.thermal`) and :func:`beam.solve`, with the sensors as the campaign's layout places them
  (:mod:`.layout`).
- :func:`.diagnose.diagnose` (spec, campaign) -> :class:`~.diagnose.Diagnosis`;
  :func:`.report.write_report` writes report.md, report.json and the plots.
- :func:`.synth.synthesize` (truths by effects or, :mod:`.truth`, by physical spec changes through
  the public pipeline) and :func:`.blindtest.run_blindtest` for the blind check.
- :func:`.cli.add_subcommands` registers ``diagnose``, ``synth`` and ``blindtest``.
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
