"""Physics shared by the 3D and the 1D thermal models: convection correlations, friction heat and
the implicit time integration of the transient (:mod:`ballscrew.physics.timestep`).

It sits below both ``fem3d`` and ``beam`` (which hold the two thermal models) so that each
formula is written once and imported by both.
"""
