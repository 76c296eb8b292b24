"""The twin as a program: trunk-sim (one wrapper for every caller), its CSV trace, `./trunk sim`."""
