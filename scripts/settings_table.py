#!/usr/bin/env python3
"""Prints the markdown table of `suhmo train`'s settings from models/model_settings.inc and
models/train_settings.inc (the tables the code is built from), for docs/training.md."""
import pathlib
import re

ROOT = pathlib.Path(__file__).resolve().parent.parent
BRACKETS = {"closed": "[]", "closed_open": "[)", "open_closed": "(]", "open": "()"}


def range_text(r):
    m = re.fullmatch(r'(\w+)\((.*)\)', r)
    if m.group(1) == "unbounded":
        return ""
    if m.group(1) == "at_least":
        return ">= " + m.group(2)
    b = BRACKETS[m.group(1)]
    return b[0] + m.group(2) + b[1]


def default_text(d):
    if d == "std::nullopt":
        return "same"
    return d.split("::")[-1].lower() if "::" in d else d


def rows(path):
    text = "\n".join(line for line in path.read_text().splitlines() if not line.lstrip().startswith("//"))
    for m in re.finditer(r'SUHMO_SETTING\(', text):
        depth, i = 1, m.end()
        while depth:
            depth += {"(": 1, ")": -1}.get(text[i], 0) if text[i] != '"' else 0
            if text[i] == '"':
                i = text.index('"', i + 1)
            i += 1
        body = text[m.end():i - 1]
        parts, depth, cur, in_str = [], 0, "", False
        for ch in body:
            if ch == '"':
                in_str = not in_str
            if not in_str and ch in "(<":
                depth += 1
            if not in_str and ch in ")>":
                depth -= 1
            if ch == "," and depth == 0 and not in_str:
                parts.append(cur.strip())
                cur = ""
            else:
                cur += ch
        parts.append(cur.strip())
        type_, name, default, range_, on_resume, help_ = parts[0], parts[1], parts[2], parts[3], parts[4], ",".join(parts[5:])
        help_ = "".join(re.findall(r'"((?:[^"\\]|\\.)*)"', help_))
        yield name, type_, default, range_, on_resume, help_


def main():
    print("| setting | flag | type | default | range | on --resume | what |")
    print("|---|---|---|---|---|---|---|")
    for inc in ("model_settings.inc", "train_settings.inc"):
        for name, type_, default, range_, on_resume, help_ in rows(ROOT / "models" / inc):
            range_ = range_text(range_)
            default = default_text(default)
            type_ = type_.replace("std::", "").replace("optional<Variant>", "Variant or same")
            resume = "may change" if on_resume == "MayChange" else "fixed"
            help_ = help_.replace("|", "\\|")
            print(f"| `{name}` | `--{name.replace('_', '-')}` | {type_} | `{default}` | {range_} | {resume} | {help_} |")


if __name__ == "__main__":
    main()
