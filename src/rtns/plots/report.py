"""Tables and the report page: the same tables written as Markdown and as one self-contained HTML page
(figures and the animation embedded as data URIs, the configuration at the end) that opens with a double
click and needs nothing beside it.
"""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path

from rtns.results.files import atomic_write

MIME = {".png": "image/png", ".gif": "image/gif"}


@dataclass(frozen=True)
class Cell:
    """One table cell: a number (shown to 4 significant digits), a fraction shown in per cent, or text.
    ``key`` names the number it shows (written as the cell's data-key), so a reader can find it."""

    value: float | str | None
    style: str = "number"  # "number", "percent" or "text"
    key: str = ""

    @property
    def text(self) -> str:
        if self.value is None:
            return "—"
        if self.style == "text" or isinstance(self.value, str):
            return str(self.value)
        if self.style == "percent":
            return f"{100.0 * self.value:.4g} %"
        return f"{self.value:.4g}"


@dataclass(frozen=True)
class Table:
    title: str
    columns: list[str]
    rows: list[list[Cell]]
    note: str = ""


@dataclass(frozen=True)
class Figure:
    path: Path
    caption: str


@dataclass
class Page:
    """What a report shows, in order: facts (label, value), tables, figures, the animation, the configuration."""

    title: str
    facts: list[tuple[str, str]] = field(default_factory=list)
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)
    animation: Path | None = None
    configuration_toml: str = ""
    show_animation: bool = True  # a page about a flight says where its animation is when it has none


def phase_name(bounds: list, k: int) -> str:
    """The k-th phase by its bounds, "1: 0–0.5 s" ("?" for a bound not reached)."""
    show = (lambda t: "?" if t is None else f"{t:.4g}")
    return f"{k + 1}: {show(bounds[k])}–{show(bounds[k + 1])} s"


# --- Markdown -------------------------------------------------------------------------------------------------


def markdown(page: Page) -> str:
    lines = [f"# {page.title}", ""]
    lines += [f"- {label}: {value}" for label, value in page.facts]
    for table in page.tables:
        lines += ["", f"## {table.title}", ""]
        if table.note:
            lines += [table.note, ""]
        lines.append("| " + " | ".join(table.columns) + " |")
        lines.append("|" + "---|" * len(table.columns))
        lines += ["| " + " | ".join(c.text.replace("|", "\\|") for c in row) + " |" for row in table.rows]
    if page.figures:
        lines += ["", "## Figures", ""]
        lines += [f"- [{f.caption}]({f.path.name})" for f in page.figures]
    return "\n".join(lines) + "\n"


# --- HTML -----------------------------------------------------------------------------------------------------

STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; padding: 0 1em; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; margin-top: 1.8em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; margin: 0.6em 0; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; }
td { text-align: right; font-variant-numeric: tabular-nums; } td.text, th { text-align: left; }
th { background: #f2f2f2; } .scroll { overflow-x: auto; } td.text { white-space: nowrap; } .note { color: #555; font-size: 0.9em; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { color: #555; font-size: 0.9em; } dl { display: grid; grid-template-columns: max-content auto; }
dt { font-weight: 600; padding-right: 1em; } dd { margin: 0; }
pre { background: #f7f7f7; padding: 1em; overflow-x: auto; font-size: 0.8em; }
"""


def _data_uri(path: Path) -> str:
    mime = MIME.get(path.suffix.lower(), "application/octet-stream")
    return f"data:{mime};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def _html_table(table: Table) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in table.columns)
    rows = []
    for row in table.rows:
        cells = []
        for cell in row:
            cls = ' class="text"' if cell.style == "text" or isinstance(cell.value, str) else ""
            key = f' data-key="{html.escape(cell.key)}"' if cell.key else ""
            cells.append(f"<td{cls}{key}>{html.escape(cell.text)}</td>")
        rows.append("<tr>" + "".join(cells) + "</tr>")
    note = f'<p class="note">{html.escape(table.note)}</p>' if table.note else ""
    return (f"<h2>{html.escape(table.title)}</h2>{note}<div class=\"scroll\"><table><thead><tr>{head}</tr>"
            f"</thead><tbody>{''.join(rows)}</tbody></table></div>")


def html_page(page: Page) -> str:
    parts = [f"<h1>{html.escape(page.title)}</h1>"]
    if page.facts:
        parts.append("<dl>" + "".join(f"<dt>{html.escape(k)}</dt><dd>{html.escape(v)}</dd>"
                                      for k, v in page.facts) + "</dl>")
    parts += [_html_table(t) for t in page.tables]
    if page.figures:
        parts.append("<h2>Figures</h2>")
        parts += [f'<figure><img src="{_data_uri(f.path)}" alt="{html.escape(f.caption)}">'
                  f"<figcaption>{html.escape(f.caption)}</figcaption></figure>" for f in page.figures]
    if page.animation is not None:
        parts.append(f'<h2>Deployment</h2><figure><img src="{_data_uri(page.animation)}" '
                     'alt="deployment animation"><figcaption>the whole system during the flight</figcaption></figure>')
    elif page.show_animation:
        parts.append('<h2>Deployment</h2><p class="note">no animation: simulate with --animate (or --report) '
                     "to include it</p>")
    if page.configuration_toml:
        parts.append("<h2>Configuration used</h2><details open><summary>TOML, as rtns simulate reads it"
                     f"</summary><pre>{html.escape(page.configuration_toml)}</pre></details>")
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(page.title)}'
            f"</title><style>{STYLE}</style></head><body>\n" + "\n".join(parts) + "\n</body></html>\n")


def write_page(page: Page, html_path: Path, markdown_path: Path | None = None) -> list[Path]:
    """Write the page as HTML (and Markdown), atomically."""
    text = html_page(page)
    written = [atomic_write(html_path, lambda tmp: tmp.write_text(text, encoding="utf-8"))]
    if markdown_path is not None:
        md = markdown(page)
        written.append(atomic_write(markdown_path, lambda tmp: tmp.write_text(md, encoding="utf-8")))
    return written


# --- a single run ---------------------------------------------------------------------------------------------


def write_run_report(summary: dict, configuration_toml: str, out_dir: Path, figures: list[Path]) -> Path:
    """report.html for one run without tests: its key results, characteristic times, phase averages, the
    figures and animation written beside it (``figures``: PNGs and GIF) and the configuration."""
    from rtns.analysis.campaign import FACTORS

    results = [[Cell(f"{label} ({name})", "text"), Cell(summary.get(name), key=name), Cell(unit, "text")]
               for name, (label, unit) in FACTORS.items()]
    tables = [Table("Key results", ["result", "value", "unit"], results, "— not reached in this run")]
    phases = summary.get("phase_averages")
    if phases:
        bounds = phases["bounds_s"]
        rows = [[Cell(phase_name(bounds, k), "text")]
                + [Cell(phases[q][k], key=f"phase_averages.{q}.{k}") for q in ("speed_mps", "vx_mps", "vy_mps",
                                                                                  "pitch_deg")]
                for k in range(len(bounds) - 1)]
        tables.append(Table("Phase averages", ["phase", "speed (m/s)", "v_x (m/s)", "v_y (m/s)", "pitch (°)"],
                            rows, "between the run's characteristic times 0–t1–t2–t3; — where the run does "
                            "not cover the phase"))
    facts = [("stopped", str(summary.get("stopped"))), ("integrator", f"{summary.get('integrator')}, dt "
             f"{summary.get('dt_s'):.3g} s"), ("nodes", str(summary.get("nodes"))),
             ("integration wall time", f"{summary.get('wall_time_s'):.3g} s")]
    pngs = [Figure(p, p.stem.replace("_", " ")) for p in figures if p.suffix == ".png"]
    gifs = [p for p in figures if p.suffix == ".gif"]
    page = Page(f"rtns simulation: {summary.get('name')}", facts, tables, pngs, gifs[0] if gifs else None,
                configuration_toml)
    return write_page(page, out_dir / "report.html")[0]
