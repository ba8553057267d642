"""liescrew on JAX vs adam (adam.jax) and jaxsim, with liescrew's numba backend and Pinocchio's loop, in one process.

    PYTHONPATH=<site with adam and jaxsim>:src python benchmarks/jax_bench.py [--robots ur5 panda solo12]
        [--sizes 1000 10000] [--repeats 5] [--out benchmarks/JAX.md]

adam and jaxsim are not liescrew dependencies: install them for the benchmark only (e.g. ``pip install --target
DIR "adam-robotics[jax]" jaxsim`` and put DIR first on PYTHONPATH; jaxsim 0.9 pins jax 0.6, so every JAX
library here, liescrew's included, then runs on that JAX). float64 throughout (jaxsim turns on
``jax_enable_x64`` when imported; this script sets it too). jaxsim reads a URDF through rod, which converts it
with Gazebo's ``gz sdf -p``; without Gazebo, ``benchmarks/gz_sdf.cc`` is a stand-in on libsdformat (build it as
its header says, put its directory first on PATH, and set ``ROD_SKIP_SDFORMAT_CHECK=1``: Debian's libsdformat
12 writes SDF 1.9, rod asks for 1.10 but reads these models).

Other modes: ``--gradients-only`` (the gradient table), ``--compare-stages`` (one XLA computation per kernel
against :func:`liescrew.codegen.jaxgen.staged`), ``--compile-times`` (the first call of every kernel).

For each robot and term (M, ID = τ, FD = q̈): the first call at batch size ``B = sizes[0]`` (trace + XLA compile +
run; wall and CPU seconds), one jitted call on one configuration, and the median time per configuration of a
jitted, batched call (``jax.vmap`` for adam and jaxsim, liescrew's functions are batched as they are) at each
``B``. numba: ``Robot(backend="numba")`` on the same batch; Pinocchio: its C++ called once per configuration
from a Python loop. The inputs are random states; each library gets the same arrays (its own coordinates).
"""

from __future__ import annotations

import argparse
import datetime
import platform
import subprocess
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402

import liescrew  # noqa: E402
import liescrew.codegen.jax as ljax  # noqa: E402
from liescrew import Robot, robots  # noqa: E402
from liescrew.tools import validate  # noqa: E402

ROBOTS = {"ur5": ("ur5_robot", False), "panda": ("panda", False), "solo12": ("solo12", True)}
TERMS = ("M", "ID", "FD")


def cpu_name() -> str:
    out = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    return next(
        (line.split(":", 1)[1].strip() for line in out.splitlines() if line.startswith("Model name")),
        platform.processor() or "unknown",
    )


def block(x):
    return jax.block_until_ready(x)


def first_call(f, *args) -> tuple[float, float]:
    """(wall, CPU) seconds of the first call: tracing, compiling and one run."""
    w, c = time.perf_counter(), time.process_time()
    block(f(*args))
    return time.perf_counter() - w, time.process_time() - c


def median_call(f, *args, repeats: int) -> float:
    block(f(*args))
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        block(f(*args))
        ts.append(time.perf_counter() - t)
    return float(np.median(ts))


def states(robot: Robot, B: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    return robot.random_configuration(rng, (B,)), rng.normal(size=(B, robot.nv)), rng.normal(size=(B, robot.nv))


# ------------------------------------------------------------------------------------------- the libraries
def liescrew_jax(robot: Robot):
    f = ljax.functions(robot)
    return {
        "M": lambda q, v, a: f.mass_matrix(q),
        "ID": f.inverse_dynamics,
        "FD": f.forward_dynamics,
    }, lambda q, v, a: (jnp.asarray(q), jnp.asarray(v), jnp.asarray(a))


def adam_jax(robot: Robot):
    from adam.jax import KinDynComputations

    from liescrew.multibody import floating

    kd = KinDynComputations(Path(robot.urdf_path).read_text(), list(robot.joint_names), root_link=robot.root)
    o = 6 if robot.floating else 0

    def split(q, v, a):  # adam: (H_b, s, v_b, ṡ); a fixed base is the identity pose at rest
        if robot.floating:
            H = floating.base_pose(np.asarray(q)[..., :7])
            vb = np.concatenate([np.asarray(v)[..., 3:6], np.asarray(v)[..., :3]], axis=-1)  # (v, ω) order
        else:
            H = np.broadcast_to(np.eye(4), np.shape(q)[:-1] + (4, 4))
            vb = np.zeros(np.shape(v)[:-1] + (6,))
        return tuple(
            jnp.asarray(x)
            for x in (H, np.asarray(q)[..., robot.nq - robot.dof :], vb, np.asarray(v)[..., o:], np.asarray(a))
        )

    def M(H, s, vb, sd, a):
        return kd.mass_matrix(H, s)

    def ID(H, s, vb, sd, a):  # τ = M [v̇_b; s̈] + h (adam has no RNEA of its own)
        acc = a if robot.floating else jnp.concatenate([jnp.zeros(6), a])
        return kd.mass_matrix(H, s) @ acc + kd.bias_force(H, s, vb, sd)

    def FD(H, s, vb, sd, tau):
        return kd.aba(H, s, vb, sd, tau[o:])

    return {"M": M, "ID": ID, "FD": FD}, split


def jaxsim_(robot: Robot):
    import jaxsim.api as js
    from jaxsim import VelRepr

    model = js.model.JaxSimModel.build_from_model_description(
        robot.urdf_path, is_urdf=True, considered_joints=list(robot.joint_names)
    )
    o = 6 if robot.floating else 0

    def data(qb, s, vb, sd):
        return js.data.JaxSimModelData.build(
            model,
            base_position=qb[:3],
            base_quaternion=qb[3:7],
            joint_positions=s,
            base_angular_velocity=vb[:3],
            base_linear_velocity=vb[3:6],
            joint_velocities=sd,
            velocity_representation=VelRepr.Body,
        )

    def split(q, v, a):
        q, v, a = np.asarray(q), np.asarray(v), np.asarray(a)
        lead = q.shape[:-1]
        qb = q[..., :7] if robot.floating else np.broadcast_to(np.array([0, 0, 0, 1.0, 0, 0, 0]), lead + (7,))
        vb = v[..., :6] if robot.floating else np.zeros(lead + (6,))
        return tuple(jnp.asarray(x) for x in (qb, q[..., robot.nq - robot.dof :], vb, v[..., o:], a))

    def M(qb, s, vb, sd, a):
        return js.model.free_floating_mass_matrix(model, data(qb, s, vb, sd))

    def ID(qb, s, vb, sd, a):
        base = a[:6] if robot.floating else jnp.zeros(6)
        fb, tj = js.model.inverse_dynamics(
            model, data(qb, s, vb, sd), joint_accelerations=a[o:], base_acceleration=base
        )
        return jnp.concatenate([fb, tj])

    def FD(qb, s, vb, sd, tau):
        ab, sdd = js.model.forward_dynamics_aba(model, data(qb, s, vb, sd), joint_forces=tau[o:])
        return jnp.concatenate([ab, sdd])

    return {"M": M, "ID": ID, "FD": FD}, split


# ------------------------------------------------------------------------------------------- the run
def run(args) -> str:
    rows, notes = [], []
    for key in args.robots:
        name, fl = ROBOTS[key]
        robot = Robot.from_urdf(robots.find(name), floating=fl, backend="generic")
        B0 = args.sizes[0]
        big = states(robot, max(args.sizes))
        libs = {"liescrew-jax": liescrew_jax}
        if not args.no_peers:
            libs.update({"adam-jax": adam_jax, "jaxsim": jaxsim_})
        for lib, make in libs.items():
            try:
                fns, split = make(robot)
            except Exception as e:  # a peer that cannot load the robot is reported, not hidden
                notes.append(f"{lib} could not load {key}: {type(e).__name__}: {str(e)[:160]}")
                continue
            for term in TERMS:
                f = fns[term]
                batched = f if lib == "liescrew-jax" else jax.jit(jax.vmap(f))
                single = f if lib == "liescrew-jax" else jax.jit(f)
                try:
                    x0 = split(*(x[:B0] for x in big))
                    wall, cpu = first_call(batched, *x0)
                    one = median_call(single, *split(*(x[0] for x in big)), repeats=args.repeats)
                    per = {
                        B: median_call(batched, *split(*(x[:B] for x in big)), repeats=args.repeats) / B
                        for B in args.sizes
                    }
                except Exception as e:
                    notes.append(f"{lib} {key} {term}: {type(e).__name__}: {str(e)[:160]}")
                    continue
                rows.append((key, term, lib, wall, cpu, one, per))
                print(rows[-1], flush=True)
        # liescrew's numba backend and Pinocchio's loop
        nb = robot.with_backend("numba")
        q, v, a = big
        meth = {"M": lambda q, v, a: nb.mass_matrix(q), "ID": nb.inverse_dynamics, "FD": nb.forward_dynamics}
        for term in TERMS:
            w, c = time.perf_counter(), time.process_time()
            meth[term](q[:B0], v[:B0], a[:B0])
            wall, cpu = time.perf_counter() - w, time.process_time() - c
            one = median_call(lambda: meth[term](q[0], v[0], a[0]), repeats=args.repeats)
            per = {
                B: median_call(lambda: meth[term](q[:B], v[:B], a[:B]), repeats=args.repeats) / B for B in args.sizes
            }
            rows.append((key, term, "liescrew-numba", wall, cpu, one, per))
            print(rows[-1], flush=True)
        ref = validate.PinocchioModel(robot)
        import pinocchio as pin

        m, d = ref.model, ref.data
        n = min(1000, B0)
        pq = [ref.q(x) for x in q[:n]]
        pv = [ref.v(x) for x in v[:n]]
        pa = [ref.v(x) for x in a[:n]]
        loops = {
            "M": lambda: [pin.crba(m, d, x) for x in pq],
            "ID": lambda: [pin.rnea(m, d, x, y, z) for x, y, z in zip(pq, pv, pa)],
            "FD": lambda: [pin.aba(m, d, x, y, z) for x, y, z in zip(pq, pv, pa)],
        }
        for term in TERMS:
            t = median_call(loops[term], repeats=args.repeats) / n
            rows.append((key, term, "pinocchio (loop)", 0.0, 0.0, t, {B: t for B in args.sizes}))
    return report(rows, notes, args)


def gradients(args) -> str:
    """The cost of differentiating τ, liescrew on JAX, against one τ batch (a direct call of
    ``inverse_dynamics``): the gradient of a scalar ``Σ w · τ`` with respect to (q, q̇, q̈) by ``jax.grad``
    (reverse mode, jitted: every configuration's gradient in one call), the full Jacobians ∂τ/∂(q ⊕ δ, q̇, q̈) by
    ``jax.jacfwd`` (q along the tangent, jitted and vmapped), and the generated analytic derivatives kernel
    (``inverse_dynamics_derivatives``: ∂τ/∂q and ∂τ/∂q̇)."""
    lines = [
        "",
        f"Gradients through inverse dynamics, B = {args.sizes[0]:,} (µs per configuration, medians; "
        "ratios to the τ batch):",
        "",
        "| robot | τ batch | grad of Σ w·τ (q, q̇, q̈) | ratio | jacfwd of τ (q ⊕ δ, q̇, q̈) | ratio | "
        "analytic kernel (∂τ/∂q, ∂τ/∂q̇) | ratio | compile s (CPU) grad / jacfwd |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for key in args.robots:
        name, fl = ROBOTS[key]
        robot = Robot.from_urdf(robots.find(name), floating=fl, backend="generic")
        f = ljax.functions(robot)
        q, v, a = (jnp.asarray(x) for x in states(robot, args.sizes[0]))
        w = jnp.asarray(np.random.default_rng(1).normal(size=v.shape))
        B = args.sizes[0]

        def jac(q, v, a):
            dq = jax.jacfwd(lambda d: f.inverse_dynamics(f.integrate(q, d), v, a))(jnp.zeros(robot.nv))
            return dq, jax.jacfwd(f.inverse_dynamics, argnums=(1, 2))(q, v, a)

        grad = jax.jit(jax.grad(lambda q, v, a: jnp.sum(w * f.inverse_dynamics(q, v, a)), argnums=(0, 1, 2)))
        jacs = jax.jit(jax.vmap(jac))
        t_id = median_call(f.inverse_dynamics, q, v, a, repeats=args.repeats) / B
        c_grad = first_call(grad, q, v, a)[1]
        t_grad = median_call(grad, q, v, a, repeats=args.repeats) / B
        c_jac = first_call(jacs, q, v, a)[1]
        t_jac = median_call(jacs, q, v, a, repeats=args.repeats) / B
        t_an = median_call(f.inverse_dynamics_derivatives, q, v, a, repeats=args.repeats) / B
        lines.append(
            f"| {key} | {t_id * 1e6:.2f} | {t_grad * 1e6:.2f} | {t_grad / t_id:.1f} | {t_jac * 1e6:.2f} | "
            f"{t_jac / t_id:.1f} | {t_an * 1e6:.2f} | {t_an / t_id:.1f} | {c_grad:.1f} / {c_jac:.1f} |"
        )
        print(lines[-1], flush=True)
    return "\n".join(lines) + "\n"


def compare_stages(args) -> str:
    """One XLA computation per kernel (``jax.jit`` of :func:`liescrew.codegen.jaxgen.on_rows`, as before the
    stages) against :func:`liescrew.codegen.jaxgen.staged`, same process, same inputs: compile (CPU seconds of
    the first call, which traces, compiles and runs) and µs per configuration at each B."""
    from liescrew.codegen import jaxgen

    head = ["robot", "kernel", "form", "first call s (wall / CPU)"] + [f"µs / config, B = {B:,}" for B in args.sizes]
    lines = [
        "",
        "One computation per kernel vs stages (`--compare-stages`):",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for key in args.robots:
        name, fl = ROBOTS[key]
        robot = Robot.from_urdf(robots.find(name), floating=fl, backend="generic")
        q, v, a = states(robot, max(args.sizes))
        for kernel in ("crba", "rnea", "aba"):
            code, kargs, n_out = jaxgen.program(robot, kernel)
            k = robot.nv if kernel == "aba" else n_out
            whole = jaxgen.on_rows(code, jnp)
            forms = {
                "one computation": jax.jit(lambda *xs: whole(*xs)[:k]),
                "stages": jaxgen.staged(code, jnp, lambda g, src: jax.jit(g), k),
            }
            xs = (q, v, a)[: len(kargs)]
            for form, f in forms.items():
                rows_ = [jnp.asarray(x.T) for x in xs]
                wall, cpu = first_call(f, *(r[:, : args.sizes[0]] for r in rows_))
                per = {B: median_call(f, *(r[:, :B] for r in rows_), repeats=args.repeats) / B for B in args.sizes}
                lines.append(
                    f"| {key} | {kernel} | {form} | {wall:.2f} / {cpu:.2f} | "
                    + " | ".join(f"{per[B] * 1e6:.3f}" for B in args.sizes)
                    + " |"
                )
                print(lines[-1], flush=True)
    return "\n".join(lines) + "\n"


def compile_times(args) -> str:
    """The first call of every kernel of ``liescrew.codegen.jax.functions`` at ``B = sizes[0]``, one robot per
    run of this function, in a process that has compiled nothing of that robot yet (trace, XLA compile, one run:
    wall and CPU seconds), with the number of stages XLA compiles for it (:func:`liescrew.codegen.jaxgen.compiled_rows`)."""
    from liescrew.codegen import jaxgen

    kernels = {
        "mass_matrix (crba)": ("crba", lambda f, q, v, a: f.mass_matrix(q)),
        "coriolis_matrix (coriolis)": ("coriolis", lambda f, q, v, a: f.coriolis_matrix(q, v)),
        "gravity_vector (gravity)": ("gravity", lambda f, q, v, a: f.gravity_vector(q)),
        "inverse_dynamics (rnea)": ("rnea", lambda f, q, v, a: f.inverse_dynamics(q, v, a)),
        "forward_dynamics (aba)": ("aba", lambda f, q, v, a: f.forward_dynamics(q, v, a)),
        "inverse_dynamics_derivatives (rnea_derivatives)": (
            "rnea_derivatives",
            lambda f, q, v, a: f.inverse_dynamics_derivatives(q, v, a),
        ),
        "potential_energy (potential)": (jaxgen.POTENTIAL, lambda f, q, v, a: f.potential_energy(q)),
    }
    lines = [
        "",
        f"First call of each kernel, B = {args.sizes[0]:,} (`--compile-times`):",
        "",
        "| robot | function (kernel) | stages | first call s (wall / CPU) |",
        "|---|---|---|---|",
    ]
    for key in args.robots:
        name, fl = ROBOTS[key]
        robot = Robot.from_urdf(robots.find(name), floating=fl, backend="generic")
        f = ljax.functions(robot)
        q, v, a = (jnp.asarray(x) for x in states(robot, args.sizes[0]))
        for label, (kernel, call) in kernels.items():
            code, _, _ = jaxgen.program(robot, kernel)
            staged = getattr(jaxgen.compiled_rows(code, kernel, jnp, lambda g, src: g), "stages", 1)
            wall, cpu = first_call(lambda: call(f, q, v, a))
            lines.append(f"| {key} | {label} | {staged} | {wall:.2f} / {cpu:.2f} |")
            print(lines[-1], flush=True)
    return "\n".join(lines) + "\n"


def report(rows, notes, args) -> str:
    head = ["robot", "term", "library", "first call s (wall / CPU)", "one call µs"] + [
        f"µs / config, B = {B:,}" for B in args.sizes
    ]
    lines = [
        f"# liescrew on JAX: benchmark ({datetime.date.today()})",
        "",
        f"CPU: {cpu_name()} ({platform.machine()}), JAX {jax.__version__}, liescrew {liescrew.__version__}, "
        "float64. Medians of "
        f"{args.repeats} runs. The machine was shared (2 cores, other jobs running): wall times are upper "
        "bounds; the CPU seconds of a first call are this process's own.",
        "",
        "| " + " | ".join(head) + " |",
        "|" + "---|" * len(head),
    ]
    for key, term, lib, wall, cpu, one, per in rows:
        first = "—" if lib.startswith("pinocchio") else f"{wall:.2f} / {cpu:.2f}"
        lines.append(
            f"| {key} | {term} | {lib} | {first} | {one * 1e6:.1f} | "
            + " | ".join(f"{per[B] * 1e6:.3f}" for B in args.sizes)
            + " |"
        )
    if notes:
        lines += ["", "Not measured:", ""] + [f"- {n}" for n in notes]
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--robots", nargs="+", default=list(ROBOTS), choices=list(ROBOTS))
    ap.add_argument("--sizes", nargs="+", type=int, default=[1000, 10000])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-peers", action="store_true", help="liescrew only (no adam, no jaxsim)")
    ap.add_argument("--out", default=None, help="write the table here (Markdown)")
    ap.add_argument("--gradients-only", action="store_true", help="only the gradient table")
    ap.add_argument("--compare-stages", action="store_true", help="only one computation vs stages, per kernel")
    ap.add_argument("--compile-times", action="store_true", help="only the first call of every kernel")
    args = ap.parse_args()
    if args.compare_stages:
        text = compare_stages(args)
    elif args.compile_times:
        text = compile_times(args)
    else:
        text = gradients(args) if args.gradients_only else run(args) + gradients(args)
    print(text)
    if args.out:
        Path(args.out).write_text(text)


if __name__ == "__main__":
    main()
