"""The API reference matches the code (regenerate with `python docs/make_api.py`)."""

import importlib.util
from pathlib import Path

DOCS = Path(__file__).parents[1] / "docs"


def test_api_reference_is_up_to_date(tmp_path, monkeypatch):
    spec = importlib.util.spec_from_file_location("make_api", DOCS / "make_api.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    written = {}
    monkeypatch.setattr(mod.Path, "write_text", lambda self, text: written.setdefault("t", text))
    mod.main()
    assert written["t"] == (DOCS / "api.md").read_text(), "run: python docs/make_api.py"
