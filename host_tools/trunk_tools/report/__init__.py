"""A sweep database as maps, their figures and HTML page, and how adaptive maps agree with full ones."""
