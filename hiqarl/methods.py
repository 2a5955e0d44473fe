"""The four methods as data: what distinguishes them, and which config sections each reads.

Kept free of torch and MuJoCo imports, so the table and plot scripts can use it.
"""
from __future__ import annotations

import dataclasses
from typing import Literal


@dataclasses.dataclass(frozen=True)
class MethodSpec:
    """What distinguishes the four methods."""

    adversary: Literal["temperature_sac", "sac", "still", "random"]
    adversary_learns: bool
    curriculum: bool

    @property
    def unused_sections(self) -> tuple[str, ...]:
        """Config sections this method never reads: two runs that differ only there are runs of
        the same config (e.g. RARL runs made before a change of the SPDL defaults)."""
        return (() if self.curriculum else ("spdl",)) + \
            (() if self.adversary_learns else ("adversary",))


METHODS: dict[str, MethodSpec] = {
    "hiqarl": MethodSpec("temperature_sac", adversary_learns=True, curriculum=True),
    "rarl": MethodSpec("sac", adversary_learns=True, curriculum=False),
    "static": MethodSpec("still", adversary_learns=False, curriculum=False),
    "random": MethodSpec("random", adversary_learns=False, curriculum=False),
}
