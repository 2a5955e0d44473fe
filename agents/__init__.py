"""MushroomRL agents of hiqarl: PPO locomotion (and, later, SAC navigation and adversary)."""
