"""``python -m baselines.agents``: convert or check shipped agents (:func:`.store.main`)."""

from .store import main

raise SystemExit(main())
