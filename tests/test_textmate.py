"""The TextMate grammar of `.hair` (editors/vscode/syntaxes/hair.tmLanguage.json), run by a
small TextMate interpreter: every standard-library script is tokenised without gaps.

"Without gaps" is this property: every character of the file that is not whitespace lies in a
token whose scopes include at least one scope besides the root `source.hair`, and none of its
scopes is `invalid.*` (the grammar's last rule marks any character no other rule takes as
`invalid.illegal.character.hair`, so a gap would show as one).

The interpreter follows vscode-textmate's rules for what the grammar uses: lines are matched
with their "\\n"; at each position the earliest match among the current rule's patterns wins
(the end pattern of the enclosing begin/end rule first on a tie, then the patterns in order);
`match` rules scope their match and captures, `begin`/`end` rules push and pop a scope;
`include` names a repository rule or `$self`; `$1` in a capture's name is the capture's text.
Patterns are written in the syntax Oniguruma and Python's `re` share (the test compiles each)."""

from __future__ import annotations

import json
import re
from functools import cache
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
VSCODE = REPO / "editors" / "vscode"
GRAMMAR = VSCODE / "syntaxes" / "hair.tmLanguage.json"
SCRIPTS = sorted(
    [*(REPO / "src/hairc/stdlib_styles").glob("*.hair"),
     *(REPO / "src/hairc/stdlib_components").glob("*.hair")]
)  # fmt: skip


@cache
def _grammar() -> dict:
    return json.loads(GRAMMAR.read_text())


@cache
def _regex(pattern: str) -> re.Pattern:
    return re.compile(pattern)


def _expand(patterns: list[dict]) -> list[dict]:
    """The rules of a pattern list with its includes resolved (in order)."""
    g = _grammar()
    out: list[dict] = []
    for p in patterns:
        if "include" in p:
            ref = p["include"]
            target = g if ref == "$self" else g["repository"][ref.removeprefix("#")]
            out += (
                _expand(target["patterns"])
                if "patterns" in target and not ("match" in target or "begin" in target)
                else [target]
            )
        else:
            out.append(p)
    return out


def _capture_names(rule_captures: dict | None, m: re.Match) -> list[tuple[int, int, str]]:
    out = []
    for key, value in (rule_captures or {}).items():
        group = int(key)
        if m.group(group) is None or "name" not in value:
            continue
        name = re.sub(r"\$(\d+)", lambda d: m.group(int(d.group(1))) or "", value["name"])
        out.append((m.start(group), m.end(group), name))
    return out


def tokenize(text: str) -> list[tuple[int, list[str]]]:
    """(offset in text, scopes) of every character of `text`."""
    g = _grammar()
    root = g["scopeName"]
    stack: list[tuple[dict | None, list[str]]] = [(None, [root])]  # (begin rule, scopes)
    scopes: list[tuple[int, list[str]]] = []
    offset = 0
    for raw in text.split("\n"):
        line = raw + "\n"
        marks: list[list[str] | None] = [None] * len(line)
        pos = 0
        while pos < len(line):
            rule, current = stack[-1]
            patterns = _expand(rule.get("patterns", []) if rule else g["patterns"])
            best = None  # (start, priority, kind, rule, match)
            if rule is not None:
                m = _regex(rule["end"]).search(line, pos)
                if m:
                    best = (m.start(), -1, "end", rule, m)
            for i, p in enumerate(patterns):
                key = "match" if "match" in p else "begin"
                m = _regex(p[key]).search(line, pos)
                if m and (best is None or (m.start(), i) < best[:2]):
                    best = (m.start(), i, key, p, m)
            if best is None:
                for k in range(pos, len(line)):
                    marks[k] = current
                break
            start, _, kind, p, m = best
            for k in range(pos, start):
                marks[k] = current
            if kind == "end":
                inner = current
                stack.pop()
                _mark(marks, m, inner, p.get("endCaptures") or p.get("captures"))
            elif kind == "match":
                inner = current + ([p["name"]] if "name" in p else [])
                _mark(marks, m, inner, p.get("captures"))
            else:
                inner = current + ([p["name"]] if "name" in p else [])
                _mark(marks, m, inner, p.get("beginCaptures") or p.get("captures"))
                content = inner + ([p["contentName"]] if "contentName" in p else [])
                stack.append((p, content))
            if m.end() == pos and kind == "match":
                marks[pos] = marks[pos] or current
                pos += 1  # an empty match: move on, as vscode-textmate does
            else:
                pos = m.end()
        scopes += [(offset + k, s or [root]) for k, s in enumerate(marks[: len(raw)])]
        offset += len(line)
    return scopes


def _mark(marks: list, m: re.Match, scopes: list[str], captures: dict | None) -> None:
    for k in range(m.start(), m.end()):
        marks[k] = list(scopes)
    for a, b, name in _capture_names(captures, m):
        for k in range(a, b):
            marks[k] = marks[k] + [name]


def _all_rules(node: object):
    if isinstance(node, dict):
        yield node
        for v in node.values():
            yield from _all_rules(v)
    elif isinstance(node, list):
        for v in node:
            yield from _all_rules(v)


def test_every_pattern_is_a_regex_python_and_oniguruma_share():
    """GIVEN the grammar
    THEN each match/begin/end pattern compiles, and none uses Oniguruma-only syntax that the
    interpreter would read differently (\\h, \\G, \\A/\\z anchors, possessive quantifiers)."""
    found = 0
    for rule in _all_rules(_grammar()):
        for key in ("match", "begin", "end"):
            if isinstance(rule.get(key), str):
                _regex(rule[key])
                assert not re.search(r"\\[hGAzZ]|[*+?}]\+", rule[key]), rule[key]
                found += 1
    assert found > 20


@pytest.mark.parametrize("script", SCRIPTS, ids=[p.name for p in SCRIPTS])
def test_every_stdlib_script_is_tokenised_without_gaps(script):
    """GIVEN a standard-library script
    THEN every non-whitespace character has a scope besides source.hair and no invalid one."""
    text = script.read_text()
    gaps = []
    for offset, scopes in tokenize(text):
        if text[offset].isspace():
            continue
        if len(scopes) < 2 or any(s.startswith("invalid") for s in scopes):
            line = text.count("\n", 0, offset) + 1
            col = offset - text.rfind("\n", 0, offset)
            gaps.append(f"{script.name}:{line}:{col}: {text[offset]!r} {scopes}")
    assert not gaps, "\n".join(gaps[:20])


def test_tokens_get_the_scopes_an_editor_colours():
    """GIVEN a script with each kind of token
    THEN numbers and their units, comments, strings, keywords, declared names, calls, named
    arguments, settings, colours and a stray character get the expected scopes."""
    text = (
        '// a comment\nimport "x.hair" as x\nstyle bob extends x.base {\n'
        "    hairs = 2000\n    field g = gather(radius: 1.5cm, strength: -2)\n"
        "    render { hair_colour = #3b2414 }\n    /* block\n  still */ length = 50% $\n}\n"
    )
    by_offset = dict(tokenize(text))

    def scopes_of(needle: str, after: int = 0) -> list[str]:
        return by_offset[text.index(needle) + after]

    assert "comment.line.double-slash.hair" in scopes_of("a comment")
    assert "string.quoted.double.hair" in scopes_of("x.hair")
    assert "keyword.control.import.hair" in scopes_of("import")
    assert "entity.name.type.style.hair" in scopes_of("bob")
    assert "storage.modifier.extends.hair" in scopes_of("extends")
    assert "variable.other.property.setting.hair" in scopes_of("hairs")
    assert "storage.type.field.hair" in scopes_of("field")
    assert "entity.name.function.call.hair" in scopes_of("gather")
    assert "variable.parameter.hair" in scopes_of("radius")
    assert "constant.numeric.hair" in scopes_of("1.5cm")
    assert "keyword.other.unit.hair" in scopes_of("1.5cm", 3)
    assert "constant.other.colour.hair" in scopes_of("#3b2414")
    assert "comment.block.hair" in scopes_of("still")
    assert "keyword.other.unit.hair" in scopes_of("50%", 2)
    assert "invalid.illegal.character.hair" in scopes_of("$")


def test_the_extension_manifest_names_the_grammar_and_configuration():
    """GIVEN editors/vscode/package.json
    THEN it declares the `hair` language for .hair files with the language configuration
    (comments and brackets) and the grammar's scope, and the files it names exist."""
    manifest = json.loads((VSCODE / "package.json").read_text())
    (language,) = manifest["contributes"]["languages"]
    assert language["id"] == "hair" and ".hair" in language["extensions"]
    config = json.loads((VSCODE / language["configuration"]).read_text())
    assert config["comments"] == {"lineComment": "//", "blockComment": ["/*", "*/"]}
    assert ["{", "}"] in config["brackets"] and ["(", ")"] in config["brackets"]
    (grammar,) = manifest["contributes"]["grammars"]
    assert grammar["scopeName"] == _grammar()["scopeName"] == "source.hair"
    assert (VSCODE / grammar["path"]).resolve() == GRAMMAR.resolve()
