"""Figures and reports (``pip install "evoimrl[plots]"``)."""
