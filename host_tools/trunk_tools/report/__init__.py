"""A sweep database as maps, their figures and HTML page, and the figures of one run."""
