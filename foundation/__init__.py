"""The foundation layer of hiqarl: configs, errors, atomic I/O, checkpoints, run folders, paths.

It imports nothing of the project; ``environments``, ``agents``, the experiment layer
(``hiqarl``), the launchers and the result scripts build on it.
"""
