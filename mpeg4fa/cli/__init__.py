"""The ``mpeg4fa`` command line: a click group whose sub-commands live in their own modules and are
imported only when used, so ``mpeg4fa --help`` stays instant.

Errors: any :class:`~mpeg4fa.errors.Mpeg4faError` becomes ``path:line:col: error: message`` on stderr and
exit status 2 (usage errors are 2 too); exit 1 is reserved for findings/warnings under ``--strict``.
"""

from __future__ import annotations

import importlib
import sys

import click

from .._version import __version__

#: command name -> ("module", "attribute", one-line help).  The one table of commands.
COMMANDS: dict[str, tuple[str, str, str]] = {
    "spec": ("mpeg4fa.cli.spec_cmd", "spec", "Look up the standard's tables (FAPs, feature points, ...)."),
    "info": ("mpeg4fa.cli.info_cmd", "info", "Summarise a scene (.wrl/.bt) or a FAP stream (.fap, .fba)."),
    "scene": ("mpeg4fa.cli.scene_cmd", "scene", "Scene tools (convert VRML <-> BT, BIFS-typed form)."),
    "fap": ("mpeg4fa.cli.fap_cmd", "fap", "FAP stream tools (convert)."),
    "decode": ("mpeg4fa.cli.decode_cmd", "decode", "Decode a FAP stream on a face model to meshes."),
    "formats": ("mpeg4fa.cli.export_cmd", "formats", "List the export formats."),
    "render": ("mpeg4fa.cli.render_cmd", "render", "Render a FAP stream to PNG or MP4 (headless)."),
    "sheet": ("mpeg4fa.cli.render_cmd", "sheet", "Contact sheet of every FAP at its extremes."),
    "validate": ("mpeg4fa.cli.validate_cmd", "validate", "Check a face model (and a stream) for problems."),
    "author": ("mpeg4fa.cli.author_cmd", "author", "Make FaceDefTables for a mesh with feature points."),
    "simplify": ("mpeg4fa.cli.author_cmd", "simplify", "Decimate a face model, keeping its tables valid."),
    "lipsync": ("mpeg4fa.cli.speech_cmd", "lipsync", "Phoneme timings or speech audio -> low-level FAP stream."),
    "say": ("mpeg4fa.cli.speech_cmd", "say", "Text -> speech + talking face video."),
    "quality": ("mpeg4fa.cli.speech_cmd", "quality", "Lip-sync quality measures of a FAP stream."),
    "prosody": ("mpeg4fa.cli.prosody_cmd", "prosody", "Visual prosody: head nods, brows, blinks from speech."),
    "import": ("mpeg4fa.cli.import_cmd", "import_", "Import CANDIDE-3, Xface or OBJ+landmark face models."),
    "conformance": ("mpeg4fa.cli.conformance_cmd", "conformance", "Run the conformance suite."),
    "demo": ("mpeg4fa.cli.demo_cmd", "demo", "Run the whole pipeline on the default model."),
    "retarget": ("mpeg4fa.cli.retarget_cmd", "retarget", "FAP streams <-> ARKit, Oculus visemes, Rhubarb cues."),
    "web": ("mpeg4fa.cli.web_cmd", "web", "A web page that plays a FAP stream on the face with its sound."),
    "pfap": ("mpeg4fa.cli.pfap_cmd", "pfap", "Stream phonemes and FAPs over RTP (PFAP): send and receive."),
    "serve": ("mpeg4fa.cli.serve_cmd", "serve", "Live server: stream FAP frames and speech to web pages."),
    "batch": ("mpeg4fa.cli.batch_cmd", "batch", "Run decode/render/quality/convert/validate/retarget over a corpus."),
    "bench": ("mpeg4fa.cli.bench_cmd", "bench", "Which decode backend runs on this machine, and why (measured)."),
}


class LazyGroup(click.Group):
    """A group that imports a command's module only when that command runs or shows its help."""

    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(set(COMMANDS) | set(self.commands))

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name in self.commands:
            return self.commands[name]
        entry = COMMANDS.get(name)
        if entry is None:
            return None
        module_name, attr, help_text = entry
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:
            if exc.name and exc.name.startswith("mpeg4fa"):
                return _unavailable(name, help_text)
            raise
        return getattr(module, attr)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        rows = [(name, COMMANDS[name][2]) for name in self.list_commands(ctx) if name in COMMANDS]
        with formatter.section("Commands"):
            formatter.write_dl(rows)


def _unavailable(name: str, help_text: str) -> click.Command:
    @click.command(name=name, help=help_text + " (not available in this build)",
                   context_settings={"ignore_unknown_options": True})
    @click.argument("args", nargs=-1, type=click.UNPROCESSED)
    def cmd(args: tuple[str, ...]) -> None:
        raise click.UsageError(f"'{name}' is not available in this build")

    return cmd


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="mpeg4fa")
def cli() -> None:
    """mpeg4fa: MPEG-4 facial animation — face scenes, FAP streams, FaceDefTables decoding, lip sync,
    export and rendering."""


def report_error(exc: BaseException) -> None:
    """Print an mpeg4fa error as ``location: error: message`` (plus caret snippet) on stderr."""
    from ..errors import Mpeg4faError, ParseError

    if isinstance(exc, ParseError):
        text = str(exc)
        loc = exc.location()
        if text.startswith(loc + ": "):
            text = f"{loc}: error: {text[len(loc) + 2:]}"
        click.echo(text, err=True)
    elif isinstance(exc, Mpeg4faError):
        loc, message = exc.split()
        click.echo(f"{loc}: error: {message}" if loc else f"error: {message}", err=True)
    else:  # pragma: no cover
        raise exc


def main(argv: list[str] | None = None) -> int:
    """Console-script entry point: returns the exit status."""
    from ..errors import Mpeg4faError

    try:
        rv = cli.main(args=argv, prog_name="mpeg4fa", standalone_mode=False)
    except click.exceptions.Exit as exc:
        return int(exc.exit_code)
    except click.Abort:
        click.echo("aborted", err=True)
        return 2
    except click.UsageError as exc:  # one line, like every other error: "mpeg4fa CMD: error: ..."
        where = exc.ctx.command_path if exc.ctx is not None else "mpeg4fa"
        hint = f" (see '{where} --help')" if exc.ctx is not None else ""
        click.echo(f"{where}: error: {exc.format_message()}{hint}", err=True)
        return 2
    except click.ClickException as exc:
        click.echo(f"error: {exc.format_message()}", err=True)
        return 2
    except Mpeg4faError as exc:
        report_error(exc)
        return 2
    except MemoryError:  # a last resort: the readers refuse what exceeds Limits.memory_budget first (#29)
        click.echo("error: out of memory: the input needs more memory than is available (lower "
                   "MPEG4FA_MEMORY_BUDGET to have it refused early with the numbers)", err=True)
        return 2
    except BrokenPipeError:  # pragma: no cover
        return 0
    except OSError as exc:  # a failed read or write the command did not wrap: still one positioned line
        where = exc.filename if exc.filename is not None else ""
        reason = exc.strerror or str(exc)
        click.echo(f"{where}: error: {reason}" if where else f"error: {reason}", err=True)
        return 2
    return int(rv or 0)


def run() -> None:  # pragma: no cover
    sys.exit(main())
