"""Render the Quarto report without Quarto: jupytext -> nbclient -> pandoc -> Typst.

``report/shape-matters.qmd`` is a plain Quarto document (``{python}`` chunks,
``#|`` options) that ``quarto render`` handles where Quarto exists.  Quarto
cannot be installed from the package registries, so this module renders the
same file offline:

1. jupytext reads the ``.qmd`` (its "Rmd" reader understands ``{python}``
   chunks);
2. nbclient executes it in a fresh kernel, in the output directory;
3. the executed notebook becomes Pandoc markdown: markdown cells as they are;
   each code cell contributes its rich outputs (``text/markdown`` tables,
   ``image/png`` figures saved beside the document), its source only when the
   cell says ``#| echo: true``;
4. pandoc (the ``pypandoc_binary`` wheel) writes self-contained HTML and Typst
   source; the ``typst`` wheel compiles the PDF with a fixed timestamp, so the
   same inputs give the same bytes.

Report cells only call the package (:mod:`shapematters.report.artifacts`):
every figure and table is one function of the results cube.
"""

from __future__ import annotations

import base64
import datetime as _dt
import os
import re
from pathlib import Path

from shapematters.errors import InputError

#: The PDF's fixed creation date (reproducible bytes).
PDF_TIMESTAMP = int(_dt.datetime(2026, 1, 1, tzinfo=_dt.UTC).timestamp())

REPORT = Path(__file__).with_name("shape-matters.qmd")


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


def notebook_to_markdown(nb, out_dir: Path, echo_default: bool = False) -> str:
    """Pandoc markdown from an executed notebook (figures written to ``out_dir/figures``)."""
    figures = out_dir / "figures"
    parts: list[str] = []
    for index, cell in enumerate(nb.cells):
        if cell.cell_type == "markdown":
            parts.append(cell.source)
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
        for k, output in enumerate(cell.get("outputs", [])):
            if output.output_type == "error":
                raise InputError(f"report cell {label} failed: {output.ename}: {output.evalue}")
            data = output.get("data", {})
            if "text/markdown" in data:
                parts.append(data["text/markdown"])
            elif "image/png" in data:
                figures.mkdir(parents=True, exist_ok=True)
                name = f"{label}-{k}.png"
                (figures / name).write_bytes(base64.b64decode(data["image/png"]))
                caption = options.get("fig-cap", "")
                parts.append(f"![{caption}](figures/{name}){{width=100%}}")
            elif "text/plain" in data and output.output_type == "execute_result":
                parts.append(f"```\n{data['text/plain']}\n```")
            elif output.output_type == "stream" and options.get("output") == "true":
                parts.append(f"```\n{output.text}\n```")
    return "\n\n".join(p.strip("\n") for p in parts if p.strip()) + "\n"


def render(qmd: str | os.PathLike = REPORT, out_dir: str | os.PathLike = "report/_build",
           formats: tuple[str, ...] = ("html", "pdf"), env: dict[str, str] | None = None,
           timeout_s: int = 1800) -> dict[str, Path]:
    """Execute ``qmd`` and write ``<stem>.html`` / ``<stem>.pdf`` in ``out_dir``.

    ``env`` is set in the kernel's environment (the report reads the cube path
    from ``SHAPEMATTERS_CUBE``).  Returns the paths written.
    """
    import jupytext
    import nbclient
    import pypandoc
    import typst

    from shapematters.io import atomic_path

    qmd = Path(qmd)
    if not qmd.exists():
        raise InputError(f"report source {qmd} not found")
    out_dir = Path(out_dir).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    meta, body = _front_matter(qmd.read_text(encoding="utf-8"))
    notebook = jupytext.reads(body, fmt="Rmd")
    notebook.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                       "language": "python"}
    old_env = {k: os.environ.get(k) for k in (env or {})}
    os.environ.update(env or {})
    try:
        client = nbclient.NotebookClient(notebook, timeout=timeout_s, kernel_name="python3",
                                         resources={"metadata": {"path": str(out_dir)}})
        client.execute()
    except nbclient.exceptions.CellExecutionError as err:
        first = str(err).strip().splitlines()[-1] if str(err).strip() else "cell failed"
        raise InputError(f"the report failed while executing: {first}") from None
    finally:
        for key, value in old_env.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
    echo_default = bool(meta.get("execute", {}).get("echo", False))
    markdown = notebook_to_markdown(notebook, out_dir, echo_default)
    title = meta.get("title", qmd.stem)
    extra = [f"--metadata=title:{title}"]
    for key in ("subtitle", "author", "date"):
        if key in meta:
            extra.append(f"--metadata={key}:{meta[key]}")
    md_path = out_dir / f"{qmd.stem}.md"
    md_path.write_text(markdown, encoding="utf-8")
    written = {"md": md_path}
    cwd = os.getcwd()
    os.chdir(out_dir)  # pandoc resolves figures/... relative to the document
    try:
        if "html" in formats:
            target = out_dir / f"{qmd.stem}.html"
            with atomic_path(target) as tmp:
                pypandoc.convert_text(markdown, "html5", format="markdown", outputfile=str(tmp),
                                      extra_args=["--standalone", "--embed-resources", *extra])
            written["html"] = target
        if "pdf" in formats:
            typ = out_dir / f"{qmd.stem}.typ"
            pypandoc.convert_text(markdown, "typst", format="markdown", outputfile=str(typ),
                                  extra_args=["--standalone", *extra])
            target = out_dir / f"{qmd.stem}.pdf"
            with atomic_path(target) as tmp:
                typst.compile(str(typ), output=str(tmp), root=str(out_dir),
                              timestamp=PDF_TIMESTAMP)
            written["pdf"] = target
    finally:
        os.chdir(cwd)
    return written


def render_cube(cube_path: str | os.PathLike, out_dir: str | os.PathLike = "report/_build",
                formats: tuple[str, ...] = ("html", "pdf"), backend: str | None = None,
                campaign_dir: str | os.PathLike | None = None) -> dict[str, Path]:
    """Render the paper's report from a results cube (the run files beside it by default).

    ``backend`` is the engine whose runs are shown: by default the cube's only one,
    else ``numba``.
    """
    from shapematters import cube as cube_io

    cube_path = Path(cube_path).resolve()
    if not cube_path.exists():
        raise InputError(f"results cube {cube_path} not found; make it with `shapematters "
                         "paper` or `shapematters run`")
    if backend is None:
        held = [str(b) for b in cube_io.read_cube(cube_path)["backend"].values]
        backend = held[0] if len(held) == 1 else "numba"
    campaign = Path(campaign_dir).resolve() if campaign_dir is not None else cube_path.parent
    return render(out_dir=out_dir, formats=formats,
                  env={"SHAPEMATTERS_CUBE": str(cube_path),
                       "SHAPEMATTERS_CAMPAIGN": str(campaign),
                       "SHAPEMATTERS_BACKEND": backend})
