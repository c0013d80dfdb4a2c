"""`whsumo schema`: the scenario file's JSON Schema (for editors) or its key table (the docs'
page), both generated from the knobs declared in whsumo.config."""

from __future__ import annotations

import argparse
import json

from whsumo.atomic import write_atomic
from whsumo.errors import InputError
from whsumo.schema import json_schema, key_table


def add_parser(sub) -> None:
    """Register `whsumo schema`."""
    parser = sub.add_parser(
        "schema",
        help="print the JSON Schema of scenario files (for editors), or the table of every key",
        description="Print (or write with -o) the JSON Schema of a scenario file, so an editor "
        "with a TOML language server checks keys, types and bounds as you type; with "
        "--markdown, the table of every key (docs/scenario-keys.md).",
    )
    parser.add_argument("-o", "--out", metavar="FILE", help="write to FILE instead of stdout")
    parser.add_argument(
        "--markdown", action="store_true", help="the key table (Markdown) instead of the schema"
    )
    parser.set_defaults(handler=_cmd_schema)


def _cmd_schema(args: argparse.Namespace) -> int:
    text = key_table() if args.markdown else json.dumps(json_schema(), indent=2) + "\n"
    if not args.out:
        print(text, end="")
        return 0
    try:
        write_atomic(args.out, text)
    except OSError as exc:
        raise InputError(args.out, "", f"cannot write: {exc.strerror or exc}") from None
    print(f"schema: {args.out}")
    return 0
