"""Figures and reports (``pip install -e ".[plots]"`` in a clone)."""
