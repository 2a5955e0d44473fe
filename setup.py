"""hiqarl: reproduction package of Hi-QARL (Holgado-Alvarez, Reddi, D'Eramo)."""
from setuptools import find_packages, setup

setup(
    name="hiqarl",
    version="0.1.0",
    description=(
        "Dynamic obstacle avoidance with bounded-rationality adversarial RL (Hi-QARL): "
        "Unitree Go1 in MuJoCo, PPO locomotion, SAC navigation, SPDL curriculum"
    ),
    python_requires=">=3.10",
    packages=find_packages(include=["foundation", "environments", "agents", "hiqarl",
                                    "launchers"]),
    # the acting-only copies of the shipped gait and benchmark adversary, read where the
    # package runs without a clone (foundation/paths.py PACKAGE_DATA_DIR)
    package_data={"foundation": ["pretrained/COMMAND", "pretrained/*/*"]},
    install_requires=[
        # 1.10.2 hard-pins torch 2.5.1 and numpy 1.24.
        "mushroom-rl==1.10.1",
        # The committed results were made with MuJoCo 4.0.1; 4.1.0 steps the Go1 to other bits
        # (a quick Hi-QARL run differs from its first iteration): docs/reproduction.md.
        "mujoco==4.0.1",
        "mujoco-menagerie>=2026.10",
        "torch>=2.1",
        "numpy>=1.24",
        "scipy>=1.10",
        "gymnasium>=0.29",
        "matplotlib>=3.7",
        "tqdm>=4.60",
        "submitit>=1.5",
    ],
    extras_require={
        # rliable's aggregates for the tables (hiqarl/success_statistics.py); it brings pandas,
        # statsmodels, arch and seaborn, which nothing else in the package imports
        "stats": ["rliable>=1.2"],
        # Stable-Baselines3 trains on the Gymnasium tasks in tests/test_stable_baselines3.py
        "test": ["pytest>=7", "rliable>=1.2", "stable-baselines3>=2.4"],
    },
    entry_points={"console_scripts": ["hiqarl = launchers.cli:main"]},
)
