"""``armik view RECORDING.jsonl`` and the ``--view`` / ``--save`` options of demo and teleop.

Registered by ``armik.cli`` (the composition root). The view observes the loop through its
``on_cycle`` hook: it sees each cycle's record, the same dict a ``--record`` file holds, so a
recording viewed later shows what the live view showed. A two-arm session hands it both arms'
records, each naming its arm; the view draws both arms in one scene.
"""

from __future__ import annotations

import argparse
import itertools
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from armik.config import check_writable
from armik.errors import EXIT_OK, InputError, UsageError

VIEW_EXAMPLE = """examples:
  armik demo --record run.jsonl && armik view run.jsonl          # opens the Rerun viewer
  armik view run.jsonl --save run.rrd && rerun run.rrd           # a view file, opened later
  armik demo --view                                              # the run, live
"""


def add_view_command(commands: argparse._SubParsersAction[Any]) -> None:
    """Register ``armik view``."""
    parser = commands.add_parser(
        "view",
        help="show a recording in the 3-D viewer (Rerun) on a timeline",
        description="Show a --record file in Rerun: the arm's segments coloured by their limit "
        "margins, the target and achieved hand frames, the elbow's swivel circle, commanded vs "
        "present joints, the loop's states. Needs pip install 'armik[view]'.",
        epilog=VIEW_EXAMPLE,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("recording", help="a file written by --record")
    parser.add_argument(
        "--rig", metavar="FILE", help="rig of the recording (default: the one its header names)"
    )
    parser.add_argument(
        "--save", metavar="FILE.rrd", help="write a view file instead of opening the viewer"
    )
    parser.set_defaults(run=_run_view)


def add_view_options(parser: argparse.ArgumentParser) -> None:
    """Give a loop command (``demo``, ``teleop``, ``replay``) ``--view`` and ``--save``."""
    parser.add_argument(
        "--view", action="store_true", help="show the run live in Rerun (pip install 'armik[view]')"
    )
    parser.add_argument("--save", metavar="FILE.rrd", help="write the run's view to a Rerun file")
    parser.set_defaults(run=_with_view(parser.get_default("run")))


def _scene(rig_path: str | Path | None) -> Any:
    """The rig's scene: its one arm, or both arms of a two-arm rig at their shoulders."""
    from armik.teleop.session import load_setup
    from armik.view.scene import rig_scene

    return rig_scene(load_setup(rig_path))


def _with_view(run: Callable[[argparse.Namespace], int]) -> Callable[[argparse.Namespace], int]:
    def run_with_view(args: argparse.Namespace) -> int:
        args.on_cycle = None
        if not args.view and not args.save:
            return run(args)
        from armik.view.process import ViewProcess
        from armik.view.rerun_view import check_view

        live = check_view(live=args.view, save=args.save)
        _check_rrd(
            args.save,
            recording_to_write=getattr(args, "record", None),
            recording_replayed=getattr(args, "recording", None),
            plot=getattr(args, "plot", None),
            rig_file=getattr(args, "rig", None) or None,  # it wrote over the rig
        )
        from armik.teleop.command import demo_rig_path

        scene = _scene(demo_rig_path(args))  # the rig the command runs (demo --two-arms too)
        view = ViewProcess(
            scene,
            live=live,
            save=args.save,
            name=f"armik {args.command}",
        )
        args.on_cycle = view
        try:
            return run(args)
        finally:
            view.close()
            if args.save:
                what = "records, one per arm per cycle" if scene.two_arms else "cycles"
                print(f"view: {args.save} ({view.cycles} {what}; open with `rerun {args.save}`)")

    return run_with_view


def _check_rrd(path: str | None, **others: str | None) -> None:
    """Refuse a view file that cannot be written, or names another file of the run, up front.

    ``others``: what else the command reads or writes, by what it is (``recording=...``):
    ``armik view run.jsonl --save run.jsonl`` overwrote the recording with the view.

    Raises:
        UsageError: The folder is missing or not writable, the path is a folder, or it is one
            of ``others``.
    """
    if path is None:
        return
    target = Path(path)
    for what, other in others.items():
        if other and target.resolve() == Path(other).resolve():
            raise UsageError(
                f"--save {path} is the {what.replace('_', ' ')} too: give the view file a name "
                "of its own (FILE.rrd)"
            )
    if not target.parent.is_dir():
        raise UsageError(f"--save {path}: folder {target.parent} does not exist")
    if target.is_dir():
        raise UsageError(f"--save {path}: that is a folder; give a file (FILE.rrd)")
    check_writable(path, "--save")


def _run_view(args: argparse.Namespace) -> int:
    from armik.teleop.recording import read_recording, record_time
    from armik.view.rerun_view import RerunView, ended_text

    header, cycles = read_recording(args.recording)
    rig_path = args.rig
    if rig_path is None and header.rig_path is not None:
        rig_path = _recorded_rig(header.rig_path, args.recording, cycles)
    _check_rrd(args.save, recording=args.recording, rig_file=args.rig)
    scene = _scene(rig_path)
    records = iter(cycles)
    first = next(records, None)
    if first is not None and ("arm" in first) != scene.two_arms:
        cycles.close()
        _refuse_mismatch(args.recording, first, rig_path)
    view = RerunView(
        scene,
        live=args.save is None,
        save=args.save,
        name=f"{Path(args.recording).name} ({header.start_time_utc})",
        scene_rate_hz=50.0,
    )
    last_t = 0.0
    try:
        for cycle in itertools.chain([] if first is None else [first], records):
            view.log_cycle(cycle)
            t = record_time(cycle)  # None: a malformed one the view leaves out, counted
            last_t = last_t if t is None else t
        if cycles.end is not None:
            view.log_end(cycles.end, last_t)
    finally:
        cycles.close()
        view.close()
    if view.failure is not None:
        raise InputError(
            f"{args.recording}: the view stopped after {view.cycles} cycles ({view.failure})"
        )
    where = args.save if args.save else "the Rerun viewer"
    what = f"{view.cycles} cycles"
    if view.scene.two_arms:
        what = f"{view.cycles} records (one per arm per cycle, both arms)"
    ended = (
        f"the session ended {ended_text(cycles.end)}"
        if cycles.end is not None
        else "no end line (the session crashed, or an older armik recorded it)"
    )
    left_out = [f"{view.skipped} of an arm this rig lacks"] if view.skipped else []
    left_out += [f"{view.malformed} without a time 't'"] if view.malformed else []
    left_out_text = f" (left out: {'; '.join(left_out)})" if left_out else ""
    print(f"view: {what} of {args.recording} → {where}{left_out_text}; {ended}")
    return EXIT_OK


def _recorded_rig(rig_path: str, recording: str, cycles: Any) -> str:
    """The recording's rig file: as recorded, or beside the recording (a path typed relative).

    Raises:
        UsageError: Neither is a file: the ticks mean angles only on their own rig, and another
            one would draw every joint wrong without a word.
    """
    from armik.teleop.recording import recorded_rig_path

    found = recorded_rig_path(rig_path, recording)
    if found is not None:
        return found
    cycles.close()
    raise UsageError(
        f"{recording} was recorded on the rig {rig_path}, which is neither here nor beside the "
        "recording: give it with --rig FILE (another rig would draw every joint wrong)"
    )


def _refuse_mismatch(recording: str, first: Mapping[str, Any], rig_path: Any) -> None:
    """Refuse a two-arm recording with a one-arm rig, or the other way round.

    Viewed anyway, it would draw both arms' records as one arm, or nothing.

    Raises:
        UsageError: Always, naming the rig and what to give instead.
    """
    rig = rig_path or "the shipped one-arm rig"
    if "arm" in first:
        raise UsageError(
            f"{recording} is a two-arm recording (its records name their arm) and {rig} has "
            "one arm: give its rig with --rig FILE"
        )
    raise UsageError(
        f"{recording} is a one-arm recording and {rig} has two arms: give its rig with --rig FILE"
    )
