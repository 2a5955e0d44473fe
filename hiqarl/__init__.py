"""The experiment layer of hiqarl: the cores that move data between agents and environments,
the trainers (locomotion PPO, adversarial navigation), the SPDL curriculum, the benchmark, sweeps
and the readers and pictures of stored results. It builds on ``foundation``, ``environments`` and
``agents``."""
__version__ = "0.1.0"
