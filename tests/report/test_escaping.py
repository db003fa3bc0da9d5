"""Strings from a cube reach the report as text (issue 15, defect 12).

A specimen name, an engine name or a run's quality reason is the user's (or a tampered
cube's) text.  The report shows it as written: never as HTML of its own (a script, an
element), a markdown link or image (a ``javascript:`` URL, a remote picture), emphasis,
a cross-reference or a table border.  Before the fix the table cells went into Pandoc's
markdown raw and Pandoc passed raw HTML through, so ``<script>`` in a specimen name was a
script in the HTML.
"""

from __future__ import annotations

import re

import numpy as np
import xarray as xr

from shapematters import schema

#: Text from a cube that would be markup if it were not escaped.
HOSTILE_NAME = '<script>alert("name")</script>**bold**'
HOSTILE_REASON = '[click](javascript:alert(1)) ![x](http://example.invalid/x.png) a | b @fig-x'


def hostile_cube() -> xr.Dataset:
    """One failed run whose specimen name and quality reason hold markup."""
    shape = (1, 1, 1, 1)
    coords = {"specimen": [HOSTILE_NAME], "mode": ["static"], "backend": ["<i>engine</i>"],
              "replicate": [0]}
    return xr.Dataset({"quality_gate": (schema.RUN_DIMS, np.full(shape, "not quasi-static")),
                       "quality_reason": (schema.RUN_DIMS, np.full(shape, HOSTILE_REASON))},
                      coords=coords)


QMD = """---
title: "Escaping check"
execute:
  echo: false
---

```{python}
import xarray as xr
from shapematters.report import artifacts as A
from shapematters.report.display import show_text
show_text(A.quality_flags_text(xr.load_dataset(CUBE)))
show_text("Raw HTML in prose stays text: <b>raw</b> <script>alert(2)</script>")
```
"""


def test_strings_from_a_cube_reach_the_html_as_text(tmp_path):
    import html as html_module

    from shapematters.report.render import render

    hostile_cube().to_netcdf(tmp_path / "cube.nc")
    source = tmp_path / "escaping.qmd"
    source.write_text(QMD.replace("CUBE", repr(str(tmp_path / "cube.nc"))))
    html = render(source, tmp_path / "out", formats=("html",))["html"].read_text()
    body = html[html.index("<body"):]
    assert "<script" not in body  # neither the name's nor the prose's script
    assert "<a " not in body and "<img" not in body
    assert "<strong>" not in body and "<b>" not in body and "<i>" not in body
    # shown as written, each in one table cell (the | did not split the reason's cell)
    cells = [" ".join(html_module.unescape(c).split())  # Pandoc wraps long lines
             for c in re.findall(r"<td[^>]*>(.*?)</td>", body, re.S)]
    assert HOSTILE_NAME in cells and "<i>engine</i>" in cells and HOSTILE_REASON in cells
    text = " ".join(html_module.unescape(body).split())
    assert "Raw HTML in prose stays text: <b>raw</b> <script>alert(2)</script>" in text


def test_a_table_cell_is_literal_markdown():
    """The cell text that Pandoc reads back is the text written (every punctuation mark)."""
    import pandas as pd
    import pypandoc

    from shapematters.report.display import table_markdown
    from shapematters.report.render import MARKDOWN_READER

    text = "".join(chr(c) for c in range(33, 127))  # every printable ASCII character
    frame = pd.DataFrame({"text": [text], "value": [1.5]}, index=pd.Index([text], name="n"))
    markdown = table_markdown(frame, index=True)
    plain = pypandoc.convert_text(markdown, "plain", format=MARKDOWN_READER,
                                  extra_args=["--columns=10000"])
    assert plain.count(text) == 2  # the index and the cell, each whole


#: A material name whose backticks would end a one-backtick code span and free a link.
HOSTILE_MATERIAL = "rock` [click](javascript:alert(1)) ``x"


def test_the_cubes_material_name_is_shown_as_written(tmp_path, monkeypatch):
    """The calibration section names the cube's material (and its folder) in code spans;
    a name holding backticks cannot end one early and turn what follows into markup."""
    import html as html_module

    import pypandoc

    from shapematters.report import calibration as M
    from shapematters.report.render import MARKDOWN_READER

    monkeypatch.setattr(M, "cube_material", lambda: (HOSTILE_MATERIAL, {}))
    M.use(tmp_path / "nothing-here")
    try:
        text = M.summary_text()
    finally:
        M.use(None)
    html = pypandoc.convert_text(text, "html5", format=MARKDOWN_READER)
    assert "<a " not in html
    spans = [html_module.unescape(c) for c in re.findall(r"<code>(.*?)</code>", html, re.S)]
    assert HOSTILE_MATERIAL in spans
    assert str(tmp_path / "nothing-here" / HOSTILE_MATERIAL) in spans
