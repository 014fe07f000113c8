"""Reading the tables of docs/WIRE.md (the same rules as
shared-types/tests/it/wire_doc.rs): a section runs from its heading to the
next heading; a table's cells are trimmed and unquoted from backticks."""

import os

DOC = os.path.join(os.path.dirname(__file__), "..", "..", "..", "docs", "WIRE.md")


def doc():
    with open(DOC, encoding="utf-8") as f:
        return f.read()


def section(text, heading):
    start = text.find("\n" + heading)
    if start < 0:
        raise AssertionError(f"WIRE.md has no heading `{heading}`")
    body = text[start + 1:]
    first = body.find("\n") + 1
    end = body.find("\n#", first)
    return body if end < 0 else body[: end + 1]


def tables(text):
    out, cur = [], []
    for line in text.splitlines():
        s = line.strip()
        if s.startswith("|") and s.endswith("|"):
            cells = [c.strip().strip("`") for c in s[1:-1].split("|")]
            if not all(set(c) <= set("-: ") for c in cells):
                cur.append(cells)
        elif cur:
            out.append(cur)
            cur = []
    if cur:
        out.append(cur)
    return out


def table(text, heading, first):
    for t in tables(section(text, heading)):
        if t[0][0] == first:
            return t[1:]
    raise AssertionError(f"`{heading}` has no table starting with `{first}`")
