"""Render the Quarto report without Quarto: jupytext -> nbclient -> pandoc -> Typst.

``report/shape-matters.qmd`` is a Quarto document (``{python}`` chunks, ``#|`` options,
``_quarto.yml`` beside it) that ``quarto render`` handles where Quarto exists.  Quarto
cannot be installed from the package registries (PyPI's ``quarto-cli`` is a source
package that downloads the Quarto binary from GitHub when it is built, and Debian has no
package), so this module renders the same file offline, doing what Quarto does:

1. jupytext reads the ``.qmd`` (its "Rmd" reader understands ``{python}`` chunks);
2. parameters: the values given (``params``) are set in a cell inserted after the cell
   tagged ``parameters``, as Quarto's ``-P name:value`` (and Papermill) do;
3. nbclient executes the notebook in a fresh kernel whose working directory is the one
   ``_quarto.yml``'s ``execute-dir`` names (``project``: the folder of ``_quarto.yml``;
   ``file``: the document's folder);
4. the executed notebook becomes Pandoc markdown: markdown cells as they are, each code
   cell its rich outputs (``text/markdown`` tables, ``image/png`` figures saved under
   ``figures/`` of the output directory), its source only with ``#| echo: true``;
   cross-references as Quarto numbers them: cells labelled ``fig-*`` with a ``fig-cap``
   and ``tbl-*`` with a ``tbl-cap`` are numbered in order of appearance, captions read
   "Figure 1: ..." / "Table 1: ...", and ``@fig-...`` / ``@tbl-...`` in the text become
   "Figure 1" / "Table 1" linked to them;
5. pandoc (the ``pypandoc_binary`` wheel) writes self-contained HTML and Typst source,
   resolving figures in the output directory; the ``typst`` wheel compiles the PDF with
   a fixed timestamp, so the same inputs give the same bytes.

Report cells only call the package (:mod:`shapematters.report.artifacts`): every figure
and table is one function of the results cube.
"""

from __future__ import annotations

import base64
import contextlib
import datetime as _dt
import os
import re
from pathlib import Path

from shapematters.errors import InputError

#: Pandoc's reader: markdown without raw HTML or raw TeX, so that nothing in a report (a
#: string from a cube included) reaches the HTML or the PDF as markup of its own.
MARKDOWN_READER = "markdown-raw_html-raw_tex-raw_attribute"
#: Terminal colour codes (the kernel colours the traceback a failed cell reports).
ANSI_ESCAPE = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")

#: The PDF's fixed creation date (reproducible bytes).
PDF_TIMESTAMP = int(_dt.datetime(2026, 1, 1, tzinfo=_dt.UTC).timestamp())

REPORT = Path(__file__).with_name("shape-matters.qmd")
#: Seconds the kernel may take to start.
KERNEL_STARTUP_S = 600
#: Cross-reference kinds: label prefix -> (caption option, the word Quarto uses).
CROSSREF = {"fig": ("fig-cap", "Figure"), "tbl": ("tbl-cap", "Table")}
_REFERENCE = re.compile(r"(?<![\w@\\])@((?:fig|tbl)-[\w-]+)")  # not an escaped \@


def _front_matter(text: str) -> tuple[dict, str]:
    import yaml

    match = re.match(r"^---\n(.*?)\n---\n", text, flags=re.S)
    if not match:
        return {}, text
    return yaml.safe_load(match.group(1)) or {}, text[match.end():]


def _cell_options(source: str) -> dict[str, str]:
    options = {}
    for line in source.splitlines():
        m = re.match(r"^#\|\s*([\w-]+)\s*:\s*(.*)$", line)
        if m:
            options[m.group(1)] = m.group(2).strip().strip('"')
    return options


def project_settings(qmd: Path) -> tuple[Path, dict]:
    """(the directory cells execute in, the ``_quarto.yml`` settings) of a document."""
    import yaml

    config = qmd.parent / "_quarto.yml"
    settings = yaml.safe_load(config.read_text(encoding="utf-8")) or {} if config.exists() \
        else {}
    execute_dir = settings.get("project", {}).get("execute-dir", "file")
    if execute_dir not in ("file", "project"):
        raise InputError(f"{config}: execute-dir must be file or project, got {execute_dir!r}")
    return (config.parent if execute_dir == "project" else qmd.parent).resolve(), settings


def inject_parameters(notebook, params: dict) -> None:
    """Set ``params`` in a cell after the one tagged ``parameters`` (Quarto's ``-P``)."""
    import nbformat

    if not params:
        return
    k = next((k for k, cell in enumerate(notebook.cells)
              if cell.cell_type == "code" and "parameters" in _cell_tags(cell)), None)
    if k is None:
        raise InputError("the report has no cell tagged parameters (#| tags: [parameters]) "
                         "to receive " + ", ".join(params))
    source = "\n".join(f"{name} = {value!r}" for name, value in params.items())
    injected = nbformat.v4.new_code_cell(source)
    injected.metadata["tags"] = ["injected-parameters"]
    notebook.cells.insert(k + 1, injected)


def _cell_tags(cell) -> list[str]:
    tags = list(cell.get("metadata", {}).get("tags", []))
    option = _cell_options(cell.source).get("tags", "")
    tags += [t.strip() for t in option.strip("[]").split(",") if t.strip()]
    return tags


def crossref_numbers(nb) -> dict[str, str]:
    """``fig-*`` / ``tbl-*`` label -> "Figure N" / "Table N", numbered in order of the
    cells that carry the caption (Quarto's rule)."""
    numbers, counts = {}, {kind: 0 for kind in CROSSREF}
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        options = _cell_options(cell.source)
        label = options.get("label", "")
        kind = label.split("-", 1)[0]
        if kind in CROSSREF and options.get(CROSSREF[kind][0]):
            counts[kind] += 1
            numbers[label] = f"{CROSSREF[kind][1]} {counts[kind]}"
    return numbers


def _link_references(text: str, numbers: dict[str, str]) -> str:
    def replace(match):
        label = match.group(1)
        if label not in numbers:
            raise InputError(f"the report refers to @{label}, which no cell defines "
                             "(a label with a caption)")
        return f"[{numbers[label]}](#{label})"
    return _REFERENCE.sub(replace, text)


def notebook_to_markdown(nb, out_dir: Path, echo_default: bool = False) -> str:
    """Pandoc markdown from an executed notebook (figures written to ``out_dir/figures``)."""
    figures = out_dir / "figures"
    numbers = crossref_numbers(nb)
    parts: list[str] = []
    for index, cell in enumerate(nb.cells):
        if cell.cell_type == "markdown":
            parts.append(_link_references(cell.source, numbers))
            continue
        if cell.cell_type != "code":
            continue
        options = _cell_options(cell.source)
        echo = options.get("echo", str(echo_default).lower()) == "true"
        label = options.get("label", f"cell-{index}")
        if echo:
            code = "\n".join(line for line in cell.source.splitlines()
                             if not line.startswith("#|"))
            parts.append(f"```python\n{code}\n```")
        number = numbers.get(label)
        for k, output in enumerate(cell.get("outputs", [])):
            if output.output_type == "error":
                raise InputError(f"report cell {label} failed: {output.ename}: {output.evalue}")
            data = output.get("data", {})
            if "text/markdown" in data:
                text = _link_references(data["text/markdown"], numbers)
                if number and label.startswith("tbl-"):
                    text = (f"::: {{#{label}}}\n\n: {number}: {options['tbl-cap']}\n\n"
                            f"{text}\n\n:::")
                    number = None  # one caption per cell
                parts.append(text)
            elif "image/png" in data:
                figures.mkdir(parents=True, exist_ok=True)
                name = f"{label}-{k}.png"
                (figures / name).write_bytes(base64.b64decode(data["image/png"]))
                if number and label.startswith("fig-"):
                    parts.append(f"![{number}: {options['fig-cap']}](figures/{name})"
                                 f"{{#{label} width=100%}}")
                    number = None
                else:
                    parts.append(f"![](figures/{name}){{width=100%}}")
            elif "text/plain" in data and output.output_type == "execute_result":
                parts.append(f"```\n{data['text/plain']}\n```")
            elif output.output_type == "stream" and options.get("output") == "true":
                parts.append(f"```\n{output.text}\n```")
    return "\n\n".join(p.strip("\n") for p in parts if p.strip()) + "\n"


def render(qmd: str | os.PathLike = REPORT, out_dir: str | os.PathLike = "report/_build",
           formats: tuple[str, ...] = ("html", "pdf"), params: dict | None = None,
           timeout_s: int = 1800) -> dict[str, Path]:
    """Execute ``qmd`` with ``params`` and write ``<stem>.html`` / ``<stem>.pdf`` in
    ``out_dir``.  Returns the paths written (and the intermediate ``md``)."""
    import jupytext
    import nbclient

    from shapematters.io import check_output_folder, write_text_atomic

    qmd = Path(qmd)
    if not qmd.exists():
        raise InputError(f"report source {qmd} not found")
    out_dir = check_output_folder(out_dir).resolve()
    made = not out_dir.exists()
    out_dir.mkdir(parents=True, exist_ok=True)
    execute_dir, _ = project_settings(qmd)
    meta, body = _front_matter(qmd.read_text(encoding="utf-8"))
    notebook = jupytext.reads(body, fmt="Rmd")
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                       "language": "python"}
    inject_parameters(notebook, params or {})
    try:
        # a kernel on a loaded machine can take minutes to start (nbclient's default: 60 s)
        client = nbclient.NotebookClient(notebook, timeout=timeout_s, kernel_name="python3",
                                         startup_timeout=KERNEL_STARTUP_S,
                                         resources={"metadata": {"path": str(execute_dir)}})
        client.execute()
    except nbclient.exceptions.CellExecutionError as err:
        text = ANSI_ESCAPE.sub("", str(err)).strip()
        last = text.splitlines()[-1] if text else "cell failed"
        if made:  # a failed report leaves no empty folder behind
            with contextlib.suppress(OSError):
                out_dir.rmdir()
        raise InputError(f"the report failed while executing: {last}") from None
    echo_default = bool(meta.get("execute", {}).get("echo", False))
    markdown = notebook_to_markdown(notebook, out_dir, echo_default)
    md_path = out_dir / f"{qmd.stem}.md"
    write_text_atomic(md_path, markdown)
    return {"md": md_path, **_convert(markdown, meta, qmd.stem, out_dir, formats)}


def _convert(markdown: str, meta: dict, stem: str, out_dir: Path, formats) -> dict[str, Path]:
    """HTML and PDF (via Typst) from the markdown; figures resolved in ``out_dir``."""
    import pypandoc
    import typst

    from shapematters.io import atomic_path

    extra = [f"--metadata=title:{meta.get('title', stem)}", f"--resource-path={out_dir}"]
    for key in ("subtitle", "author", "date"):
        if key in meta:
            extra.append(f"--metadata={key}:{meta[key]}")
    written = {}
    if "html" in formats:
        target = out_dir / f"{stem}.html"
        with atomic_path(target) as tmp:
            pypandoc.convert_text(markdown, "html5", format=MARKDOWN_READER,
                                  outputfile=str(tmp),
                                  extra_args=["--standalone", "--embed-resources", *extra])
        written["html"] = target
    if "pdf" in formats:
        typ = out_dir / f"{stem}.typ"
        pypandoc.convert_text(typst_captions(markdown), "typst", format=MARKDOWN_READER,
                              outputfile=str(typ),
                              extra_args=["--standalone", *extra,
                                          f"--variable=header-includes:{TYPST_HEADER}"])
        target = out_dir / f"{stem}.pdf"
        with atomic_path(target) as tmp:
            typst.compile(str(typ), output=str(tmp), root=str(out_dir),
                          timestamp=PDF_TIMESTAMP)
        written["pdf"] = target
    return written


#: Typst settings of the PDF: a long table may continue on the next page (a figure is one
#: unbreakable block by default, and a table taller than the page would run off it).
TYPST_HEADER = "#show figure: set block(breakable: true)"
_CAPTION_NUMBER = re.compile(r"^(!\[|: )(?:Figure|Table) \d+: ", flags=re.M)


def typst_captions(markdown: str) -> str:
    """The markdown for Typst: captions without our "Figure N: " / "Table N: ", which
    Typst writes itself (it numbers figures and tables in the same order, each kind on its
    own, as :func:`crossref_numbers` does)."""
    return _CAPTION_NUMBER.sub(r"\1", markdown)


def render_cube(cube_path: str | os.PathLike, out_dir: str | os.PathLike = "report/_build",
                formats: tuple[str, ...] = ("html", "pdf"), backend: str | None = None,
                campaign_dir: str | os.PathLike | None = None,
                engine_cubes=(), crossval=None, resamples: int | None = None
                ) -> dict[str, Path]:
    """Render the paper's report from a results cube (the run files beside it by default).

    The document's parameters: ``cube``, ``backend`` (None: the cube's only engine, else
    numba), ``campaign`` (None: the cube's folder), ``engine_cubes`` (other engines'
    cubes for the per-engine verdicts) and ``crossval`` (``shapematters crossval`` tables;
    None keeps the document's default, the repository's committed ones) and ``resamples``
    (None: the analysis settings' count); the reference specimen comes from the cube.
    """
    cube_path = Path(cube_path).resolve()
    if not cube_path.exists():
        raise InputError(f"results cube {cube_path} not found; make it with `shapematters "
                         "paper` or `shapematters run`")
    params = {"cube": str(cube_path), "backend": backend,
              "campaign": str(Path(campaign_dir).resolve()) if campaign_dir else None,
              "engine_cubes": [str(Path(c).resolve()) for c in engine_cubes],
              "resamples": resamples}
    if crossval is not None:
        params["crossval"] = [str(Path(c).resolve()) for c in crossval]
    return render(out_dir=out_dir, formats=formats, params=params)
