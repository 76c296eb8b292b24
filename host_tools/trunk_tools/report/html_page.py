"""The head every HTML report page shares (sweep report, identification, tuning): one style, one title."""
from __future__ import annotations

import html

_STYLE = """body{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
table{border-collapse:collapse;font-size:0.9em}td,th{border:1px solid #bbb;padding:0.25em 0.5em;text-align:right}
td:first-child,th:first-child{text-align:left}figure{margin:1em 0}img{max-width:100%}
figcaption{font-size:0.9em;color:#555}.note{color:#a50}"""


def page_head(title: str) -> str:
    """The page from its doctype to its <h1> (the title), newline-ended."""
    t = html.escape(title)
    return (f'<!doctype html>\n<html lang="en"><head><meta charset="utf-8"><title>{t}</title>\n'
            f"<style>{_STYLE}</style></head><body>\n<h1>{t}</h1>\n")
