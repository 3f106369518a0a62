"""Physics shared by the 3D and the 1D thermal models: convection correlations and friction heat.

It sits below both ``fem3d`` and ``beam`` (which hold the two thermal models) so that each
formula is written once and imported by both.
"""
