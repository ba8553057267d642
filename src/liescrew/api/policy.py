"""The state policy: one function that every public method taking states goes through.

A robot class decorated with :func:`governed` has each public method whose signature names a state argument
(:data:`liescrew.multibody.space.STATES`: ``q``, ``q0``, ``q1`` of size ``nq``; ``qd``, ``v``, ``qdd``, ``tau`` of size
``nv``) wrapped by :func:`apply` — methods added later, in the class or a base class, are covered without being
listed anywhere. The rules, for every such method:

- each state is converted to float (``TypeError`` naming the argument if it is not numbers, or complex) and must
  have shape ``(..., size)`` (``ValueError`` naming the argument, the expected shape and what it is made of);
  the states' leading axes broadcast together (else ``ValueError`` with every shape);
- a configuration of the batch is *bad* where a state has a NaN or inf entry, or a floating base's quaternion
  is not of unit norm (:meth:`liescrew.multibody.space.FixedSpace.ordinary`): that configuration's rows of every output
  are NaN, and the others are computed as if it were absent (its states are replaced by a good
  configuration's, or by the space's ``neutral()`` when every row is bad, so no kernel sees them);
- every row bad gives outputs that are all NaN, with no error;
- a single configuration (no batch axis) that is finite but not of the space raises the space's own error
  (``ValueError`` for a quaternion of norm ≠ 1); one with a NaN entry gives NaN.

The one-configuration shortcut of the methods that run a generated kernel (:data:`liescrew.codegen.compiled.METHODS`)
goes first: it answers one ordinary float64 configuration given positionally and declines everything else. So does
that of the task-space and contact methods marked by :func:`liescrew.algorithms.taskspace.shortcut` (:func:`_task_single`):
their states given positionally go straight into the generated kernel of their other arguments, whose checks (the
pivots of ``M``, a task or contact set that is surely regular) are compiled with it; it declines where any check
fails, where an argument is bad or unhashable, and on the generic backend, and the full path below then decides.
"""

from __future__ import annotations

import functools
import inspect
import weakref
from collections.abc import Callable
from typing import Any

import numpy as np

from liescrew.multibody import batch, checks
from liescrew.multibody.floating import QUATERNION_TOLERANCE
from liescrew.multibody.space import CONFIGURATIONS, STATES, ordinary_function


def governed(cls: type) -> type:
    """Wraps every public method of ``cls`` (and of its bases) that takes a state argument in :func:`apply`; a
    class with one-configuration shortcuts (``cls._fast``) tries them first."""
    shortcut = hasattr(cls, "_fast")
    for name in dir(cls):
        if name.startswith("_"):
            continue
        fn = inspect.getattr_static(cls, name)
        if not inspect.isfunction(fn) or getattr(fn, "__states__", None) is not None:
            continue
        names = tuple(p for p in list(inspect.signature(fn).parameters)[1:] if p in STATES)
        if names:
            setattr(cls, name, _wrap(name, fn, names, shortcut))
    return cls


def _wrap(name: str, fn: Callable, names: tuple[str, ...], shortcut: bool) -> Callable:
    from liescrew.codegen.compiled import KERNELS, METHODS

    sig = inspect.signature(fn)
    plain = _plain(sig)
    kernel = METHODS.get(name) if shortcut else None
    n_args = len(KERNELS[kernel][1]) if kernel else -1
    # a task method's shortcut (liescrew.algorithms.taskspace.shortcut), where its states come first
    recipe = getattr(fn, "__shortcut__", None) if shortcut else None
    if recipe is not None and tuple(list(sig.parameters)[1 : 1 + len(names)]) != names:
        recipe = None
    n_states = len(names)

    @functools.wraps(fn)
    def run(self, *args, **kwargs):
        if len(args) == n_args and not kwargs:  # the one-configuration shortcut (declines all but the common case)
            fast = self._compiled.fast.get(kernel)
            if fast is None:
                fast = self._compiled.fast[kernel] = self._fast(kernel)
            out = fast(*args)
            if out is not None:
                return out
        elif recipe is not None and len(args) >= n_states:
            out = _task_single(self, name, recipe, n_states, args, kwargs)
            if out is not None:
                return out
        return apply(self, fn, sig, names, args, kwargs, plain)

    run.__states__ = names  # type: ignore[attr-defined]
    return run


SHORTCUTS = 256  # the (method, arguments) keys a robot keeps; past this many, it starts again


def _key(values) -> tuple:
    """The arguments ``values`` as a key: a list becomes ``(list, its items)`` (a list and a tuple of the same items
    can mean different things: a contact set, one contact); the key is hashable where the items of the lists
    are (strings, numbers, tuples of them), else looking it up raises ``TypeError`` (an array: no shortcut). Values
    that compare equal key alike, which every task method treats alike (numbers are converted by ``float``)."""
    return tuple([(list, tuple(v)) if type(v) is list else v for v in values])


def _task_single(robot, method: str, recipe: Callable, n: int, args: tuple, kwargs: dict):
    """The one-configuration shortcut of task method ``method`` (``recipe``: its
    :func:`liescrew.algorithms.taskspace.shortcut`): the states ``args[:n]`` straight into the generated kernel of
    the other arguments (worked out and checked once per robot and arguments), or ``None``: the full path."""
    key = (method, _key(args[n:]), (tuple(kwargs), _key(kwargs.values())) if kwargs else ())
    comp = robot._compiled
    try:
        got = comp.shortcuts.get(key, _NONE)
    except TypeError:  # an unhashable argument
        return None
    if got is _NONE:
        from liescrew.codegen.compiled import task_name

        try:
            sc = recipe(robot, *args[n:], **kwargs)
        except Exception:  # noqa: BLE001  (bad arguments: the full path raises the method's own error)
            return None
        got = None if sc is None else (task_name(sc.kind, sc.spec), sc)
        if len(comp.shortcuts) >= SHORTCUTS:
            comp.shortcuts.clear()
        comp.shortcuts[key] = got
    if got is None:
        return None
    name, sc = got
    fast = comp.fast.get(name)
    if fast is None:  # the tier serving the kernel now (dropped when it changes: Compiled._finish)
        from liescrew.algorithms.taskspace import task_kernel

        k = task_kernel(robot, sc.kind, sc.spec)
        fast = comp.fast[name] = k.fast if k is not None and k.fast is not None else _declines
    out = fast(sc.rtol, *args[:n])
    return None if out is None else sc.unpack(out)


_NONE = object()


def _declines(*args) -> None:
    return None


def as_state(x: Any, name: str, space) -> np.ndarray:
    """``x`` as a float array of shape ``(..., size)`` of state ``name``, else ``TypeError``/``ValueError``."""
    size = space.size(name)
    if x is None or isinstance(x, (str, bytes)):
        raise TypeError(f"{name} must be real numbers of shape (..., {size}), got {type(x).__name__}")
    if isinstance(x, np.ndarray) and x.dtype == np.float64:
        a = x  # the common case: nothing to convert (and no message to write)
    else:
        a = checks.real_array(x, name, f"real numbers of shape (..., {size}) ({space.describe(name)})")
    if a.ndim == 0 or a.shape[-1] != size:
        raise ValueError(f"{name} must have shape (..., {size}) ({space.describe(name)}), got {a.shape}")
    return a


def flat_states(robot, finite: bool = False, **arrays: Any) -> tuple[tuple[int, ...], list[np.ndarray]]:
    """Checks states by name (:func:`as_state`, their leading axes broadcast, the space's own check of a finite
    configuration) and flattens them: ``(lead, [(B, size) arrays])``. For code that takes a robot's states
    outside its methods (:func:`liescrew.tools.simulate.simulate`, whose ``q0``, ``qd0`` are named so: a name
    in :data:`CONFIGURATIONS` has size ``nq``, any other ``nv``); any robot with a ``space``. ``finite``: a NaN or
    inf entry is refused (``ValueError`` naming the argument, the batch index and the coordinate) rather than
    left to make its row NaN."""
    space = robot.space
    xs = {n: as_state(x, n, space) for n, x in arrays.items()}
    lead, flat = batch.as_states({n: space.size(n) for n in xs}, describe=lambda n, size: space.describe(n), **xs)
    for n, x in zip(xs, flat):
        ok = np.isfinite(x).all(axis=-1)
        if finite and not ok.all():
            _refuse_non_finite(n, x, lead, space)
        space.check(n, x[ok])
    return lead, flat


def _refuse_non_finite(name: str, x: np.ndarray, lead: tuple[int, ...], space) -> None:
    """``ValueError`` naming state ``name``'s first non-finite entry of ``x`` ``(B, size)``: its batch index in
    ``lead`` and its coordinate."""
    b, k = (int(i) for i in np.argwhere(~np.isfinite(x))[0])
    labels = space.configuration_names if name in CONFIGURATIONS else space.velocity_names
    where = ""
    if lead:
        idx = tuple(int(i) for i in np.unravel_index(b, lead))
        where = f" at index {idx if len(idx) > 1 else idx[0]} of the batch"
    raise ValueError(f"{name} must be finite: {name}[{labels[k]}] = {x[b, k]}{where}")


class _Bound:
    """The arguments a call gave, by name (as ``inspect.BoundArguments.arguments``), and the call with them."""

    __slots__ = ("arguments",)

    def __init__(self, arguments: dict):
        self.arguments = arguments

    def call(self, fn: Callable, robot):
        return fn(robot, **self.arguments)


Plain = tuple[tuple[str, ...], frozenset, frozenset]


def _plain(sig: inspect.Signature) -> Plain | None:
    """``(positional names, every name, required names)`` of a signature whose parameters after ``self`` can all be
    given by name (no ``*args``, ``**kwargs`` or positional-only ones), else ``None``; worked out once per method
    (:func:`_wrap`)."""
    params = list(sig.parameters.values())[1:]
    P = inspect.Parameter
    if any(p.kind not in (P.POSITIONAL_OR_KEYWORD, P.KEYWORD_ONLY) for p in params):
        return None
    positional = tuple(p.name for p in params if p.kind is P.POSITIONAL_OR_KEYWORD)
    return positional, frozenset(p.name for p in params), frozenset(p.name for p in params if p.default is P.empty)


def _bind(sig: inspect.Signature, plain: Plain | None, robot, args: tuple, kwargs: dict):
    """The call's arguments by name: a plain signature's (``plain``: :func:`_plain` of ``sig``) by zipping
    (``Signature.bind`` costs tens of µs a call), any other's, and every call that does not fit (its
    ``TypeError``), by ``Signature.bind``."""
    if plain is not None:
        positional, every, required = plain
        if len(args) <= len(positional):
            arguments = dict(zip(positional, args))
            if not kwargs or (kwargs.keys() <= every and not kwargs.keys() & arguments.keys()):
                arguments.update(kwargs)
                if required <= arguments.keys():
                    return _Bound(arguments)
    bound = sig.bind(robot, *args, **kwargs)
    return _BoundArguments(bound)


class _BoundArguments(_Bound):
    """:class:`_Bound` over ``inspect.BoundArguments`` (a signature with ``*args``, ``**kwargs`` or
    positional-only parameters)."""

    __slots__ = ("bound",)

    def __init__(self, bound: inspect.BoundArguments):
        self.bound = bound
        self.arguments = bound.arguments

    def call(self, fn: Callable, robot):
        return fn(*self.bound.args, **self.bound.kwargs)


_QTOL = 0.5 * QUATERNION_TOLERANCE  # a borderline quaternion takes the full rule below
# space -> {names: its test}; weak, so that the spaces of a loop's robot copies (with_gravity, …) do not pile up
_SINGLE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _single_ordinary(space, names: tuple[str, ...]) -> Callable:
    """The space's ordinary-configuration rule on one configuration's Python floats
    (:func:`liescrew.multibody.space.ordinary_function`, the rule :meth:`~liescrew.multibody.space.FixedSpace.ordinary`
    writes for one configuration): a few µs where the array form costs tens."""
    tests = _SINGLE.setdefault(space, {})
    if names not in tests:
        tests[names] = ordinary_function(space, names)
    return tests[names]


def apply(
    robot,
    fn: Callable,
    sig: inspect.Signature,
    names: tuple[str, ...],
    args: tuple,
    kwargs: dict,
    plain: Plain | None = None,
):
    """Runs ``fn(robot, *args, **kwargs)`` under the state policy (module docstring); ``plain`` is
    :func:`_plain` of ``sig`` where the caller has it (every call binds through ``Signature.bind`` without)."""
    bound = _bind(sig, plain, robot, args, kwargs)
    space = robot.space
    # a state given None is absent only where None is its default (an optional state); else it is refused
    xs = {
        n: as_state(bound.arguments[n], n, space)
        for n in names
        if n in bound.arguments and not (bound.arguments[n] is None and sig.parameters[n].default is None)
    }
    if (
        xs
        and all(x.ndim == 1 for x in xs.values())
        and _single_ordinary(space, tuple(xs))(*(x.tolist() for x in xs.values()), _QTOL)
    ):  # one ordinary configuration: nothing to do
        bound.arguments.update(xs)
        return _scalar(bound.call(fn, robot))
    lead = batch.lead_shape(xs)  # refuses a batch that would not fit in memory before anything of its size exists
    ok = np.ones(lead, dtype=bool)
    for n, x in xs.items():
        ok &= space.ordinary(n, x)
    if ok.all():
        bound.arguments.update(xs)
        return _scalar(bound.call(fn, robot))
    if lead == ():
        for n, x in xs.items():  # one configuration, finite but not of the space: its own error
            if np.isfinite(x).all():
                space.check(n, x)
    bad = ~ok
    good = np.argwhere(ok)
    fillers = [None] if len(good) else [space.neutral(), space.random_configuration(0)]
    for k, q_fill in enumerate(fillers):
        for n, x in xs.items():
            x = np.array(np.broadcast_to(x, lead + x.shape[-1:]))
            if q_fill is None:
                x[bad] = x[tuple(good[0])]
            else:  # every row is bad: any configuration of the space will do
                x[bad] = q_fill if n in CONFIGURATIONS else 0.0
            bound.arguments[n] = x
        try:
            out = bound.call(fn, robot)
            break
        except np.linalg.LinAlgError:
            if q_fill is None or k == len(fillers) - 1:
                raise
    return _nan_rows(out, bad, lead)


def _scalar(out):
    # one configuration's scalar (K, P) is a NumPy scalar, as NumPy's reductions return
    return out[()] if isinstance(out, np.ndarray) and out.ndim == 0 else out


def _nan_rows(out, bad: np.ndarray, lead: tuple[int, ...]):
    """NaN in the rows ``bad`` of every array output whose leading axes are ``lead``."""
    if isinstance(out, tuple):
        items = [_nan_rows(o, bad, lead) for o in out]
        return type(out)(*items) if hasattr(out, "_fields") else tuple(items)
    if isinstance(out, dict):
        return {k: _nan_rows(v, bad, lead) for k, v in out.items()}
    if isinstance(out, (np.ndarray, np.floating, float)):
        a = np.array(out, dtype=float)
        if a.shape[: len(lead)] == lead:
            a[bad] = np.nan
        return _scalar(a)
    return out
