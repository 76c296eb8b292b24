"""`./trunk tune`: settings for the robot you have, chosen under its uncertainty (an Optuna search over a Monte
Carlo of SIL runs) with a measured margin. uncertainty (spreads, the fit document), montecarlo (runs over
robots, Wilson intervals), search (the study), report (maps), cli."""
