"""One set of names for the agents, with the older names accepted as aliases.

=========== ============================================ ================== ===========
name        agent                                        training variant   old names
=========== ============================================ ================== ===========
``pul``     PUL-SLAM: PUR reward (eq. 1–2) + LSD         ``full``           full, pur
``dasl``    DA-SLAM baseline: eq. 1 without P_t, no LSD  ``baseline``       baseline
``dasl-lsd`` ablation: DA-SLAM reward + LSD              ``lsd``            lsd
=========== ============================================ ================== ===========

The training code, ``run.json`` and ``episodes.csv`` still record the variant names of the
third column (``full``, ``baseline``, ``lsd``); shipped policy folders keep theirs
(``pulslam/policies/full`` is the shipped ``pul`` policy). The reward kinds ``pur`` and
``dasl`` (``reward.kind``) name rewards, not agents.
"""

from __future__ import annotations

from pulslam.errors import UnknownNameError

AGENTS: dict[str, str] = {
    "pul": "PUL-SLAM: PUR reward (eq. 1-2) + LSD, the paper's method",
    "dasl": "DA-SLAM baseline: eq. 1 without the path penalty P_t, no LSD",
    "dasl-lsd": "ablation: DA-SLAM reward + LSD",
}
"""Agent name → what it is."""

TRAINING_VARIANT: dict[str, str] = {"pul": "full", "dasl": "baseline", "dasl-lsd": "lsd"}
"""Agent name → the training variant (``pulslam.training.variants``) that trains it."""

ALIASES: dict[str, str] = {"full": "pul", "pur": "pul", "baseline": "dasl", "lsd": "dasl-lsd"}
"""Older agent names → the agent name they became."""


def agent_name(name: str) -> tuple[str, str | None]:
    """``(agent, note)``: the agent ``name`` denotes, and a note when ``name`` is an old alias.

    Raises:
        UnknownNameError: ``name`` is neither an agent nor an alias (the message lists both).
    """
    if name in AGENTS:
        return name, None
    if name in ALIASES:
        new = ALIASES[name]
        return new, f"{name!r} is now called {new!r} ({AGENTS[new]})"
    aliases = ", ".join(f"{old} = {new}" for old, new in ALIASES.items())
    raise UnknownNameError(f"unknown agent {name!r}; agents: {', '.join(AGENTS)} "
                           f"(older names: {aliases})")


def training_variant(name: str) -> tuple[str, str | None]:
    """``(variant, note)``: the training variant of agent ``name`` (new or old spelling)."""
    agent, note = agent_name(name)
    return TRAINING_VARIANT[agent], note
