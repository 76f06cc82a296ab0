"""Shipped agents: a format that holds no code (weights as safetensors, settings as JSON).

:mod:`~.format` (where agents live, file names, bounds, the policy settings as JSON),
:mod:`~.shapes` (the network shapes the settings declare) and :mod:`~.store` (loading,
discovering and converting agents; ``python -m baselines.agents``).
"""

from .store import (
    AGENTS,
    CONFIG_FILE,
    HISTORY_FILE,
    LEADERBOARDS,
    POLICY_FILE,
    discover,
    import_sb3_zip,
    load_agent,
    load_policy,
    main,
    observation_frames,
    policy_settings,
    read_json,
    save_policy,
)

__all__ = [
    "AGENTS",
    "CONFIG_FILE",
    "HISTORY_FILE",
    "LEADERBOARDS",
    "POLICY_FILE",
    "discover",
    "import_sb3_zip",
    "load_agent",
    "load_policy",
    "main",
    "observation_frames",
    "policy_settings",
    "read_json",
    "save_policy",
]
