"""The twin as a program: trunk-sim (one wrapper for every caller), its CSV trace, a run's plots and
animation, `./trunk sim`."""
