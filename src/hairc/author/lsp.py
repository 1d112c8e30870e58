"""placeholder"""


def add_parser(sub, add_compile_options) -> None:
    sub.add_parser("lsp", help="(in progress)")


def run(opts) -> int:
    return 2
