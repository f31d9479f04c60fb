"""The command-line reference as Markdown, rendered from the argparse parsers themselves (``build_parser``), so
the documentation site's page cannot drift from what ``elgen COMMAND --help`` accepts.

One section per subcommand in ``COMMANDS`` order: its usage line, its description, and a table of its
arguments (the name or flags with the metavar, the choices, the default, the help text). Nothing heavy is
imported: building the parsers loads only the subcommand modules' ``register`` functions.
"""
from __future__ import annotations

import argparse

from . import COMMANDS, build_parser

_WIDTH = 100


def _text(text: str) -> str:
    """Prose for Markdown: line breaks folded, angle brackets escaped (``<name>`` is not an HTML tag)."""
    return " ".join(str(text).split()).replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")


def _cell(text: str) -> str:
    """A Markdown table cell: as _text, pipes escaped."""
    return _text(text).replace("|", "\\|")


def _flags(action: argparse.Action) -> str:
    if not action.option_strings:                      # a positional argument
        return f"`{action.metavar or action.dest}`"
    takes_value = action.nargs != 0
    metavar = action.metavar or (action.dest.upper() if takes_value else None)
    if action.choices is not None and action.metavar is None and takes_value:
        metavar = "{" + ",".join(map(str, action.choices)) + "}"
    names = ", ".join(f"`{s} {metavar}`" if metavar else f"`{s}`" for s in action.option_strings)
    return names


def _default(action: argparse.Action) -> str:
    d = action.default
    if action.nargs == 0 or d is None or d is argparse.SUPPRESS or d == [] or isinstance(d, bool):
        return ""
    return f"`{d}`"


def _help(action: argparse.Action, parser: argparse.ArgumentParser) -> str:
    text = action.help or ""
    if "%(" in text:
        params = dict(vars(action), prog=parser.prog)
        params = {k: (v.__name__ if hasattr(v, "__name__") else v) for k, v in params.items()}
        text = text % params
    if action.choices is not None and action.option_strings == [] and not action.metavar:
        text = f"one of {', '.join(f'`{c}`' for c in action.choices)}: {text}"
    elif action.choices is not None and action.option_strings == []:
        text = f"{text} (one of {', '.join(f'`{c}`' for c in action.choices)})"
    return _cell(text)


def _usage(parser: argparse.ArgumentParser) -> str:
    formatter = argparse.HelpFormatter(parser.prog, width=_WIDTH)
    formatter.add_usage(parser.usage, parser._actions, parser._mutually_exclusive_groups, prefix="")
    return formatter.format_help().strip()


def _arguments(parser: argparse.ArgumentParser) -> list[argparse.Action]:
    return [a for a in parser._actions
            if not isinstance(a, (argparse._HelpAction, argparse._SubParsersAction)) and a.help != argparse.SUPPRESS]


def command_markdown(name: str, parser: argparse.ArgumentParser) -> str:
    """One subcommand's section: heading, usage, description, argument table."""
    lines = [f"## `elgen {name}`", "", "```text", _usage(parser), "```", ""]
    if parser.description:
        lines += [_text(parser.description), ""]
    rows = _arguments(parser)
    if rows:
        lines += ["| argument | default | meaning |", "|---|---|---|"]
        lines += [f"| {_flags(a)} | {_default(a)} | {_help(a, parser)} |" for a in rows]
        lines.append("")
    return "\n".join(lines)


def subcommands(parser: argparse.ArgumentParser | None = None) -> dict[str, argparse.ArgumentParser]:
    """The subcommand parsers of ``elgen`` by name, in ``COMMANDS`` order."""
    parser = parser or build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {name: sub.choices[name] for name in COMMANDS}


def cli_markdown() -> str:
    """The whole reference: the top-level usage, then every subcommand."""
    parser = build_parser()
    commands = subcommands(parser)
    lines = ["```text", _usage(parser), "```", "", _text(parser.description or ""), "",
             "| command | what it does |", "|---|---|"]
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    helps = {a.dest: a.help for a in sub._choices_actions}
    lines += [f"| [`{n}`](#elgen-{n}) | {_cell(helps.get(n, ''))} |" for n in commands]
    lines.append("")
    lines += [command_markdown(n, p) for n, p in commands.items()]
    return "\n".join(lines)
