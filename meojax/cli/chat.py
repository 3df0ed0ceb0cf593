"""`meojax chat`: edit a motion by conversation in the terminal.

A line is an instruction ("kick higher"); lines starting with ':' are commands (`:help`). Each
result joins the session's undo stack motion_0 ... motion_N; with --session DIR every step is saved
as it finishes, and running chat again on the same DIR resumes it.
"""

from __future__ import annotations

import shlex
from pathlib import Path

from ..errors import MeojaxError
from ..translate.base import DeclinedRequest

HELP = """commands:
  :list                 the motions of the session and how each was made
  :show NAME            what a motion is (frames, moments) and the program that made it
  :program              the last program
  :run                  type a program by hand, ending with its `save` line
  :undo                 go back to the motion before the last edit
  :goto NAME            go back to any motion of the session
  :render NAME OUT      draw a motion (.gif / .mp4), beside the one it came from
  :export NAME OUT      write a motion (.bvh / .npz)
  :quit                 leave (a --session directory keeps everything)
anything else is an instruction, e.g. "kick higher" or "after you kick, guard your face"."""


def make_translator(llm: str):
    from ..translate import AnthropicTranslator, OfflineTranslator

    if llm == "offline":
        return OfflineTranslator()
    if llm == "anthropic":
        return AnthropicTranslator()
    raise MeojaxError(f"unknown --llm {llm!r}: use offline or anthropic")


def open_session(source: str | None, context: str, directory: str | None, translator, load):
    from ..session import INDEX, Session

    if directory and (Path(directory) / INDEX).exists():
        s = Session.open(directory, translator=translator)
        print(f"resumed {directory}: {', '.join(s.names)}")
        return s
    if source is None:
        raise MeojaxError("give a motion to start from (or a --session directory that holds one)")
    return Session(load(source), context=context, translator=translator, directory=directory, source=source)


def _describe(result) -> str:
    frames = ", ".join(map(str, result.keyframes[:8])) + (" ..." if len(result.keyframes) > 8 else "")
    return f"{result.saved} <- {result.loaded}" + (f" (keyframes {frames})" if result.keyframes else "") + f", {result.seconds['total']:.1f} s"


def chat(session, read=input, write=print) -> None:
    """The conversation loop; `read` and `write` are injectable for tests."""
    from ..translate import describe_motion

    write(f"session: {', '.join(session.names)}. Type an instruction, or :help.")
    last_program = None
    while True:
        try:
            line = read("> ").strip()
        except EOFError:
            write("")
            return
        if not line:
            continue
        try:
            if not line.startswith(":"):
                write("translating and editing ...")
                r = session.edit(line)
                last_program = r.program
                write(r.program.rstrip())
                write(_describe(r))
                continue
            cmd, *args = shlex.split(line[1:])
            if cmd in ("quit", "q", "exit"):
                return
            elif cmd == "help":
                write(HELP)
            elif cmd == "list":
                for turn in session.history:
                    write(f"  {turn.saved} <- {turn.loaded}: {turn.instruction!r}")
                write(f"  names: {', '.join(session.names)}")
            elif cmd == "show":
                name = args[0] if args else session.latest
                write(describe_motion(session[name]))
                made = [t for t in session.history if t.saved == name]
                if made:
                    write(made[0].program.rstrip())
            elif cmd == "program":
                write(last_program.rstrip() if last_program else "no program has run yet")
            elif cmd == "run":
                write("type the program; it ends with its `save` line")
                lines = []
                while not (lines and lines[-1].strip().startswith("save")):
                    try:
                        lines.append(read(". "))
                    except EOFError:  # the input ended inside the program: nothing runs
                        write("")
                        write("error: the input ended before the program's `save` line; nothing ran")
                        return
                write("editing ...")
                r = session.run("\n".join(lines) + "\n")
                last_program = r.program
                write(_describe(r))
            elif cmd == "undo":
                write(_describe(session.undo()))
            elif cmd == "goto":
                write(_describe(session.goto(args[0])))
            elif cmd == "render":
                from ..render import render

                name, out = args[0], args[1]
                origin = next((t.loaded for t in session.history if t.saved == name), None)
                write(f"rendering {name} ...")
                render(session[name], out, compare=session[origin] if origin else None, labels=(name, origin or ""))
                write(f"wrote {out}")
            elif cmd == "export":
                session.export(args[0], args[1])
                write(f"wrote {args[1]}")
            else:
                write(f"unknown command :{cmd} (:help lists them)")
        except DeclinedRequest as e:  # an answer, not a failure: said as it is
            write(str(e))
        except (MeojaxError, KeyError, IndexError, ValueError) as e:
            message = f"no motion named {e}" if isinstance(e, KeyError) else str(e) if not isinstance(e, IndexError) else "that command needs more arguments (:help)"
            write(f"error: {message}")
        except KeyboardInterrupt:
            write("interrupted; the session is as it was before that line")
