"""Finds the base parameters (the identifiable combinations of the inertial parameters), fits them to measured data by
least squares (standard errors, torque prediction error) and reports whether every body is physically consistent.
DATA.csv: a header row and columns q_<joint>, tau_<joint> for every joint, optionally qd_<joint>, qdd_<joint> and t
(seconds); missing qd/qdd are filtered from q and t (Savitzky–Golay). --simulate makes its own data from the URDF
and reports the error against the truth."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from liescrew.cli import options as O
from liescrew.cli.output import num

if TYPE_CHECKING:  # the identification modules load when the command runs, not with every `liescrew` call
    import numpy as np
    from numpy.typing import NDArray

    from liescrew.tools.identify import Fit

    Array = NDArray[np.float64]


HELP = "identify inertial (and friction) parameters from measured torques"


def add_options(p) -> None:
    """The options of ``liescrew identify`` (its description: this module's docstring)."""
    O.urdf_argument(p, O.URDF_HELP + "; the prior: what the data cannot determine keeps its values")
    p.add_argument("data", nargs="?", help="CSV of measurements")
    p.add_argument("--simulate", action="store_true", help="self-check: Fourier-series excitation, noisy torques")
    p.add_argument(
        "--noise",
        type=float,
        default=0.01,
        help="with --simulate: torque noise as a fraction of each joint's RMS torque (default 0.01)",
    )
    p.add_argument("--duration", type=float, default=20.0, help="with --simulate: seconds (default 20)")
    p.add_argument("--rate", type=float, default=100.0, help="with --simulate: samples per second (default 100)")
    p.add_argument("--seed", type=int, default=0, help="with --simulate: random seed (default 0)")
    p.add_argument("--write-csv", metavar="OUT.csv", help="with --simulate: write the data")
    p.add_argument("--friction", action="store_true", help="also viscous and Coulomb friction per joint")
    p.add_argument("--physical", action="store_true", help="keep every body physically consistent (log-Cholesky)")
    p.add_argument("--write-urdf", metavar="OUT.urdf", help="write the URDF with the identified parameters")
    O.plot_option(p, "FIG.png", "measured vs predicted torque per joint (needs matplotlib)")
    p.add_argument("--window", type=int, default=11, help="Savitzky–Golay window in samples, odd (default 11)")
    p.add_argument("--order", type=int, default=3, help="Savitzky–Golay polynomial order (default 3)")
    O.robot_options(p, "identify")
    p.set_defaults(func=command)


def plot(fit_: Fit, tau: Array, t: Array | None, path: str | Path, joint_names: tuple[str, ...]) -> None:
    """Measured vs predicted torque, one panel per joint (matplotlib)."""
    import numpy as np

    try:
        import matplotlib
    except ImportError:
        raise ImportError('the figure needs matplotlib: pip install -e ".[plot]"') from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = tau.shape[1]
    x = np.arange(len(tau)) if t is None else t
    fig, axes = plt.subplots(n, 1, figsize=(8, 1.6 * n + 0.6), sharex=True, squeeze=False)
    for j, ax in enumerate(axes[:, 0]):
        ax.plot(x, tau[:, j], lw=0.8, color="0.55", label="measured")
        ax.plot(x, fit_.prediction[:, j], lw=0.7, color="C3", label="predicted")
        ax.set_ylabel(joint_names[j], fontsize=7, rotation=0, ha="right")
        ax.tick_params(labelsize=7)
    axes[0, 0].legend(fontsize=7, loc="upper right")
    axes[0, 0].set_title(
        f"torque, measured vs predicted ({fit_.method}; relative error {100 * fit_.relative_error:.2f} %)", fontsize=9
    )
    axes[-1, 0].set_xlabel("t (s)" if t is not None else "sample")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def command(args) -> int:
    """``liescrew identify URDF [DATA.csv] [--simulate] …`` (see ``liescrew identify --help``)."""
    import numpy as np

    from liescrew.api.robot import Robot
    from liescrew.errors import URDFError
    from liescrew.tools.identify import base_parameters, fit
    from liescrew.tools.identify_data import read_csv, simulate, write_csv, write_urdf

    def fail(msg: str, code: int = 2) -> int:
        return O.fail("identify", msg, code)

    if (args.data is None) == (not args.simulate):
        return fail("give a DATA.csv file or --simulate (not both)")
    if args.write_csv and not args.simulate:
        return fail("--write-csv writes the data of --simulate")
    from liescrew.multibody import checks
    from liescrew.tools.identify_data import MAX_NOISE, _filter

    try:  # every argument range-checked up front, by its name
        checks.number(args.noise, "--noise", nonnegative=True, high=MAX_NOISE)
        checks.number(args.duration, "--duration", positive=True)
        checks.rate(args.rate, "--rate")
        checks.seed(args.seed, "--seed")
        checks.product_count(args.duration, args.rate, "--duration × --rate")
        try:
            _filter(args.window, args.order)
        except ValueError as e:
            raise ValueError(f"--{e}") from None
        for option in ("write_csv", "write_urdf", "plot"):
            checks.writable(getattr(args, option), "--" + option.replace("_", "-"))
    except (TypeError, ValueError) as e:
        return fail(str(e))
    try:
        robot = O.robot(args)
        base = base_parameters(robot, friction=args.friction)
        if args.simulate:
            data = simulate(
                robot, noise=args.noise, friction=args.friction, seed=args.seed, duration=args.duration, rate=args.rate
            )
            source = (
                f"simulated: Fourier-series excitation, {args.duration:g} s at {args.rate:g} Hz, torque noise "
                f"{num(100 * args.noise, 'g')} % of each joint's RMS (seed {args.seed})"
            )
            if args.write_csv:
                write_csv(robot, args.write_csv, data.t, data.q, data.tau, data.qd, data.qdd)
                source += f"; written to {args.write_csv}"
        else:
            data = read_csv(robot, args.data, window=args.window, order=args.order)
            source = f"{args.data}: {len(data.q)} samples"
            if data.derived:
                source += (
                    f"; {' and '.join(data.derived)} from q by a Savitzky–Golay filter (window {args.window}, "
                    f"order {args.order})"
                )
        result = fit(
            robot, data.q, data.qd, data.qdd, data.tau, friction=args.friction, physical=args.physical, base=base
        )
    except (FileNotFoundError, URDFError, ValueError) as e:
        return fail(str(e))
    print(
        f"{robot.name}: {robot.dof} dof, {base.count} base parameters of {len(base.parameter_names)} "
        f"(pivoted QR, tolerance {base.tolerance:g}){', with friction' if args.friction else ''}"
    )
    print(f"data: {source}")
    print(
        f"fit: {result.method}, condition number {result.condition:.3g}, relative torque error "
        f"{100 * result.relative_error:.3g} %"
    )
    print(
        "RMS torque error per joint: " + ", ".join(f"{j} {e:.3g}" for j, e in zip(robot.joint_names, result.rms_error))
    )
    truth = base.of(robot.inertial_parameters(friction=args.friction)) if args.simulate else None
    print(result.report(truth))
    if truth is not None:
        err = np.abs(result.estimate - truth) / max(float(np.abs(truth).max()), 1e-300)
        z = np.abs(result.estimate - truth) / np.where(result.stderr > 0, result.stderr, np.inf)
        print(
            f"error against the truth: worst {err.max():.3g} of the largest base parameter; worst "
            f"{z.max():.3g} standard errors (median {np.median(z):.3g})"
        )
    if result.problems:
        what = "the unconstrained estimate" if args.physical else "the estimate"
        print(f"{what} is NOT physically consistent (no consistent choice of the dependent parameters was found):")
        for p in result.problems:
            print(f"  {p}")
        if args.physical:
            print("the physically consistent fit above replaces it")
    elif result.completed:
        print(
            "every body is physically consistent (the parameters the data cannot determine were chosen for it: "
            "the URDF's values made a body inconsistent)"
        )
    else:
        print("every body is physically consistent")
    if args.plot:
        try:
            plot(result, data.tau, data.t, args.plot, robot.joint_names)
        except ImportError as e:
            return fail(str(e))
        print(f"figure: {args.plot}")
    if args.write_urdf:
        if not result.physical:
            return fail(
                "not writing the URDF: the estimate is not physically consistent (see above); use --physical", code=1
            )
        new = result.robot()
        write_urdf(new, args.write_urdf)
        back = Robot.from_urdf(args.write_urdf)
        pred = back.inverse_dynamics(data.q, data.qd, data.qdd, friction=args.friction)
        rel = float(np.linalg.norm(data.tau - pred) / np.linalg.norm(data.tau))
        print(f"wrote {args.write_urdf}: it predicts the measured torques with relative error {100 * rel:.3g} %")
    return 0
