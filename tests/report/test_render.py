"""The offline Quarto renderer: a .qmd becomes HTML and a byte-reproducible PDF."""

import re

import pytest

from shapematters.errors import InputError
from shapematters.report.render import render

QMD = '''---
title: "Render check"
execute:
  echo: false
---

# Section

Inline maths $F_f / h_0^2$; the figure is @fig-check and the table @tbl-check.

```{python}
#| tags: [parameters]
label = "typed in the document"
```

```{python}
#| label: tbl-check
#| tbl-cap: "A check table"
import pandas as pd
from shapematters.report.display import show_table, show_text
show_table(pd.DataFrame({"sa_v": [0.4, None]}, index=["rock_001", "rock_002"]), index=True)
show_text(f"The label is {label}.")
```

```{python}
#| label: fig-check
#| fig-cap: "A check figure"
import matplotlib.pyplot as plt
from shapematters.report.display import show_figure
fig, ax = plt.subplots()
ax.plot([0, 1], [0, 2])
show_figure(fig)
```
'''


def test_render_html_and_reproducible_pdf(tmp_path):
    source = tmp_path / "check.qmd"
    source.write_text(QMD)
    first = render(source, tmp_path / "a")
    second = render(source, tmp_path / "b")
    html = first["html"].read_text()
    assert "Render check" in html and "rock_002" in html
    assert "data:image/png;base64" in html  # figure embedded: the HTML stands alone
    markdown = first["md"].read_text()
    # cross-references numbered as Quarto numbers them, each kind on its own
    assert "![Figure 1: A check figure](figures/fig-check-0.png){#fig-check" in markdown
    assert ": Table 1: A check table" in markdown
    assert "the figure is [Figure 1](#fig-check) and the table [Table 1](#tbl-check)" \
        in markdown
    # the index on request; a missing value as a dash
    assert re.search(r"^\| rock\\_002 \| +– +\|$", markdown, re.M)  # text cells escaped
    assert "The label is typed in the document." in markdown
    typ = (tmp_path / "a" / "check.typ").read_text()
    # Typst numbers its figures itself; a long table may break across pages
    assert "Figure 1: A check figure" not in typ and "A check figure" in typ
    assert "breakable: true" in typ
    assert first["pdf"].read_bytes()[:5] == b"%PDF-"
    assert first["pdf"].read_bytes() == second["pdf"].read_bytes()


def test_failing_cell_is_one_line_error_and_no_output(tmp_path):
    source = tmp_path / "bad.qmd"
    source.write_text(QMD.replace("ax.plot([0, 1], [0, 2])", "raise ValueError('no cube')"))
    with pytest.raises(InputError, match="no cube") as err:
        render(source, tmp_path / "out")
    assert "\n" not in str(err.value)
    assert not (tmp_path / "out").exists()  # no empty output folder either


def test_parameters_are_set_after_the_parameters_cell(tmp_path):
    source = tmp_path / "check.qmd"
    source.write_text(QMD)
    written = render(source, tmp_path / "out", formats=(), params={"label": "given"})
    assert "The label is given." in written["md"].read_text()


def test_a_reference_to_no_cell_is_a_one_line_error(tmp_path):
    source = tmp_path / "check.qmd"
    source.write_text(QMD.replace("@tbl-check", "@tbl-missing"))
    with pytest.raises(InputError, match="@tbl-missing, which no cell defines"):
        render(source, tmp_path / "out", formats=())


def test_the_report_document_conforms_to_quarto():
    """The shipped document: a parameters cell, every figure and table cell labelled with a
    caption, every cross-reference defined, and no number typed in a caption or the text
    (Quarto numbers them; a typed "Figure 3" would be numbered twice)."""
    import jupytext

    from shapematters.report.render import (
        REPORT,
        _cell_options,
        _cell_tags,
        _front_matter,
        crossref_numbers,
        project_settings,
    )

    meta, body = _front_matter(REPORT.read_text(encoding="utf-8"))
    notebook = jupytext.reads(body, fmt="Rmd")
    code = [c for c in notebook.cells if c.cell_type == "code"]
    assert sum("parameters" in _cell_tags(c) for c in code) == 1
    numbers = crossref_numbers(notebook)
    for cell in code:
        if "parameters" in _cell_tags(cell):
            continue  # Quarto's parameters cell is found by its tag
        label = _cell_options(cell.source).get("label", "")
        assert label, f"unlabelled cell: {cell.source[:60]}"
        if label.startswith(("fig-", "tbl-")):
            assert label in numbers, f"{label} has no caption"
    references = {m for c in notebook.cells if c.cell_type == "markdown"
                  for m in re.findall(r"@((?:fig|tbl)-[\w-]+)", c.source)}
    assert references and references <= set(numbers)
    # the paper's own figures are named as such ("the paper's Figure 7"); ours never are
    assert not re.findall(r"(?<!paper's )\b(?:Figures?|Tables?|Fig\.) \d", body)
    execute_dir, settings = project_settings(REPORT)
    assert execute_dir == REPORT.parent
    assert settings["execute"]["freeze"] == "auto"
