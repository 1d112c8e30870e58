"""`hairc lsp`: a language server for `.hair` scripts over stdio (pygls, LSP 3.17).

- Diagnostics as you type: each open buffer is compiled as `hairc check` compiles a file
  (every style; imports read relative to the document's path, from disk), and its
  diagnostics are published with the same codes, ranges and hints (a hint is the message's
  second line; a note is related information). A diagnostic in an imported file is shown at
  the import that reaches it.
- Hover: the documentation of a primitive, falloff or other constructor and its parameters, a
  setting, a function, a component, a let, a landmark, and of the error code under the cursor
  or of the diagnostics there (`language.hover`).
- Completion of settings, parameters, constructors, functions, components, lets, imports'
  members, landmarks and a setting's choices (`language.complete`).
- Go to definition of imports, lets, styles and components (`language.definition`).
- Formatting through `hairc fmt` (`compiler.fmt`).
Positions are converted between the client's UTF-16 columns and Python's."""

from __future__ import annotations

import argparse
import logging
import sys

from hairc.cli import EXIT_OK  # the exit codes of every command


def add_parser(sub, add_compile_options) -> None:
    p = sub.add_parser(
        "lsp",
        help="a language server for .hair scripts over stdio (for editors)",
        description="Speak the Language Server Protocol on standard input and output: "
        "diagnostics as you type, hover documentation, completion, go to definition and "
        "formatting. Editors start it; editors/vscode holds a VS Code extension.",
    )
    p.add_argument(
        "--stdio", action="store_true", help="accepted for editors; stdio is the default"
    )


def run(opts: argparse.Namespace) -> int:
    try:
        server = make_server()
    except ImportError as exc:
        from ..codes import MISSING_DEPENDENCY

        sys.stderr.write(
            f"error: hairc lsp needs pygls and lsprotocol ({exc}): pip install pygls  "
            f"[{MISSING_DEPENDENCY}]\n"
        )
        return 3
    logging.basicConfig(level=logging.WARNING, stream=sys.stderr)
    server.start_io()
    return EXIT_OK


def make_server():
    from lsprotocol import types as lsp

    from .. import __version__
    from . import language

    try:
        from pygls.lsp.server import LanguageServer  # pygls >= 2
    except ImportError:  # pragma: no cover - pygls 1.x
        from pygls.server import LanguageServer  # type: ignore[no-redef]

    server = LanguageServer(
        "hairc", __version__, text_document_sync_kind=lsp.TextDocumentSyncKind.Full
    )
    found_by_uri: dict[str, list] = {}

    def doc_of(uri: str):
        doc = server.workspace.get_text_document(uri)
        return doc, doc.source, doc.path

    def lines_of(text: str) -> list[str]:
        return text.split("\n")

    def encoding() -> str:
        """The position encoding agreed with the client (UTF-16 unless it chose another)."""
        chosen = getattr(server.workspace, "position_encoding", None) or "utf-16"
        return str(getattr(chosen, "value", chosen))

    def position(text: str, line: int, col: int) -> lsp.Position:
        lines = lines_of(text)
        row = lines[line] if 0 <= line < len(lines) else ""
        return lsp.Position(line=line, character=language.utf16_col(row, col, encoding()))

    def rng(text: str, r: tuple[int, int, int, int]) -> lsp.Range:
        return lsp.Range(start=position(text, r[0], r[1]), end=position(text, r[2], r[3]))

    def from_client(text: str, pos: lsp.Position) -> tuple[int, int]:
        lines = lines_of(text)
        row = lines[pos.line] if 0 <= pos.line < len(lines) else ""
        return pos.line, language.python_col(row, pos.character, encoding())

    def file_text(path: str) -> str:
        try:
            with open(path, encoding="utf-8") as f:
                return f.read()
        except (OSError, UnicodeDecodeError):
            return ""

    def import_range(text: str, path: str) -> tuple[int, int, int, int]:
        """Where a diagnostic of an imported file is shown: the first import."""
        for i, row in enumerate(lines_of(text)):
            if row.lstrip().startswith("import"):
                return i, len(row) - len(row.lstrip()), i, len(row)
        return 0, 0, 0, 0

    def publish(uri: str) -> None:
        import os

        from lsprotocol.types import DiagnosticRelatedInformation, Location
        from pygls.uris import from_fs_path

        doc, text, path = doc_of(uri)
        try:
            found = language.diagnostics(text, path)
        except Exception:  # noqa: BLE001 - a compiler bug must not stop the server
            logging.getLogger("hairc.lsp").exception("compiling %s failed", path)
            found = []
        found_by_uri[uri] = found
        here = os.path.abspath(path)
        out = []
        for f in found:
            d = f.diagnostic
            message = d.message + (f"\nhint: {d.hint}" if d.hint else "")
            if f.file == here:
                where = rng(text, f.range)
            else:
                where = rng(text, import_range(text, path))
                s = d.span
                shown = (
                    os.path.relpath(f.file, os.path.dirname(here))
                    if os.path.isabs(f.file)
                    else f.file
                )
                message = f"{shown}:{s.line}:{s.col}: {message}"
            related = []
            for span, note in d.notes:
                note_file = language._file_of(span.file)  # noqa: SLF001 - the same mapping
                note_text = text if note_file == here else file_text(note_file)
                note_uri = uri if note_file == here else from_fs_path(note_file)
                if note_uri:
                    related.append(
                        DiagnosticRelatedInformation(
                            Location(note_uri, rng(note_text, language.span_range(span))), note
                        )
                    )
            out.append(
                lsp.Diagnostic(
                    range=where,
                    message=message,
                    severity=lsp.DiagnosticSeverity.Error,
                    code=str(d.code),
                    source="hairc",
                    related_information=related or None,
                )
            )
        server.text_document_publish_diagnostics(
            lsp.PublishDiagnosticsParams(uri=uri, diagnostics=out, version=doc.version)
        )

    @server.feature(lsp.TEXT_DOCUMENT_DID_OPEN)
    def did_open(params: lsp.DidOpenTextDocumentParams) -> None:
        publish(params.text_document.uri)

    @server.feature(lsp.TEXT_DOCUMENT_DID_CHANGE)
    def did_change(params: lsp.DidChangeTextDocumentParams) -> None:
        publish(params.text_document.uri)

    @server.feature(lsp.TEXT_DOCUMENT_DID_SAVE)
    def did_save(params: lsp.DidSaveTextDocumentParams) -> None:
        publish(params.text_document.uri)

    @server.feature(lsp.TEXT_DOCUMENT_DID_CLOSE)
    def did_close(params: lsp.DidCloseTextDocumentParams) -> None:
        found_by_uri.pop(params.text_document.uri, None)
        server.text_document_publish_diagnostics(
            lsp.PublishDiagnosticsParams(uri=params.text_document.uri, diagnostics=[])
        )

    @server.feature(lsp.TEXT_DOCUMENT_HOVER)
    def hover(params: lsp.HoverParams) -> lsp.Hover | None:
        _, text, path = doc_of(params.text_document.uri)
        line, col = from_client(text, params.position)
        got = language.hover(text, path, line, col, found_by_uri.get(params.text_document.uri))
        if got is None:
            return None
        doc, where = got
        return lsp.Hover(
            contents=lsp.MarkupContent(kind=lsp.MarkupKind.Markdown, value=doc),
            range=rng(text, where) if where else None,
        )

    kinds = {
        "setting": lsp.CompletionItemKind.Property,
        "parameter": lsp.CompletionItemKind.Field,
        "constructor": lsp.CompletionItemKind.Constructor,
        "function": lsp.CompletionItemKind.Function,
        "keyword": lsp.CompletionItemKind.Keyword,
        "let": lsp.CompletionItemKind.Variable,
        "component": lsp.CompletionItemKind.Module,
        "module": lsp.CompletionItemKind.Module,
        "style": lsp.CompletionItemKind.Class,
        "landmark": lsp.CompletionItemKind.Constant,
        "value": lsp.CompletionItemKind.EnumMember,
    }

    @server.feature(
        lsp.TEXT_DOCUMENT_COMPLETION,
        lsp.CompletionOptions(trigger_characters=[".", "(", ","]),
    )
    def completion(params: lsp.CompletionParams) -> lsp.CompletionList:
        _, text, path = doc_of(params.text_document.uri)
        line, col = from_client(text, params.position)
        items = []
        seen = set()
        for it in language.complete(text, path, line, col):
            if it.label in seen:
                continue
            seen.add(it.label)
            items.append(
                lsp.CompletionItem(
                    label=it.label,
                    kind=kinds.get(it.kind, lsp.CompletionItemKind.Text),
                    detail=it.detail or None,
                    insert_text=it.insert,
                )
            )
        return lsp.CompletionList(is_incomplete=False, items=items)

    @server.feature(lsp.TEXT_DOCUMENT_DEFINITION)
    def definition(params: lsp.DefinitionParams) -> lsp.Location | None:
        from pygls.uris import from_fs_path

        _, text, path = doc_of(params.text_document.uri)
        line, col = from_client(text, params.position)
        got = language.definition(text, path, line, col)
        if got is None:
            return None
        target, span = got
        target_text = text if target == path else file_text(target)
        uri = params.text_document.uri if target == path else from_fs_path(target)
        if uri is None:
            return None
        return lsp.Location(uri=uri, range=rng(target_text, language.span_range(span)))

    @server.feature(lsp.TEXT_DOCUMENT_FORMATTING)
    def formatting(params: lsp.DocumentFormattingParams) -> list[lsp.TextEdit] | None:
        _, text, path = doc_of(params.text_document.uri)
        out = language.format_text(text, path)
        if out is None or out == text:
            return [] if out is not None else None
        lines = lines_of(text)
        end = lsp.Position(line=len(lines), character=0)
        whole = lsp.Range(start=lsp.Position(line=0, character=0), end=end)
        return [lsp.TextEdit(range=whole, new_text=out)]

    return server
