"""Draws states uniformly within the joint limits (chunk k from a seed derived from (seed, k)), evaluates the terms on
Dask (this machine, or a cluster given its address) and writes them to a Zarr store (resumed if interrupted) and/or
reduces them: per-joint max |τ| and quantiles, worst cond(M), each with the state where it occurs."""

from __future__ import annotations

import argparse

from liescrew.cli import options as O
from liescrew.cli.output import num, plain, to_json
from liescrew.errors import URDFError
from liescrew.multibody import checks

RANGE_NAMES = "q, qd, qdd, tau, base_position"


HELP = "terms over millions of states on Dask: a Zarr dataset, torque envelopes"


def add_options(p) -> None:
    """The options of ``liescrew sweep`` (its description: this module's docstring)."""
    O.urdf_argument(p)
    p.add_argument("--samples", type=int, required=True, help="number of states")
    p.add_argument(
        "--floating",
        action="store_true",
        help="the root link is a free body (floating base): q gets "
        "7 + n columns (position within ±1 m, uniform orientation; --range base_position sets it), "
        "q̇, q̈, τ 6 + n (base twist first; their --range values: 6 + n per coordinate)",
    )
    p.add_argument("--terms", default="ID", help="comma-separated, any of M,C,N,ID,FD,K,P (default ID)")
    p.add_argument("--out", metavar="DATA.zarr", help="Zarr store to write (resumed if it holds the same sweep)")
    p.add_argument("--reduce", help="comma-separated, any of max_abs_tau,quantiles,cond_M")
    p.add_argument("--chunk", type=int, default=10_000, help="states per task (default 10000)")
    p.add_argument(
        "--scheduler",
        help="address of a Dask scheduler (tcp://host:8786), or threads / processes (default: this machine)",
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--range",
        action="append",
        metavar="NAME=A|LOW:HIGH",
        help=f"the range a state is drawn in (repeatable): NAME one of {RANGE_NAMES} "
        "(--floating); A for [-A, A] or LOW:HIGH, each one number or comma-separated values per "
        "coordinate; e.g. --range base_position=-2:2 --range qd=0.5",
    )
    O.json_option(p, "print the summary and reductions as JSON (strict: a non-finite number is null, with a note)")
    O.quiet_option(p)
    O.robot_options(p, "sweep")
    p.set_defaults(func=command)


def ranges(items: list[str] | None) -> dict | None:
    """``--range NAME=A`` (``[-A, A]``) or ``NAME=LOW:HIGH``, each side one number or comma-separated values per
    coordinate (``q=-1,-1,-1:1,1,1``); NAME one of ``q, qd, qdd, tau, base_position`` (``ranges=`` of the API)."""
    if not items:
        return None
    out: dict = {}
    for item in items:
        name, eq, value = item.partition("=")
        name = name.strip()
        if not eq or not value.strip():
            raise O.UsageError(f"--range {item!r}: expected NAME=A or NAME=LOW:HIGH (NAME one of {RANGE_NAMES})")

        def side(text: str, what: str):
            xs = [O.number(x, what) for x in text.split(",") if x.strip()]
            if not xs:
                raise O.UsageError(f"{what}: no number in {text!r}")
            return xs[0] if len(xs) == 1 else xs

        what = f"--range {name}"
        if ":" in value:
            lo, hi = value.split(":", 1)
            out[name] = (side(lo, what), side(hi, what))
        else:
            out[name] = side(value, what)
    return out


def command(args: argparse.Namespace) -> int:
    import numpy as np

    from liescrew.tools.sweep import SweepError, sweep

    def split(text: str | None) -> tuple[str, ...]:
        return tuple(x.strip() for x in (text or "").split(",") if x.strip())

    O.usage(checks.count, args.samples, "--samples", what="states")
    O.usage(checks.count, args.chunk, "--chunk", what="states")
    O.usage(checks.seed, args.seed, "--seed")
    try:
        robot = O.robot(args, floating=args.floating)
        if args.out is None and not args.reduce:
            raise SweepError("nothing to keep: give --out DATA.zarr for the arrays, --reduce for envelopes, or both")
        res = sweep(
            robot,
            args.samples,
            terms=split(args.terms),
            chunk=args.chunk,
            out=args.out,
            scheduler=args.scheduler,
            seed=args.seed,
            reduce=split(args.reduce),
            ranges=ranges(args.range),
            progress=not (args.quiet or args.json),
        )
    except (FileNotFoundError, URDFError, ValueError, ConnectionError, ImportError) as e:
        return O.fail("sweep", e)
    red = res.reductions
    if args.json:
        print(
            to_json(
                {
                    "robot": robot.name,
                    "floating": robot.floating,
                    "q_names": res.attrs["q_names"],
                    "coordinate_names": res.attrs["coordinate_names"],
                    "samples": args.samples,
                    "chunks": res.chunks,
                    "computed": res.computed,
                    "skipped": res.skipped,
                    "seconds": res.seconds,
                    "out": res.store,
                    "reductions": {k: dict(v) for k, v in red.items()},
                }
            )
        )
        return 0
    rate = args.samples * res.computed / max(res.chunks, 1) / max(res.seconds, 1e-9)
    print(
        f"{robot.name}{', floating base' if robot.floating else ''}: {args.samples} states, terms "
        f"{', '.join(res.attrs['liescrew_sweep']['terms'])}, {res.chunks} chunks of {args.chunk} ({res.computed} "
        f"computed, {res.skipped} already in the store) in {res.seconds:.2f} s ({rate:.3g} states/s)"
    )
    if robot.floating:
        print(
            f"q: {', '.join(res.attrs['q_names'][:7])}, then the {robot.dof} joints; q̇, q̈, τ: "
            f"{', '.join(res.attrs['coordinate_names'][:6])} (the base's body twist; for τ its wrench m, f), "
            "then the joints"
        )
    if res.store:
        print(f"wrote {res.store}: " + ", ".join(f"{k}{tuple(v.shape)}" for k, v in res.items()))
    names = res.attrs["coordinate_names"]
    width = max(12, max(len(n) for n in names) + 2)
    base = 6 if robot.floating else 0
    if "max_abs_tau" in red:
        m = red["max_abs_tau"]
        print(
            "\nmax |τ| per joint (effort limit from the URDF) and the state where it occurs (index):"
            if not base
            else "\nmax |τ| per coordinate (effort limit from the URDF; the base's rows: the wrench (m, f) on the "
            "free base, base axes, that its drawn acceleration needs and no motor gives) and the state where it "
            "occurs (index):"
        )
        for j, n in enumerate(names):
            lim = f"limit {num(robot.effort_limit[j - base], '.4g')}" if j >= base else "free base"
            print(
                f"  {n:<{width}} {num(m['value'][j], '>11.5g')}  ({lim})  at #{m['index'][j]}: "
                f"q = {plain(np.round(m['q'][j], 4))}"
            )
    if "quantiles" in red:
        qs = red["quantiles"]
        print(
            f"\nquantiles of τ per {'coordinate' if base else 'joint'} (relative accuracy {qs['relative_accuracy']:g}):"
        )
        print(f"  {'':<{width}}" + "".join(f"{f'{x:g}':>11}" for x in qs["levels"]))
        for j, n in enumerate(names):
            print(f"  {n:<{width}}" + "".join(num(x, ">11.4g") for x in qs["tau"][:, j]))
    if "cond_M" in red:
        c = red["cond_M"]
        print(f"\nworst condition number of M: {num(c['value'])} at #{c['index']}: q = {plain(np.round(c['q'], 4))}")
    for name, r in red.items():
        if r.get("skipped"):
            print(f"{name}: {r['skipped']} state(s) with a non-finite {'M' if name == 'cond_M' else 'τ'} skipped")
    return 0
