"""Every error hairc reports, one table: a stable code, a name for the code that raises it, a
title, and an explanation (the docs and `hairc explain` print it). A code never changes meaning;
retired codes are not reused. The passes use these constants, never the literal strings.

E01xx syntax, E02xx names and modules, E03xx types and units, E04xx calls and arguments,
E05xx settings and values, E06xx the command line's --set, E07xx IR files, E08xx batch specs,
E9xxx failures of the runtime (input files, budgets, output files). Retired: E9000 (a generic
runtime failure that nothing raised)."""

from __future__ import annotations


class Code(str):
    """A diagnostic code: the string "E0201" itself, with its name, title and explanation."""

    name: str
    title: str
    explanation: str

    def __new__(cls, code: str, name: str, title: str, explanation: str) -> Code:
        obj = super().__new__(cls, code)
        obj.name = name
        obj.title = title
        obj.explanation = explanation
        return obj

    def __reduce__(self) -> tuple:  # pickles as the table's entry (Dask workers, pools)
        return (by_code, (str(self),))


CODES: dict[str, Code] = {}


def by_code(code: str) -> Code:
    """The table's entry for "E0201" (what a pickled Code reads back as)."""
    return CODES[code]


def _code(code: str, name: str, title: str, explanation: str) -> Code:
    if code in CODES:
        raise ValueError(f"code {code} defined twice")
    CODES[code] = c = Code(code, name, title, " ".join(explanation.split()))
    return c


# ---------------------------------------------------------------- E01xx syntax
UNEXPECTED_CHARACTER = _code(
    "E0101",
    "UNEXPECTED_CHARACTER",
    "unexpected character",
    """
    A character that no token of the language starts with, such as `$` or a full-width digit.""",
)
UNEXPECTED_TOKEN = _code(
    "E0102",
    "UNEXPECTED_TOKEN",
    "unexpected token",
    """
    A token where the grammar allows none of its kind: a value where a statement should start,
    an operator with nothing before it.""",
)
UNTERMINATED = _code(
    "E0103",
    "UNTERMINATED",
    "unterminated string or comment",
    """
    A string `"...` or a block comment `/* ...` runs to the end of the file.""",
)
UNBALANCED_BRACKET = _code(
    "E0104",
    "UNBALANCED_BRACKET",
    "unclosed or unbalanced bracket",
    """
    A `(`, `[` or `{` without its closing partner, or a closing bracket that closes nothing.""",
)
EXPECTED_ASSIGNMENT = _code(
    "E0105",
    "EXPECTED_ASSIGNMENT",
    "expected '=' or '{' after a setting name",
    """
    A setting is written `name = value` or `name { ... }`.""",
)
MISSING_COMMA = _code(
    "E0106",
    "MISSING_COMMA",
    "missing ','",
    """
    Two arguments, list items or vector components without a comma between them.""",
)
UNEXPECTED_EOF = _code(
    "E0107",
    "UNEXPECTED_EOF",
    "unexpected end of file",
    """
    The file ends in the middle of a statement, usually an unclosed block.""",
)
MALFORMED_LITERAL = _code(
    "E0108",
    "MALFORMED_LITERAL",
    "malformed number or colour",
    """
    A number too large to represent, or a colour that is not `#` and six hex digits.""",
)
NESTED_TOO_DEEPLY = _code(
    "E0109",
    "NESTED_TOO_DEEPLY",
    "nested too deeply",
    """
    Brackets, signs, operators or blocks nested deeper than the nesting limit (100 levels).
    Name the inner parts with `let` and use the names.""",
)

# ---------------------------------------------------------------- E02xx names and modules
UNKNOWN_NAME = _code(
    "E0201",
    "UNKNOWN_NAME",
    "unknown name",
    """
    A name that no `let`, import or choice of the setting defines here. Lets are defined with
    `let NAME = ...`; `alias.NAME` reads a let of an imported module.""",
)
UNREADABLE_SCRIPT = _code(
    "E0202",
    "UNREADABLE_SCRIPT",
    "cannot read a script",
    """
    A script or an imported file that does not exist, cannot be read or is not UTF-8 text.
    Imports are relative to the importing file.""",
)
IMPORT_CYCLE = _code(
    "E0203",
    "IMPORT_CYCLE",
    "import cycle",
    """
    Files that import each other in a circle. Move what both need into a third file.""",
)
DEFINED_TWICE = _code(
    "E0204",
    "DEFINED_TWICE",
    "defined twice",
    """
    Two lets, styles, imports, regions or fields of one name in the same scope.""",
)
EXTENDS_NON_STYLE = _code(
    "E0205",
    "EXTENDS_NON_STYLE",
    "extends something that is no style",
    """
    `style a extends b` needs `b` to be a style of this file or `alias.NAME` of an import.""",
)
NO_SUCH_STYLE = _code(
    "E0206",
    "NO_SUCH_STYLE",
    "no such style in the file",
    """
    `--style NAME` names a style the file does not declare, or the file declares no style.""",
)
IMPORT_LIMIT = _code(
    "E0207",
    "IMPORT_LIMIT",
    "import limit exceeded",
    """
    More modules than the import limit load for one script.""",
)
UNKNOWN_STDLIB_STYLE = _code(
    "E0208",
    "UNKNOWN_STDLIB_STYLE",
    "unknown standard-library style",
    """
    `stdlib:NAME` names no style of the standard library; `hairc styles` lists them.""",
)
SCRIPT_TOO_LARGE = _code(
    "E0209",
    "SCRIPT_TOO_LARGE",
    "script too large",
    """
    A script over the size limit for one file. Split it into modules.""",
)
EXTENDS_CYCLE = _code(
    "E0210",
    "EXTENDS_CYCLE",
    "styles extend each other in a cycle",
    """
    A chain of `extends` that comes back to where it started.""",
)
RECURSIVE_LET = _code(
    "E0211",
    "RECURSIVE_LET",
    "a let defined in terms of itself",
    """
    A let whose value refers to itself, directly or through other lets.""",
)
RANDOM_SEED = _code(
    "E0212",
    "RANDOM_SEED",
    "a random seed",
    """
    The seed drives every random draw, so it cannot itself be drawn with `uniform` or
    `normal`.""",
)

UNKNOWN_COMPONENT = _code(
    "E0213",
    "UNKNOWN_COMPONENT",
    "`use` names no component",
    """
    `use NAME(...)` needs `NAME` to be a component of this file (`component NAME(...) { ... }`),
    `alias.NAME` a component of an import, or a component of the standard library
    (`hairc explain components` lists them).""",
)
COMPONENT_CYCLE = _code(
    "E0214",
    "COMPONENT_CYCLE",
    "components use each other in a cycle",
    """
    A component that uses itself, directly or through other components, would expand forever;
    so would components nested deeper than the nesting limit.""",
)
UNKNOWN_TYPE = _code(
    "E0215",
    "UNKNOWN_TYPE",
    "unknown parameter type",
    """
    A component parameter's type is one of: number, length, angle, point, direction, vector,
    colour, string, bool, transform, falloff, field, list, name, any.""",
)

# ---------------------------------------------------------------- E03xx types and units
MISMATCHED_UNITS = _code(
    "E0301",
    "MISMATCHED_UNITS",
    "mismatched units in + or -",
    """
    Both sides of `+` and `-` need the same kind of quantity: lengths with lengths, angles with
    angles. A plain 0 fits any kind.""",
)
UNKNOWN_UNIT = _code(
    "E0302",
    "UNKNOWN_UNIT",
    "unknown unit",
    """
    A unit other than um, mm, cm, m, deg, rad and %.""",
)
WRONG_TYPE = _code(
    "E0303",
    "WRONG_TYPE",
    "wrong type",
    """
    A value of the wrong kind for its place: a string where a number belongs, a list where a
    vector belongs.""",
)
WRONG_UNIT = _code(
    "E0304",
    "WRONG_UNIT",
    "wrong unit",
    """
    A number of the wrong dimension for its parameter, such as a length where an angle
    belongs, or a plain number where a length belongs.""",
)
DIVISION_BY_ZERO = _code(
    "E0305",
    "DIVISION_BY_ZERO",
    "division by zero",
    """
    The right side of `/` is zero.""",
)
UNDEFINED_OPERATION = _code(
    "E0306",
    "UNDEFINED_OPERATION",
    "operation not defined for these values",
    """
    An operator applied to values it does not combine, such as adding a string to a number.""",
)
OUT_OF_RANGE_RESULT = _code(
    "E0307",
    "OUT_OF_RANGE_RESULT",
    "result out of range (sqrt of a negative, overflow)",
    """
    Arithmetic whose result is not a finite real number.""",
)

# ---------------------------------------------------------------- E04xx calls and arguments
UNKNOWN_FUNCTION = _code(
    "E0401",
    "UNKNOWN_FUNCTION",
    "unknown function",
    """
    A call of a name that is no built-in function or constructor.""",
)
UNKNOWN_ARGUMENT = _code(
    "E0402",
    "UNKNOWN_ARGUMENT",
    "unknown argument",
    """
    A named argument the function or constructor does not take.""",
)
MISSING_ARGUMENT = _code(
    "E0403",
    "MISSING_ARGUMENT",
    "missing argument",
    """
    A required argument or setting that was not given.""",
)
DUPLICATE_ARGUMENT = _code(
    "E0404",
    "DUPLICATE_ARGUMENT",
    "argument given twice",
    """
    One argument given twice, by name or by position and by name.""",
)
TOO_MANY_POSITIONAL = _code(
    "E0405",
    "TOO_MANY_POSITIONAL",
    "too many positional arguments",
    """
    More arguments without names than the call takes; name them.""",
)
POSITIONAL_AFTER_NAMED = _code(
    "E0406",
    "POSITIONAL_AFTER_NAMED",
    "positional argument after named ones",
    """
    Positional arguments come first, then the named ones.""",
)

# ---------------------------------------------------------------- E05xx settings and values
UNKNOWN_SETTING = _code(
    "E0501",
    "UNKNOWN_SETTING",
    "unknown setting",
    """
    A setting that the style or its block does not have.""",
)
SETTING_TWICE = _code(
    "E0502",
    "SETTING_TWICE",
    "setting assigned twice",
    """
    One setting assigned twice in one style body. A derived style may override its base's.""",
)
VALUE_OUT_OF_RANGE = _code(
    "E0503",
    "VALUE_OUT_OF_RANGE",
    "value out of range",
    """
    A value outside the range its parameter allows, a zero vector where a direction belongs, or
    parameters that contradict each other (r0 >= r1).""",
)
UNKNOWN_REGION = _code(
    "E0504",
    "UNKNOWN_REGION",
    "unknown region in a domain",
    """
    A primitive's `domain` names a region the style does not declare.""",
)
INVALID_CHOICE = _code(
    "E0505",
    "INVALID_CHOICE",
    "not one of the allowed choices",
    """
    A bare name that is none of the choices of its setting (a camera preset, a sampling).""",
)
BUDGET_EXCEEDED = _code(
    "E0506",
    "BUDGET_EXCEEDED",
    "budget exceeded (hairs, steps, image size, primitives, repeat)",
    """
    A value over a limit that keeps one job within memory and time; the message names the
    limit.""",
)
EXCLUSIVE_ARGUMENTS = _code(
    "E0507",
    "EXCLUSIVE_ARGUMENTS",
    "arguments that exclude each other",
    """
    Two arguments of which a call takes one, such as `point:` and `offset:` of a plane.""",
)
NOT_ALLOWED_IN_REPEAT = _code(
    "E0508",
    "NOT_ALLOWED_IN_REPEAT",
    "statement not allowed inside repeat",
    """
    Only `field`, `let` and nested `repeat` statements may appear inside `repeat`.""",
)
FILE_NOT_FOUND = _code(
    "E0510",
    "FILE_NOT_FOUND",
    "file not found",
    """
    A mesh or strand file that the script names does not exist. Paths are relative to the
    script that names them.""",
)
UNSUPPORTED_FORMAT = _code(
    "E0511",
    "UNSUPPORTED_FORMAT",
    "file format not supported",
    """
    A file whose format hairc cannot tell from its extension, or does not read for its use.""",
)

# ---------------------------------------------------------------- E06xx --set
MALFORMED_SET = _code(
    "E0601",
    "MALFORMED_SET",
    "malformed --set",
    """
    `--set` takes `PATH=VALUE`, such as `--set render.camera=front`.""",
)
SET_INDEX_OUT_OF_RANGE = _code(
    "E0602",
    "SET_INDEX_OUT_OF_RANGE",
    "--set path into a list out of range",
    """
    A `--set` path indexes a list of repeated primitives past its end, or replaces a whole
    item.""",
)

# ---------------------------------------------------------------- E07xx IR files
NOT_IR_JSON = _code(
    "E0701",
    "NOT_IR_JSON",
    "not an IR file",
    """
    A file read as hairc IR that is not JSON of an object.""",
)
IR_VERSION_MISMATCH = _code(
    "E0702",
    "IR_VERSION_MISMATCH",
    "IR of another version",
    """
    An IR file written by a hairc whose IR has another version. Compile the script again with
    this hairc.""",
)
INVALID_IR = _code(
    "E0703",
    "INVALID_IR",
    "invalid IR",
    """
    An IR file with a missing, unknown or ill-typed field, an unknown kind, or a value outside
    its range; the message gives the path of the value in the JSON.""",
)

# ---------------------------------------------------------------- E08xx batch specs
BATCH_SYNTAX = _code(
    "E0801",
    "BATCH_SYNTAX",
    "malformed line in a batch spec",
    """
    A line of a `hairc batch` spec that is none of `KEY = VALUE`, `set PATH = VALUE` and
    `PATH ~ DISTRIBUTION(ARGUMENTS)`, or whose brackets or quotes do not close
    (docs/BATCH.md).""",
)
BATCH_ENTRY = _code(
    "E0802",
    "BATCH_ENTRY",
    "unknown, repeated or missing entry in a batch spec",
    """
    A batch spec takes `style`, `count`, `seed`, `strands`, `renders`, `thumbnail`, `set`
    lines and drawn settings, each once; `style` and `count` are required; a setting is set or
    drawn once, and an item's `seed` is derived from the spec's, never drawn.""",
)
BATCH_DISTRIBUTION = _code(
    "E0803",
    "BATCH_DISTRIBUTION",
    "invalid distribution in a batch spec",
    """
    A drawn setting takes `uniform(LO, HI)`, `normal(MEAN, SD)`, `randint(LO, HI)` (whole
    numbers, both included) or `choice(A, B, ...)`; numbers carry one unit of the language
    (mm, cm, m, um, deg, rad, %) or none, the same in both arguments, with LO <= HI and
    SD >= 0.""",
)
BATCH_VALUE = _code(
    "E0804",
    "BATCH_VALUE",
    "invalid value in a batch spec",
    """
    A count or seed that is not a whole number in its range, a strand format or camera that
    hairc does not know, a thumbnail size outside its range, a base style that cannot be read,
    or more entries than a spec's limits allow; the message names the limit.""",
)
BATCH_FOLDER = _code(
    "E0805",
    "BATCH_FOLDER",
    "the output folder holds another dataset",
    """
    `hairc batch SPEC -o DIR` resumes a dataset only from the spec that made it: DIR holds a
    dataset of another spec (or of base styles that changed since), or files that are not a
    hairc dataset (use another folder, or `--force` to rebuild the items that differ), or
    another `hairc batch` is building it right now.""",
)

# ---------------------------------------------------------------- E9xxx runtime
INPUT_FAILURE = _code(
    "E9001",
    "INPUT_FAILURE",
    "an input file cannot be used",
    """
    A mesh, strand or image file that is missing, unreadable or malformed, or a head mesh
    without a scalp to grow hair on.""",
)
RESOURCE_LIMIT = _code(
    "E9002",
    "RESOURCE_LIMIT",
    "a resource limit",
    """
    A job that would exceed a named limit of memory, vertices or image size; the message names
    the limit and the hint how to stay within it.""",
)
OUTPUT_FAILURE = _code(
    "E9003",
    "OUTPUT_FAILURE",
    "an output file cannot be written",
    """
    An output whose folder does not exist or cannot be written, or whose format hairc cannot
    tell.""",
)
MISSING_DEPENDENCY = _code(
    "E9004",
    "MISSING_DEPENDENCY",
    "an optional part of hairc is not installed",
    """
    A command that needs an optional extra that is not installed or does not load here, such
    as `hairc render --engine mitsuba` without Mitsuba 3; the message names the extra to
    install (`pip install 'hairc[mitsuba]'`).""",
)
