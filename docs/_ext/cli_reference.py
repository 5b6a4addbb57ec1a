"""Sphinx directive ``beamgyro-cli``: the CLI reference, generated from the typer app.

One section per command (in the order of ``beamgyro --help``): its help text and a table of
its options (spellings, type, default, help). Nothing is written by hand, so the reference
cannot drift from the code.
"""

from __future__ import annotations

from docutils import nodes
from docutils.parsers.rst import Directive


def _commands():
    import typer

    from beamgyro.cli import app

    root = typer.main.get_command(app)

    def walk(group, prefix):
        ctx = None
        for name in group.list_commands(ctx):
            cmd = group.commands[name]
            if hasattr(cmd, "commands"):
                yield from walk(cmd, f"{prefix}{name} ")
            else:
                yield prefix + name, cmd

    return list(walk(root, ""))


def _text(value) -> str:
    return " ".join(str(value or "").split())


class CliReference(Directive):
    has_content = False

    def run(self):
        out = []
        for name, cmd in _commands():
            sec = nodes.section(ids=[nodes.make_id(f"cli-{name}")])
            sec += nodes.title(text=f"beamgyro {name}")
            for para in (cmd.help or "").strip().split("\n\n"):
                if para.strip():
                    sec += nodes.paragraph(text=_text(para))
            table = nodes.table()
            group = nodes.tgroup(cols=3)
            table += group
            for width in (30, 15, 55):
                group += nodes.colspec(colwidth=width)
            head = nodes.thead()
            row = nodes.row()
            for h in ("option", "default", "help"):
                row += nodes.entry("", nodes.paragraph(text=h))
            head += row
            group += head
            body = nodes.tbody()
            for p in cmd.params:
                if getattr(p, "hidden", False) or p.name == "help":
                    continue
                opts = ", ".join(list(p.opts) + list(getattr(p, "secondary_opts", [])))
                default = "" if p.required else _text(p.default)
                row = nodes.row()
                for cell in (opts if p.param_type_name == "option" else p.name.upper(),
                             default, _text(getattr(p, "help", ""))):
                    row += nodes.entry("", nodes.paragraph(text=cell))
                body += row
            group += body
            sec += table
            out.append(sec)
        return out


def setup(app):
    app.add_directive("beamgyro-cli", CliReference)
    return {"parallel_read_safe": True}
