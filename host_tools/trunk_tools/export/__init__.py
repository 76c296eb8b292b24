"""Runs as files for the ecosystem's viewers: `mcap_export` writes a SIL trace and/or a HIL recording as MCAP
(JSON messages with JSON schemas) for Foxglove and PlotJuggler."""
