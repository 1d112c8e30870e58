"""Stage 1, parse: source text -> AST (`ast.Module`) plus syntax diagnostics.

Rules: the grammar is `grammar/hair.lark` (LALR); no lark Tree or Token leaves this module;
lark's raw failures become named syntax errors (E01xx) with a caret at the offending token.
Comments are kept on the module (fmt puts them back)."""

from __future__ import annotations

import contextlib
import functools
import hashlib
import os
import pickle
import re
import tempfile
from importlib import resources
from pathlib import Path

from lark import Lark, Token, Transformer, Tree, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken

from .. import codes, diagnostics
from ..diagnostics import Diagnostics, Span
from . import ast

KEYWORDS = frozenset(
    {"import", "as", "let", "style", "extends", "region", "field", "repeat", "component", "use"}
)
# ASCII digits only: a full-width "１" is no number (E0101)
_NUMBER = re.compile(
    r"(([0-9]+\.[0-9]*|\.[0-9]+|[0-9]+)([eE][+-]?[0-9]+)?)([a-zA-Z_%][a-zA-Z_0-9%]*)?"
)
MAX_NESTING = 100  # levels of brackets, signs, operators and blocks in one file (E0109)
_UNIT_APART = re.compile(r"[0-9.]\s+(um|mm|cm|m|deg|rad)\s*$")

# Human names of terminals, for "expected ..." messages.
_TOKEN_NAMES = {
    "NAME": "a name",
    "NUMBER": "a number",
    "STRING": "a string",
    "COLOUR": "a colour",
    "LBRACE": "'{'",
    "RBRACE": "'}'",
    "LPAR": "'('",
    "RPAR": "')'",
    "LSQB": "'['",
    "RSQB": "']'",
    "COMMA": "','",
    "COLON": "':'",
    "EQUAL": "'='",
    "DOT": "'.'",
    "PLUS": "'+'",
    "MINUS": "'-'",
    "STAR": "'*'",
    "SLASH": "'/'",
    "$END": "the end of the file",
}


@functools.cache
def _parser() -> Lark:
    grammar = resources.files("hairc.grammar").joinpath("hair.lark").read_text(encoding="utf-8")
    return Lark(
        grammar,
        parser="lalr",
        propagate_positions=True,
        maybe_placeholders=True,
        lexer_callbacks={"LINE_COMMENT": _keep_comment, "BLOCK_COMMENT": _keep_comment},
        cache=True,
    )


# lark calls lexer callbacks for ignored terminals too; the lexer is built once, so its
# callback appends to the comment list of the parse in progress.
_comment_sink: list[Token] = []


def _keep_comment(tok: Token) -> Token:
    _comment_sink.append(tok)
    return tok


def _span(file: str, obj: object) -> Span:
    line = getattr(obj, "line", 1) or 1
    col = getattr(obj, "column", 1) or 1
    end_line = getattr(obj, "end_line", line) or line
    end_col = getattr(obj, "end_column", col + 1) or col + 1
    return Span(file, line, col, end_line, end_col)


class _ToAst(Transformer):
    def __init__(self, file: str):
        super().__init__()
        self.file = file

    def _s(self, meta: object) -> Span:
        return _span(self.file, meta)

    # ------------------------------------------------------------ expressions
    @v_args(meta=True)
    def number(self, meta, children):
        tok: Token = children[0]
        m = _NUMBER.fullmatch(str(tok))
        assert m is not None  # the lexer only makes NUMBER tokens that match
        return ast.Number(str(tok), float(m.group(1)), m.group(4) or "", self._s(tok))

    @v_args(meta=True)
    def colour(self, meta, children):
        return ast.ColourLit(str(children[0]), self._s(children[0]))

    @v_args(meta=True)
    def string(self, meta, children):
        tok = children[0]
        return ast.String(_unescape(str(tok)[1:-1]), str(tok), self._s(tok))

    @v_args(meta=True)
    def dotted(self, meta, children):
        return ast.Name(tuple(str(c) for c in children), self._s(meta))

    path = dotted

    @v_args(meta=True)
    def name(self, meta, children):
        return children[0]

    @v_args(meta=True)
    def call(self, meta, children):
        callee, *args = children
        args = tuple(a for a in args if a is not None)
        return ast.Call(callee, args, self._s(meta))

    @v_args(meta=True)
    def named_arg(self, meta, children):
        name, value = children
        return ast.Arg(str(name), value, self._s(meta), self._s(name))

    @v_args(meta=True)
    def pos_arg(self, meta, children):
        return ast.Arg(None, children[0], self._s(meta))

    @v_args(meta=True)
    def paren(self, meta, children):
        return ast.Paren(children[0], self._s(meta))

    @v_args(meta=True)
    def vector(self, meta, children):
        return ast.Vector(tuple(c for c in children if c is not None), self._s(meta))

    @v_args(meta=True)
    def list(self, meta, children):
        return ast.ListExpr(tuple(c for c in children if c is not None), self._s(meta))

    def _bin(op):  # noqa: N805 - a factory used in the class body
        @v_args(meta=True)
        def method(self, meta, children):
            return ast.BinOp(op, children[0], children[1], self._s(meta))

        return method

    add = _bin("+")
    sub = _bin("-")
    mul = _bin("*")
    div = _bin("/")

    @v_args(meta=True)
    def neg(self, meta, children):
        return ast.Unary("-", children[0], self._s(meta))

    @v_args(meta=True)
    def pos(self, meta, children):
        return ast.Unary("+", children[0], self._s(meta))

    # ------------------------------------------------------------ statements
    @v_args(meta=True)
    def assign(self, meta, children):
        path, value = children
        return ast.Assign(path.parts, value, self._s(meta), path.span)

    @v_args(meta=True)
    def block(self, meta, children):
        path, *body = children
        return ast.Block(path.parts, tuple(body), self._s(meta), path.span)

    @v_args(meta=True)
    def region_decl(self, meta, children):
        name, *body = children
        return ast.RegionDecl(str(name), tuple(body), self._s(meta), self._s(name))

    @v_args(meta=True)
    def field_decl(self, meta, children):
        name, value = children
        return ast.FieldDecl(str(name), value, self._s(meta), self._s(name))

    @v_args(meta=True)
    def repeat_stmt(self, meta, children):
        count, var, *body = children
        return ast.Repeat(count, str(var) if var is not None else None, tuple(body), self._s(meta))

    @v_args(meta=True)
    def let_decl(self, meta, children):
        name, value = children
        return ast.Let(str(name), value, self._s(meta), self._s(name))

    @v_args(meta=True)
    def import_decl(self, meta, children):
        target, alias = children
        return ast.Import(
            _unescape(str(target)[1:-1]), str(alias) if alias is not None else None, self._s(meta)
        )

    @v_args(meta=True)
    def style_decl(self, meta, children):
        name, extends, *body = children
        return ast.StyleDecl(str(name), extends, tuple(body), self._s(meta), self._s(name))

    @v_args(meta=True)
    def use_stmt(self, meta, children):
        name, *rest = children
        alias = rest[-1] if rest else None
        args = tuple(a for a in rest[:-1] if a is not None)
        return ast.Use(
            name,
            args,
            str(alias) if alias is not None else None,
            self._s(meta),
            self._s(alias) if alias is not None else None,
        )

    @v_args(meta=True)
    def param(self, meta, children):
        name, kind, default = children
        return ast.Param(
            str(name),
            str(kind) if kind is not None else None,
            default,
            self._s(meta),
            self._s(kind) if kind is not None else None,
        )

    @v_args(meta=True)
    def component_decl(self, meta, children):
        name, *rest = children
        params = tuple(p for p in rest if isinstance(p, ast.Param))
        body = tuple(s for s in rest if s is not None and not isinstance(s, ast.Param))
        return ast.ComponentDecl(str(name), params, body, self._s(meta), self._s(name))

    def start(self, children):
        return tuple(children)


def _unescape(text: str) -> str:
    out = []
    i = 0
    while i < len(text):
        c = text[i]
        if c == "\\" and i + 1 < len(text):
            nxt = text[i + 1]
            out.append({"n": "\n", "t": "\t", '"': '"', "\\": "\\"}.get(nxt, nxt))
            i += 2
        else:
            out.append(c)
            i += 1
    return "".join(out)


PARSED_KEPT = 64  # modules parsed without error, kept by (file, text) in the process
PARSED_KEPT_CHARS = 2_000_000  # and their texts together at most this long (an AST is ~10x)


def parse(text: str, file: str, diags: Diagnostics) -> ast.Module | None:
    """Parse one file. On a syntax error, report it (E01xx) and return None. A byte-order mark
    at the start is not part of the script. Nesting deeper than MAX_NESTING is E0109, so no
    later pass recurses deeper than that. The AST is immutable, so a file parsed before with
    the same text gives the module it gave then (the standard components and every import
    of `hairc watch` and the language server parse once a process, not once a compile); the
    store is bounded (PARSED_KEPT modules, PARSED_KEPT_CHARS of text; a file over an eighth
    of that is not kept), the least recently used going first. A module of the standard
    library is kept on disk too (`_stored`): every process that compiles a style of
    components reads their AST instead of parsing them again."""
    key = (file, text)
    module = _PARSED.get(key)
    if module is None:
        stdlib = file.startswith("stdlib:")
        module = _stored(file, text) if stdlib else None
        if module is None:
            module = _parse(text, file, diags)
            if stdlib and module is not None:
                _store(file, text, module)
        if module is not None and len(text) <= PARSED_KEPT_CHARS // 8:
            _PARSED[key] = module
            global _parsed_chars
            _parsed_chars += len(text)
            while len(_PARSED) > PARSED_KEPT or _parsed_chars > PARSED_KEPT_CHARS:
                oldest = next(iter(_PARSED))
                _parsed_chars -= len(oldest[1])
                del _PARSED[oldest]
    else:
        _PARSED[key] = _PARSED.pop(key)  # the most recently used last
    return module


_PARSED: dict[tuple[str, str], ast.Module] = {}
_parsed_chars = 0  # the length of the texts in _PARSED, together

# The standard library's parsed modules on disk: cache_root()/parsed/DIGEST.pickle, the digest
# of the file's name and text and of the code that makes the AST (this module, ast.py, the
# spans' diagnostics.py and the grammar), so an edit of any of them parses anew. Only the
# standard library's modules: they are the same in every process (a user's script is edited,
# and parses in milliseconds). A missing, torn or foreign file is only slower; one that cannot
# be written is left.
STORED_KEPT = 128  # files kept on disk; the least recently written go first


def _stored_path(file: str, text: str) -> Path:
    from ..cachedir import cache_root

    h = hashlib.sha256(_code_digest().encode())
    h.update(file.encode("utf-8", "surrogatepass") + b"\0")
    h.update(text.encode("utf-8", "surrogatepass"))
    return cache_root() / "parsed" / f"{h.hexdigest()[:32]}.pickle"


@functools.cache
def _code_digest() -> str:
    h = hashlib.sha256()
    for part in (Path(__file__), Path(ast.__file__), Path(diagnostics.__file__)):
        h.update(part.read_bytes())
    h.update(resources.files("hairc.grammar").joinpath("hair.lark").read_bytes())
    return h.hexdigest()


def _stored(file: str, text: str) -> ast.Module | None:
    try:
        data = _stored_path(file, text).read_bytes()
        module = pickle.loads(data)
    except Exception:  # noqa: BLE001 - missing, torn or foreign: parse instead
        return None
    return module if isinstance(module, ast.Module) and module.file == file else None


def _store(file: str, text: str, module: ast.Module) -> None:
    path = _stored_path(file, text)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".pickle.tmp")
    except OSError:
        return
    try:
        with os.fdopen(fd, "wb") as f:
            pickle.dump(module, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
    except (OSError, pickle.PicklingError, RecursionError):
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        return
    with contextlib.suppress(OSError):
        mine = sorted(path.parent.glob("*.pickle"), key=lambda q: q.stat().st_mtime)
        for stale in mine[:-STORED_KEPT]:
            stale.unlink(missing_ok=True)


def _parse(text: str, file: str, diags: Diagnostics) -> ast.Module | None:
    if text.startswith("\ufeff"):
        text = text[1:]
    _comment_sink.clear()
    try:
        tree = _parser().parse(text)
    except UnexpectedInput as exc:
        _report_syntax_error(exc, text, file, diags)
        return None
    finally:
        comments = [ast.Comment(str(t), _span(file, t)) for t in _comment_sink]
        _comment_sink.clear()
    deep = _too_deep(tree)
    if deep is not None:
        diags.error(
            codes.NESTED_TOO_DEEPLY,
            f"nested more than {MAX_NESTING} levels deep (brackets, signs, operators or blocks)",
            _span(file, deep),
            "name the inner parts with `let` and use the names",
        )
        return None
    items = _ToAst(file).transform(tree)
    return ast.Module(file, items, tuple(comments))


def _too_deep(tree: Tree) -> object | None:
    """The meta of the first node nested deeper than MAX_NESTING (walked without recursion),
    or None."""
    stack: list[tuple[object, int]] = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        if not isinstance(node, Tree):
            continue
        if depth > MAX_NESTING:
            return node.meta
        stack.extend((child, depth + 1) for child in node.children)
    return None


def _describe(token_type: str, value: str = "") -> str:
    if token_type == "NAME" and value:
        return f"'{value}'" if value not in KEYWORDS else f"the keyword '{value}'"
    if token_type in ("NUMBER", "STRING", "COLOUR") and value:
        return f"{_TOKEN_NAMES[token_type][2:]} {value}"
    if token_type.startswith("__ANON") or token_type not in _TOKEN_NAMES:
        return f"'{value}'" if value else token_type.lower()
    return _TOKEN_NAMES[token_type]


def _expected(names: set[str]) -> str:
    human = []
    for n in sorted(names):
        if n in _TOKEN_NAMES:
            human.append(_TOKEN_NAMES[n])
        elif n.isupper() and n.lower() in KEYWORDS:
            human.append(f"'{n.lower()}'")
    human = sorted(set(human))
    if not human:
        return "something else"
    if len(human) == 1:
        return human[0]
    return ", ".join(human[:-1]) + " or " + human[-1]


def _open_brackets(text: str, upto: int) -> list[tuple[str, int]]:
    """The brackets still open at offset `upto`, ignoring strings and comments."""
    stack: list[tuple[str, int]] = []
    i = 0
    pairs = {")": "(", "]": "[", "}": "{"}
    while i < upto and i < len(text):
        c = text[i]
        if c == '"':
            j = i + 1
            while j < len(text) and text[j] not in '"\n':
                j += 2 if text[j] == "\\" else 1
            i = j + 1
            continue
        if text.startswith("//", i):
            j = text.find("\n", i)
            i = len(text) if j < 0 else j
            continue
        if text.startswith("/*", i):
            j = text.find("*/", i + 2)
            i = len(text) if j < 0 else j + 2
            continue
        if c in "([{":
            stack.append((c, i))
        elif c in ")]}" and stack and stack[-1][0] == pairs[c]:
            stack.pop()
        i += 1
    return stack


def _pos(text: str, offset: int) -> tuple[int, int]:
    line = text.count("\n", 0, offset) + 1
    col = offset - (text.rfind("\n", 0, offset) + 1) + 1
    return line, col


def _report_syntax_error(exc: UnexpectedInput, text: str, file: str, diags: Diagnostics) -> None:
    closing = {"(": "')'", "[": "']'", "{": "'}'"}
    if isinstance(exc, UnexpectedCharacters):
        ch = text[exc.pos_in_stream] if exc.pos_in_stream < len(text) else ""
        span = Span.point(file, exc.line, exc.column)
        if ch == '"':
            end = text.find("\n", exc.pos_in_stream)
            end = len(text) if end < 0 else end
            span = Span(
                file, exc.line, exc.column, exc.line, exc.column + (end - exc.pos_in_stream)
            )
            diags.error(
                codes.UNTERMINATED,
                "unterminated string: the closing '\"' is missing",
                span,
                'strings end on the line they start: "like this"',
            )
            return
        if text.startswith("/*", exc.pos_in_stream):
            diags.error(codes.UNTERMINATED, "unterminated comment: '*/' is missing", span, None)
            return
        if ch == "#":
            diags.error(
                codes.MALFORMED_LITERAL,
                "malformed colour: expected '#' and six hex digits",
                span,
                "write colours as #rrggbb, e.g. #3b2314; comments start with //",
            )
            return
        shown = repr(ch)[1:-1] if ch else "end of input"
        diags.error(
            codes.UNEXPECTED_CHARACTER,
            f"unexpected character '{shown}'",
            span,
            "comments start with //; names use letters, digits and '_'",
        )
        return
    if isinstance(exc, UnexpectedEOF) or (
        isinstance(exc, UnexpectedToken) and exc.token.type == "$END"
    ):
        stack = _open_brackets(text, len(text))
        if stack:
            bracket, offset = stack[-1]
            line, col = _pos(text, offset)
            diags.error(
                codes.UNBALANCED_BRACKET,
                f"unclosed '{bracket}': the file ends before its {closing[bracket]}",
                Span.point(file, line, col),
                f"add {closing[bracket]} to close the '{bracket}' opened here",
            )
            return
        line, col = _pos(text, max(0, len(text.rstrip()) - 1))
        diags.error(
            codes.UNEXPECTED_EOF,
            "unexpected end of file: the last statement is incomplete",
            Span.point(file, line, col),
            "finish the statement, e.g. `name = value`",
        )
        return
    assert isinstance(exc, UnexpectedToken)
    tok = exc.token
    expected = set(exc.expected)
    span = _span(file, tok)
    found = _describe(tok.type, str(tok))
    if tok.type == "NUMBER" and not _NUMBER.fullmatch(str(tok)):
        diags.error(
            codes.MALFORMED_LITERAL,
            f"malformed number {tok}",
            span,
            "write numbers like 2.5cm or 30deg",
        )
        return
    apart = _UNIT_APART.search(text, 0, tok.start_pos or 0) if tok.start_pos else None
    if apart is not None and "EQUAL" in expected:
        line, col = _pos(text, apart.start(1))
        unit = apart.group(1)
        diags.error(
            codes.UNEXPECTED_TOKEN,
            f"the unit '{unit}' stands apart from its number",
            Span(file, line, col, line, col + len(unit)),
            f"write the unit against the number, with no space: 10{unit}",
        )
        return
    if "EQUAL" in expected and ("LBRACE" in expected or "DOT" in expected):
        if tok.type == "COLON":
            hint = "settings use '=': write `name = value` (':' is for named arguments)"
        else:
            hint = "a setting reads `name = value`; a block reads `name { ... }`"
        diags.error(
            codes.EXPECTED_ASSIGNMENT,
            f"expected '=' or '{{' after the setting name, found {found}",
            span,
            hint,
        )
        return
    if "COMMA" in expected and tok.type in ("NAME", "NUMBER", "STRING", "COLOUR", "LPAR", "LSQB"):
        diags.error(
            codes.MISSING_COMMA,
            f"missing ',' before {found}",
            span,
            "separate arguments and list items with commas",
        )
        return
    if tok.type == "NAME" and str(tok) in KEYWORDS and "NAME" in expected:
        diags.error(
            codes.UNEXPECTED_TOKEN,
            f"the keyword '{tok}' cannot be used as a name",
            span,
            f"rename it, e.g. '{tok}_'",
        )
        return
    if tok.type in ("RPAR", "RSQB", "RBRACE"):
        stack = _open_brackets(text, tok.start_pos or 0)
        want = {"RPAR": "(", "RSQB": "[", "RBRACE": "{"}[tok.type]
        if not stack or stack[-1][0] != want:
            hint = f"this {found} has no matching '{want}'"
            if stack and stack[-1][0] in "([":
                hint = f"the '{stack[-1][0]}' still open needs {closing[stack[-1][0]]} first"
            diags.error(codes.UNBALANCED_BRACKET, f"unbalanced {found}", span, hint)
            return
    top_level = {"IMPORT", "LET", "STYLE"}
    if expected and expected <= top_level | {"$END"}:
        diags.error(
            codes.UNEXPECTED_TOKEN,
            f"unexpected {found} at the top level",
            span,
            "a file holds `import`, `let` and `style NAME { ... }` declarations",
        )
        return
    diags.error(
        codes.UNEXPECTED_TOKEN, f"unexpected {found}; expected {_expected(expected)}", span, None
    )
