"""Faults: the fault vocabulary (spec), the specified reactions (reactions.json, shared with the
README's "Faults and safety" table) and the fault matrix behind `./trunk faults`."""
