"""``resilient sweep`` (the Monte Carlo study) and ``resilient replay`` (one run of it again).

Both subcommands are registered by :func:`register`; the work is done by
:mod:`resilient.sweep`. Bad options are refused by argparse with the option
named (exit status 2).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from resilient.method.constants import DEFENCES

from ._errors import (
    FAILURE,
    INTERRUPTED,
    TERMINATED,
    USAGE,
    CommandError,
    Terminated,
    guarded,
    input_folder,
    int_at_least,
    output_folder,
    say,
)

__all__ = ["register", "run_sweep_command", "run_replay_command", "detection_team"]

_ATTACKS = ("deception", "dos", "hybrid")
#: Every attack name --attacks takes (besides user-defined attacks, module:Name or path/to/file.py:Name).
_ATTACK_NAMES = ("deception", "dos", "hybrid", "delay", "replay", "stealthy", "coordinated")


def _split(text: str) -> list[str]:
    parts = [p.strip() for p in text.split(",")]
    if not parts or any(not p for p in parts):
        raise argparse.ArgumentTypeError(f"expected a comma-separated list without empty items, got {text!r}")
    if len(set(parts)) != len(parts):
        raise argparse.ArgumentTypeError(f"expected distinct values, got {text!r}")
    return parts


def _sizes(text: str) -> tuple[int, ...]:
    out = []
    for p in _split(text):
        try:
            n = int(p)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected team sizes as integers, got {p!r}") from None
        if n < 2:
            raise argparse.ArgumentTypeError(f"expected team sizes N >= 2 (consensus needs two robots), got N = {n}")
        out.append(n)
    return tuple(out)


def _fractions(text: str) -> tuple[float, ...]:
    out = []
    for p in _split(text):
        try:
            f = float(p)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected fractions as numbers, got {p!r}") from None
        if not 0.0 <= f <= 1.0:
            raise argparse.ArgumentTypeError(f"expected compromised fractions in [0, 1], got {p}")
        out.append(f)
    return tuple(out)


def _choices(choices: tuple[str, ...], what: str) -> Callable[[str], tuple[str, ...]]:
    def parse(text: str) -> tuple[str, ...]:
        parts = _split(text)
        bad = [p for p in parts if p not in choices]
        if bad:
            raise argparse.ArgumentTypeError(f"unknown {what} {bad[0]!r} (choose from {', '.join(choices)})")
        return tuple(parts)

    return parse


def _attacks(text: str) -> tuple[str, ...]:
    """``--attacks``: names of ``_ATTACK_NAMES`` and user-defined attacks, each imported and checked here."""
    from resilient.sweep.grid import is_user_spec
    from resilient.sweep.user_attack import UserAttackError, load_user_attack

    parts = _split(text)
    for p in parts:
        if p in _ATTACK_NAMES:
            continue
        if not is_user_spec(p):
            raise argparse.ArgumentTypeError(
                f"unknown attack {p!r} (choose from {', '.join(_ATTACK_NAMES)}, or a user-defined attack "
                "module:Name or path/to/file.py:Name)"
            )
        try:
            load_user_attack(p)
        except UserAttackError as exc:
            raise argparse.ArgumentTypeError(f"user-defined attack {exc}") from None
    return tuple(parts)


def _seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a duration in seconds, got {text!r}") from None
    if not (value > 0 and value < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a positive finite duration in seconds, got {text}")
    return value


def _window(text: str) -> tuple[float, float]:
    parts = _split(text) if "," in text else [text]
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"expected LOW,HIGH in seconds, got {text!r}")
    try:
        low, high = float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LOW,HIGH in seconds, got {text!r}") from None
    if not (0.0 <= low <= high < float("inf")):
        raise argparse.ArgumentTypeError(f"expected 0 <= LOW <= HIGH (s), got {text!r}")
    return low, high


def _strengths(text: str) -> tuple[str, ...]:
    from resilient.sweep.strength import canonical_strength

    try:
        out = tuple(canonical_strength(p) for p in _split(text))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc).removeprefix("strengths: ")) from None
    if len(set(out)) != len(out):
        raise argparse.ArgumentTypeError(f"expected distinct strength levels, got {text!r}")
    return out


def _detection_field(text: str) -> tuple[str, object]:
    """``FIELD=VALUE`` of ``resilient.method.detection.config.DetectionConfig``, VALUE parsed as the field's type."""
    import dataclasses

    from resilient.method.detection.config import DetectionConfig

    field, sep, value = text.partition("=")
    field = field.strip()
    fields = {f.name: f for f in dataclasses.fields(DetectionConfig)}
    if not sep or field not in fields:
        raise argparse.ArgumentTypeError(
            f"expected FIELD=VALUE with FIELD among {', '.join(fields)}, got {text!r}"
        )
    kind: Any = type(fields[field].default)
    try:
        if kind is bool:
            if value not in ("true", "false", "1", "0"):
                raise ValueError
            return field, value in ("true", "1")
        return field, kind(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {field}= a {kind.__name__}, got {value!r}") from None


class _Store(argparse.Action):
    """``store``, noting in ``namespace.given`` that the option was typed (see :func:`_note_given_options`)."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        setattr(namespace, self.dest, values)
        _given(namespace, self.dest)


class _StoreTrue(argparse.Action):
    """``store_true``, noting that the flag was typed."""

    def __init__(self, option_strings: list[str], dest: str, default: bool = False, required: bool = False,
                 help: str | None = None) -> None:
        super().__init__(option_strings, dest, nargs=0, const=True, default=default, required=required, help=help)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        setattr(namespace, self.dest, True)
        _given(namespace, self.dest)


class _Append(argparse.Action):
    """``append`` (on a copy of the default list), noting that the option was typed."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any,
                 option_string: str | None = None) -> None:
        setattr(namespace, self.dest, [*(getattr(namespace, self.dest, None) or []), values])
        _given(namespace, self.dest)


def _given(namespace: argparse.Namespace, dest: str) -> None:
    namespace.given = frozenset(getattr(namespace, "given", frozenset())) | {dest}


def _note_given_options(parser: argparse.ArgumentParser) -> None:
    """Make the options added to ``parser`` from now on record in ``args.given`` the ones typed.

    ``--resume`` takes every option of the grid not typed from ``DIR/config.json``; a
    default value cannot tell "not typed" from "typed as the default". Registering
    the actions (argparse's ``register``) leaves each ``add_argument`` call as it is.
    """
    parser.register("action", None, _Store)
    parser.register("action", "store", _Store)
    parser.register("action", "store_true", _StoreTrue)
    parser.register("action", "append", _Append)
    parser.set_defaults(given=frozenset())


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``sweep`` and ``replay`` subcommands to ``subparsers``."""
    p = subparsers.add_parser(
        "sweep",
        help="run the Monte Carlo study (parallel, resumable, on Dask if asked)",
        description=(
            "Run the paper's Monte Carlo grid: team sizes x compromised fractions x attacks x defences, "
            "RUNS runs each, batched in lock-step over local processes or a Dask cluster. Writes "
            "DIR/config.json, DIR/runs.csv (one row per run), DIR/summary.csv (rates with 95%% Wilson "
            "intervals) and DIR/figures/. Kill it at any moment and continue it with --resume --out DIR: the "
            "options of the grid come from DIR/config.json (any of them given as well must match it)."
        ),
    )
    _note_given_options(p)
    p.add_argument("--sizes", type=_sizes, default=(8, 12, 16, 20, 24), metavar="N,N,...",
                   help="team sizes (default 8,12,16,20,24)")
    p.add_argument("--fractions", type=_fractions, default=(0.25, 0.5, 0.75), metavar="F,F,...",
                   help="compromised fractions in [0, 1] (default 0.25,0.5,0.75)")
    p.add_argument("--attacks", type=_attacks, default=_ATTACKS, metavar="A,A,...",
                   help="attack kinds among deception,dos,hybrid (the paper's, the default), delay,replay,stealthy,"
                        "coordinated, or user-defined attacks module:Name or path/to/file.py:Name (a LinkAttack "
                        "subclass of resilient.method.attacks.custom)")
    p.add_argument("--defences", type=_choices(DEFENCES, "defence"), default=DEFENCES, metavar="D,D,...",
                   help="defences among none,wmsr,switching (default all)")
    p.add_argument("--strengths", type=_strengths, default=None, metavar="S,S,...",
                   help="attack-strength levels: default, mu<p> (DoS stale probability, e.g. mu0.95, mu1 = jammed), "
                        "mag<low>-<high> (deception bias, m, e.g. mag0.8-1.2), mu<p>+mag<low>-<high>; "
                        "each attack runs the levels that change it (default: default)")
    p.add_argument("--detection", type=_detection_field, action="append", default=[], metavar="FIELD=VALUE",
                   help="override a resilient.method.detection.config.DetectionConfig field for every run (repeatable; "
                        "recorded in config.json; e.g. --detection cusum_threshold=40)")
    p.add_argument("--runs", type=int_at_least(1, "runs per cell"), default=1000, help="runs per cell (default 1000)")
    p.add_argument("--seed", type=int_at_least(0, "the root seed"), default=0, help="root seed (default 0)")
    engine = p.add_mutually_exclusive_group()
    engine.add_argument("--workers", type=int_at_least(1, "workers"), default=None, metavar="K",
                        help="local worker processes (default: the cores of this machine; 1 = in this process)")
    engine.add_argument("--dask", default=None, metavar="ADDRESS",
                        help="run on a Dask cluster: 'local' for a LocalCluster, or a scheduler address "
                             "(needs the optional extra: pip install 'resilient-robotarium[dask]')")
    p.add_argument("--out", type=Path, default=Path("runs/sweep"), metavar="DIR",
                   help="output directory (default runs/sweep)")
    p.add_argument("--resume", action="store_true",
                   help="continue the sweep in DIR, skipping finished runs, with the options saved in "
                        "DIR/config.json (options of the grid given as well must match them; refused when DIR "
                        "holds no sweep)")
    p.add_argument("--start-if-missing", action="store_true",
                   help="with --resume: start the sweep when DIR holds none yet (for scripts that rerun one command)")
    p.add_argument("--barrier", action="store_true",
                   help="unicycles behind the barrier certificate (consensus judged against the centroid)")
    p.add_argument("--batch-size", type=int_at_least(1, "the batch size"), default=None, metavar="B",
                   help="runs per task (default: by N, to bound memory); never changes results")
    p.add_argument("--max-duration", type=_seconds, default=None, metavar="S",
                   help="longest simulated time of a run, s (default 30)")
    p.add_argument("--attack-start", type=_window, default=None, metavar="LOW,HIGH",
                   help="range of the attack onsets, s; each compromised robot draws its own (default 2,6)")
    p.add_argument("--connected", action="store_true",
                   help="redraw initial positions until the 0.8 m disk graph is connected "
                        "(default: the paper's condition, every robot within 0.8 m of another)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run_sweep_command)

    r = subparsers.add_parser(
        "replay",
        help="rerun one run of a sweep from its seed and draw its figures",
        description=(
            "Rerun the run KEY of the sweep in DIR (its seed and DIR/config.json), check it against its "
            "row of runs.csv, and draw its trajectories, phi and detection statistics."
        ),
    )
    r.add_argument("dir", type=Path, metavar="DIR", help="a sweep directory")
    r.add_argument("key", metavar="KEY", help="a run key of DIR/runs.csv, e.g. n8_f0.25_dos_switching_r17")
    r.add_argument("--out", type=Path, default=None, metavar="FIGDIR",
                   help="where to write the figures and the trace (default DIR/replay/KEY)")
    r.set_defaults(func=run_replay_command)


def _error(command: str, message: str) -> int:
    return say(command, message, USAGE)


def _check_out(args: argparse.Namespace) -> None:
    """Refuse an --out that cannot hold the sweep, and --resume where there is no sweep to resume."""
    out: Path = args.out
    if args.start_if_missing and not args.resume:
        raise CommandError("--start-if-missing: only means something with --resume (a new folder starts anyway)", USAGE)
    if args.resume and not args.start_if_missing:
        if not out.exists():
            raise CommandError(
                f"--resume --out {out}: no such folder, so no sweep to resume; expected a folder a sweep wrote "
                "(with its config.json); add --start-if-missing to start one there", USAGE)
        if out.is_dir() and not (out / "config.json").is_file():
            raise CommandError(
                f"--resume --out {out}: holds no sweep (no config.json); expected a folder a sweep wrote; "
                "add --start-if-missing to start one there", USAGE)
    output_folder(out, "--out")


@guarded("sweep")
def run_sweep_command(args: argparse.Namespace) -> int:
    """Run ``resilient sweep``; return the exit status."""
    from resilient.sweep import driver, engines, grid, io

    if args.resume and hasattr(args, "given") and (args.out / "config.json").is_file():
        _check_out(args)
        config, team = _resumed_configuration(args)
    else:
        kwargs = dict(
            sizes=args.sizes, fractions=args.fractions, attacks=args.attacks, defences=args.defences,
            runs=args.runs, seed=args.seed, barrier=args.barrier, require_connected=args.connected,
        )
        if args.max_duration is not None:
            kwargs["max_duration_s"] = args.max_duration
        if args.attack_start is not None:
            kwargs["attack_start_s"] = args.attack_start
        if args.strengths is not None:
            kwargs["strengths"] = args.strengths
        try:
            config = grid.SweepConfig(**kwargs)
        except (TypeError, ValueError) as exc:
            return _error("sweep", str(exc))
        team = None
        if args.detection:
            try:
                team = detection_team(dict(args.detection))
            except (TypeError, ValueError) as exc:
                return _error("sweep", f"--detection: {exc}")
        _check_out(args)
    runs_csv = args.out / "runs.csv"
    try:
        result = driver.run_sweep(
            config,
            args.out,
            team=team,
            resume=args.resume,
            workers=args.workers,
            dask=args.dask,
            batch_size=args.batch_size,
            progress=not args.no_progress,
        )
    except KeyboardInterrupt as exc:
        how, status = ("interrupted (Ctrl-C)", INTERRUPTED)
        if isinstance(exc, Terminated):
            how, status = "terminated (SIGTERM)", TERMINATED
        return say(
            "sweep",
            f"{how}; the {_count_rows(runs_csv)} finished runs are kept in {runs_csv}; "
            f"continue with: resilient sweep --resume --out {args.out}",
            status,
        )
    except (FileExistsError, grid.ConfigMismatchError, io.SweepLockedError, engines.DaskUnavailableError) as exc:
        return _error("sweep", str(exc))
    except (ValueError, RuntimeError) as exc:  # a damaged runs.csv / config.json in DIR
        raise CommandError(f"{exc}; expected the files of a sweep this package wrote", FAILURE) from None
    print(
        f"{result.total_runs} runs ({result.new_runs} now, {result.skipped_runs} resumed) in "
        f"{result.wall_s:.1f} s -> {result.out / 'runs.csv'}, {result.out / 'summary.csv'}"
    )
    for path in result.figures:
        print(path)
    return 0


#: The options of the grid: argparse dest -> (SweepConfig field, option). ``--resume`` takes those not given
#: from DIR/config.json; ``--detection`` (fields of ``team.detection``) is checked on its own.
_GRID_OPTIONS = {
    "sizes": ("sizes", "--sizes"),
    "fractions": ("fractions", "--fractions"),
    "attacks": ("attacks", "--attacks"),
    "defences": ("defences", "--defences"),
    "runs": ("runs", "--runs"),
    "seed": ("seed", "--seed"),
    "barrier": ("barrier", "--barrier"),
    "max_duration": ("max_duration_s", "--max-duration"),
    "attack_start": ("attack_start_s", "--attack-start"),
    "connected": ("require_connected", "--connected"),
    "strengths": ("strengths", "--strengths"),
}


def _resumed_configuration(args: argparse.Namespace) -> tuple[Any, Any]:
    """The grid and team saved in ``args.out/config.json``, after checking the options given against them.

    Raises
    ------
    CommandError
        A given option differs from the saved value (USAGE, the option and the saved key named), or
        the file is damaged (FAILURE).
    """
    import dataclasses

    from resilient.method.config_io import from_dict
    from resilient.method.team_step import TeamConfig
    from resilient.sweep import driver

    path = args.out / "config.json"
    try:
        saved, team_doc = driver.load_config(args.out)
    except ValueError as exc:
        raise CommandError(f"{exc}; expected the files of a sweep this package wrote", FAILURE) from None
    try:
        team = from_dict(TeamConfig, team_doc)
    except (TypeError, ValueError) as exc:
        raise CommandError(f"{path}: team: {exc}; expected the files of a sweep this package wrote", FAILURE) from None
    for dest, (field, option) in _GRID_OPTIONS.items():
        if dest not in args.given:
            continue
        value = getattr(args, dest)
        try:
            wanted = getattr(dataclasses.replace(saved, **{field: value}), field)
        except (TypeError, ValueError):
            wanted = value  # refused beside the saved grid, so not the saved value (which is valid there)
        _same_as_saved(option, f"sweep.{field}", getattr(saved, field), wanted, path)
    for field, value in dict(args.detection).items() if "detection" in args.given else ():
        try:
            wanted = getattr(dataclasses.replace(team.detection, **{field: value}), field)
        except (TypeError, ValueError) as exc:
            raise CommandError(f"--detection: {exc}", USAGE) from None
        _same_as_saved(f"--detection {field}", f"team.detection.{field}", getattr(team.detection, field), wanted,
                       path)
    return saved, team


def _same_as_saved(option: str, key: str, saved: Any, given: Any, path: Path) -> None:
    """Refuse (USAGE) a resume whose ``option`` asks for another value than the saved one."""
    if given == saved:
        return
    raise CommandError(
        f"--resume: {option} differs from the sweep saved in {path} ({key}: saved {_shown(saved)}, given "
        f"{_shown(given)}); leave {option} out to resume with the saved value, or choose another --out",
        USAGE,
    )


def _shown(value: Any) -> str:
    """A value as it is typed on the command line (``8,12`` for a tuple)."""
    if isinstance(value, (tuple, list)):
        return ",".join(str(v) for v in value)
    return str(value).lower() if isinstance(value, bool) else str(value)


def detection_team(overrides: Mapping[str, Any]) -> Any:
    """The default team configuration with the ``DetectionConfig`` fields ``overrides`` replaced.

    Raises
    ------
    ValueError, TypeError
        A value the detector configuration refuses (the field named).
    """
    import dataclasses

    from resilient.method.team_step import TeamConfig

    base = TeamConfig()
    detection: Any = dataclasses.replace(base.detection, **dict(overrides))
    return dataclasses.replace(base, detection=detection)


def _count_rows(runs_csv: Path) -> int:
    """Finished runs in a runs.csv: complete lines after the header (an unfinished last line does not count)."""
    try:
        data = runs_csv.read_bytes()
    except OSError:
        return 0
    return max(0, data.count(b"\n") - 1)


@guarded("replay")
def run_replay_command(args: argparse.Namespace) -> int:
    """Run ``resilient replay``; return the exit status."""
    from resilient.sweep import replay as sweep_replay

    if not args.dir.exists():
        return _error("replay", f"{args.dir}: no such folder, so not a sweep directory; expected a sweep's folder")
    input_folder(args.dir, "a sweep folder (with its config.json and runs.csv)")
    if not (args.dir / "config.json").is_file():
        return _error("replay", f"{args.dir}: not a sweep directory (no config.json); expected a folder a sweep wrote")
    if args.out is not None:
        output_folder(args.out, "--out")
    try:
        replay = sweep_replay.replay(args.dir, args.key, out=args.out)
    except (FileNotFoundError, KeyError) as exc:
        return _error("replay", str(exc).strip("'\""))
    except ValueError as exc:
        status = USAGE if str(exc).startswith("key:") else FAILURE
        if status == USAGE:
            return _error("replay", str(exc))
        raise CommandError(f"{exc}; expected the files of a sweep this package wrote", FAILURE) from None
    if not replay.matches:
        print(f"resilient replay: warning: {replay.mismatch}", file=sys.stderr)
    for path in replay.files:
        print(path)
    return 0
