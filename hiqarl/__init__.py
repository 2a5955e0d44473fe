"""The experiment layer of hiqarl: the cores that move data between agents and environments,
the trainers (locomotion PPO, adversarial navigation), the SPDL curriculum, the benchmark, sweeps
and the readers and pictures of stored results. It builds on ``foundation``, ``environments`` and
``agents``.

Importing it registers the Gymnasium environments ``hiqarl/Go1Navigation-v0``
(:class:`hiqarl.navigation_gymnasium.Go1NavigationEnv`) and, through ``environments``,
``hiqarl/Go1Locomotion-v0``: ``import hiqarl; gymnasium.make("hiqarl/Go1Navigation-v0")``.
"""
import gymnasium

import environments  # noqa: F401  (registers hiqarl/Go1Locomotion-v0)

__version__ = "0.1.0"

if "hiqarl/Go1Navigation-v0" not in gymnasium.registry:
    gymnasium.register(id="hiqarl/Go1Navigation-v0",
                       entry_point="hiqarl.navigation_gymnasium:Go1NavigationEnv")
