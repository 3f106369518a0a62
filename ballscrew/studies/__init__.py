"""Parameter studies on a Dask engine: ``ballscrew sweep`` (:mod:`.sweep`), the engine
(:mod:`.engine`) the blind check and the diagnosis's operator solves also run on."""
