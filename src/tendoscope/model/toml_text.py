"""TOML text of robot files (``model.toml_text``): values written so that they read back
exactly (shared by :mod:`tendoscope.model.robotfile` and the tendon kinds' writers)."""

from __future__ import annotations


def toml_str(s: str) -> str:
    """A TOML basic string."""
    out = ['"']
    for ch in s:
        c = ord(ch)
        if ch == '"':
            out.append('\\"')
        elif ch == "\\":
            out.append("\\\\")
        elif ch == "\n":
            out.append("\\n")
        elif ch == "\t":
            out.append("\\t")
        elif c < 0x20 or c == 0x7F:
            out.append(f"\\u{c:04X}")
        else:
            out.append(ch)
    out.append('"')
    return "".join(out)


def toml_num(v: float) -> str:
    """A TOML float that reads back to exactly ``v`` (``repr`` of a finite float is valid TOML)."""
    return repr(float(v))


def toml_list(vs) -> str:
    return "[" + ", ".join(toml_num(v) for v in vs) + "]"


def toml_pair(p) -> str:
    return f"[{toml_num(p[0])}, {toml_num(p[1])}]"
