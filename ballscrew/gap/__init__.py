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

import importlib

#: public name -> submodule; imported on first use (PEP 562), so that registering the CLI's
#: subcommands does not import the diagnosis and its solvers into every other command
_API = {
    "diagnose": "diagnose",
    "Diagnosis": "diagnose",
    "CATALOGUE": "effects",
    "EFFECT_IDS": "effects",
    "EffectError": "effects",
    "MeasurementError": "errors",
    "Campaign": "measurements",
    "load_campaign": "measurements",
    "write_campaign": "measurements",
}

__all__ = list(_API)


def __getattr__(name: str):
    if name in _API:
        return getattr(importlib.import_module(f".{_API[name]}", __name__), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
