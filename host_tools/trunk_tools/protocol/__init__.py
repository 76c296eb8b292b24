"""Frames on the wire as the DBC defines them: bit counts, worst-case bus load, decoding, candump logs."""
