"""The API reference matches the code (regenerate with `python docs/make_api.py`)."""

import importlib.util
import re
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


def _deviation_rows():
    """{field: (literal cell, paper cell)} of the table in docs/model.md's Deviations section."""
    text = (DOCS / "model.md").read_text()
    section = text.split("## Deviations of the `paper` preset", 1)[1].split("\n## ", 1)[0]
    rows = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) >= 5 and re.fullmatch(r"`[a-z_]+\.[a-z_]+`", cells[0]):
            rows[cells[0].strip("`")] = (cells[2], cells[3])
    return rows


def _leading_value(cell):
    """The value a cell starts with: a `word` or a number."""
    import re

    m = re.match(r"`([^`]+)`|(-?[0-9][0-9.,]*)", cell)
    assert m, cell
    return m.group(1) if m.group(1) is not None else float(m.group(2).replace(",", ""))


def test_deviation_table_lists_exactly_the_paper_presets_deviations():
    from evoimrl.config import Config
    from evoimrl.presets import PAPER_DEVIATIONS

    rows = _deviation_rows()
    fields = {f"{sec}.{key}": value for sec, vals in PAPER_DEVIATIONS.items()
              for key, value in vals.items()}
    assert set(rows) == set(fields)
    literal = Config(preset="literal")

    def as_cell(v):
        return ("true" if v else "false") if isinstance(v, bool) else v

    for name, value in fields.items():
        lit_cell, paper_cell = rows[name]
        assert _leading_value(paper_cell) == as_cell(value), name
        sec, key = name.split(".")
        assert _leading_value(lit_cell) == as_cell(getattr(getattr(literal, sec), key)), name


def test_docs_tables_match_the_committed_results():
    from evoimrl.studies.tables import regenerate

    assert regenerate(check=True) == [], "run: python -m evoimrl.studies.tables"


def test_a_stale_table_is_reported(tmp_path):
    import shutil

    from evoimrl.studies.tables import regenerate

    root = Path(__file__).parents[1]
    shutil.copytree(root / "results", tmp_path / "results")
    doc = tmp_path / "docs" / "x.md"
    doc.parent.mkdir()
    doc.write_text("before\n<!-- table: childhood-rewards -->\nold numbers\n<!-- /table -->\n")
    assert regenerate(tmp_path, check=True) == ["docs/x.md: childhood-rewards"]
    assert regenerate(tmp_path) == ["docs/x.md: childhood-rewards"]  # rewritten
    assert regenerate(tmp_path, check=True) == []
    assert "old numbers" not in doc.read_text() and doc.read_text().startswith("before\n")


def test_the_ablation_study_reverts_each_deviation_once():
    """studies/ablation.toml has one condition per field of PAPER_DEVIATIONS, named after it,
    whose configuration differs from paper's in that field, set to its literal value."""
    from evoimrl.config import SECTIONS, Config, load_config
    from evoimrl.presets import PAPER_DEVIATIONS
    from evoimrl.studies.spec import load_study

    study = load_study(Path(__file__).parents[1] / "studies" / "ablation.toml")
    conds = {c.name: c.config for c in study.conditions}
    fields = [f"{sec}.{key}" for sec, vals in PAPER_DEVIATIONS.items() for key in vals]
    assert set(conds) == {"paper", "literal", *fields}
    paper, literal = load_config("paper"), Config(preset="literal")
    for name in fields:
        sec, key = name.split(".")
        cfg = conds[name]
        assert getattr(getattr(cfg, sec), key) == getattr(getattr(literal, sec), key), name
        changed = {f"{s}.{k}" for s in SECTIONS for k, v in vars(getattr(cfg, s)).items()
                   if v != getattr(getattr(paper, s), k)}
        allowed = {name} | ({"selector.entropy"} if name == "selector.policy" else set())
        assert changed == allowed, name
