"""Running work: the comparison matrix and its output folder, its executors and workers, run
records, sweeps and their designs, the speed-accuracy study, ``bench``, the output-folder lock
and the paths under ``--out``.  Never imports :mod:`reports.pages` or :mod:`reports.cli`."""
