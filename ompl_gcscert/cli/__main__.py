"""``python -m ompl_gcscert.cli ARGS`` is ``gcscert ARGS``."""

from .app import run

run()
