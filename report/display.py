"""How report cells show figures and tables, independent of the kernel's matplotlib backend."""

from __future__ import annotations

import io
import re

#: ASCII punctuation: every character Pandoc's markdown lets a backslash escape.
_PUNCTUATION = re.compile(r"([!-/:-@\[-`{-~])")


def figure_png(fig, dpi: int = 150) -> bytes:
    """PNG bytes of a matplotlib figure, without the software/date metadata (same bytes twice)."""
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight", metadata={"Software": None})
    return buffer.getvalue()


def show_figure(fig, dpi: int = 150) -> None:
    """Display a figure as a PNG output and close it."""
    import matplotlib.pyplot as plt
    from IPython.display import Image, display

    display(Image(data=figure_png(fig, dpi)))
    plt.close(fig)


#: Relative column widths of a wide table (Pandoc reads them from the dashes of the line
#: under the header): each column's longest cell, within these bounds, so that headers
#: wrap and no short column is squeezed below a word.
COLUMN_DASHES = (10, 40)


def literal(text) -> str:
    """``text`` as literal markdown: its punctuation backslash-escaped, so that a string
    from a cube (a specimen, engine or material name, a reason) is shown as it is, never
    read as emphasis, a link, an image to embed, a cross-reference or a table's border."""
    return _PUNCTUATION.sub(r"\\\1", str(text))


def code_span(text) -> str:
    """``text`` as a markdown code span that shows it as written, whatever it holds: the
    fence is one backtick longer than the longest run of backticks inside, and whitespace
    runs (a line break, a blank line that would end the span) become one space."""
    text = " ".join(str(text).split())
    fence = "`" * (max((len(run) for run in re.findall("`+", text)), default=0) + 1)
    pad = " " if text.startswith("`") or text.endswith("`") else ""
    return f"{fence}{pad}{text}{pad}{fence}"


def _literal_cells(frame):
    """``frame`` with its text cells and column names as :func:`literal` markdown."""
    frame = frame.astype(object)
    for column in frame.columns:
        frame[column] = [literal(v) if isinstance(v, str) else v for v in frame[column]]
    frame.columns = [literal(c) if isinstance(c, str) else c for c in frame.columns]
    return frame


def table_markdown(df, floatfmt: str = ".3g", index: bool = False) -> str:
    """A DataFrame as a Pandoc pipe table: no index unless asked, missing values as "–",
    column widths from the cells (:data:`COLUMN_DASHES`), not from the headers.  Text is
    shown literally (:func:`literal`): the cells, the index and the column names."""
    frame = df.rename_axis(df.index.name or "").reset_index() if index else df
    frame = _literal_cells(frame)
    cells = frame.astype(object).where(frame.notna(), None)
    text = cells.to_markdown(index=False, floatfmt=floatfmt, missingval="–")
    lines = text.splitlines()
    if len(lines) < 3:
        return text
    body = [[c.strip() for c in line.strip("|").split("|")] for line in lines[2:]]
    rule = []
    for k, dashes in enumerate(c.strip() for c in lines[1].strip("|").split("|")):
        longest = max((len(row[k]) for row in body if k < len(row)), default=0)
        width = min(max(longest, COLUMN_DASHES[0]), COLUMN_DASHES[1])
        left, right = dashes.startswith(":"), dashes.endswith(":")
        rule.append((":" if left else "") + "-" * width + (":" if right else ""))
    lines[1] = "|" + "|".join(rule) + "|"
    return "\n".join(lines)


def show_table(df, floatfmt: str = ".3g", index: bool = False) -> None:
    """Display a DataFrame as a Pandoc pipe table (renders in HTML and PDF alike)."""
    from IPython.display import Markdown, display

    display(Markdown(table_markdown(df, floatfmt, index)))


def show_text(markdown: str) -> None:
    """Display generated prose (numbers computed, never typed); a string from a cube in it
    is :func:`literal`."""
    from IPython.display import Markdown, display

    display(Markdown(markdown))
