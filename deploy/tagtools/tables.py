"""Markdown tables."""


def markdown_table(header, rows, align=None):
    """Lines of a Markdown table: `header` a list of column titles, `rows`
    lists of cells (anything str() reads well: format numbers before)."""
    lines = ["| " + " | ".join(str(h) for h in header) + " |",
             "|" + "|".join(align or ["---"] * len(header)) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return lines
