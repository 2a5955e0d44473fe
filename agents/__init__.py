"""MushroomRL agents of hiqarl: PPO locomotion, SAC navigation and adversary, the hierarchical agent."""
