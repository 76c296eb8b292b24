"""Identification: the twin's physical parameters fitted to recorded runs (`./trunk identify`).

    series   a CAN log (or a replay's frames) decoded into the run's signals cycle by cycle
    replay   the twin and firmware in SIL for a candidate robot, batched on the sweep's executors
    fit      bounded least squares, covariance, identifiability
    core     identify(): the document `--json` prints (issue 23 reads it as --uncertainty)
    report   index.html and its figures
"""
