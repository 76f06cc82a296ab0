"""``python -m baselines.agents``: convert or check shipped agents (:func:`.store.main`)."""

from .store import main

if __name__ == "__main__":  # importing it (the API reference does) runs nothing
    raise SystemExit(main())
