"""The reductions of a sweep: each chunk's share, merged without keeping the states.

- ``"max_abs_tau"``: per coordinate, ``max |τ_j|`` (τ from ``ID``) and the state where it occurs;
- ``"quantiles"``: per joint, quantiles of ``τ_j`` from a mergeable log-bucket sketch (integer counts: exact to
  merge in any order) of relative accuracy :data:`QUANTILE_ACCURACY` for ``1e-6 ≤ |τ| ≤ 1e6`` (smaller values
  count as 0, larger ones fall in the top bucket);
- ``"cond_M"``: the worst condition number ``λ_max / λ_min`` of ``M(q)`` and the ``q`` where it occurs.

Ties between equal extremes go to the lowest state index, so the merged result does not depend on the order in
which the shares arrive.

Non-finite rows are **skipped and counted**, never merged: a state whose ``τ`` (for ``max_abs_tau`` and
``quantiles``) or whose ``M`` (for ``cond_M``) holds a NaN or an infinity — a NaN row of given states, which the
terms return as a NaN row — is left out of that reduction, and its summary says how many were (``"skipped"``).
A reduction that skipped every row has no extreme: its values are NaN (``null`` in JSON) and its index is -1.
(A finite but singular ``M`` is not skipped: its condition number is ``inf``.)

Sizes: ``nv`` velocity coordinates (the joints; for a floating robot the base's six first) and ``nq`` values of
``q`` (``7 + n`` for a floating robot). A floating robot's first six rows of τ are the wrench ``(m, f)`` (base
axes) that would have to act on the free base for it to have the drawn twist rate: no motor gives it (it is
what contacts or a support would have to supply), so ``max_abs_tau`` there is the largest such wrench component.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

# quantile sketch: bucket i > 0 holds |x| in (X_MIN γ^(i-1), X_MIN γ^i]; its value 2 X_MIN γ^i / (γ + 1) is
# within QUANTILE_ACCURACY of every |x| in it. Negative values mirror the positive buckets, |x| ≤ X_MIN is 0.
QUANTILE_ACCURACY = 0.01
_GAMMA = (1 + QUANTILE_ACCURACY) / (1 - QUANTILE_ACCURACY)
_X_MIN, _X_MAX = 1e-6, 1e6
_K = int(math.ceil(math.log(_X_MAX / _X_MIN) / math.log(_GAMMA)))
_BUCKETS = 2 * _K + 1
_NO_INDEX = np.iinfo(np.int64).max  # the index of "no extreme" (every row skipped): loses every tie


def partial_shapes(reduce: Sequence[str], n: int, nq: int | None = None) -> dict[str, tuple[tuple[int, ...], str]]:
    """The per-chunk share of each reduction: name -> (shape, dtype); ``n`` velocity coordinates, ``nq`` values
    of ``q`` (default ``n``: a fixed robot)."""
    nq = n if nq is None else nq
    out: dict[str, tuple[tuple[int, ...], str]] = {}
    if "max_abs_tau" in reduce:
        out["max_abs_tau.skipped"] = ((), "i8")
        out.update(
            {
                "max_abs_tau.value": ((n,), "f8"),
                "max_abs_tau.tau": ((n,), "f8"),
                "max_abs_tau.index": ((n,), "i8"),
                "max_abs_tau.q": ((n, nq), "f8"),
            }
        )
        out.update({f"max_abs_tau.{s}": ((n, n), "f8") for s in ("qd", "qdd")})
    if "cond_M" in reduce:
        out.update(
            {
                "cond_M.value": ((), "f8"),
                "cond_M.index": ((), "i8"),
                "cond_M.q": ((nq,), "f8"),
                "cond_M.skipped": ((), "i8"),
            }
        )
    if "quantiles" in reduce:
        out["quantiles.counts"] = ((n, _BUCKETS), "i8")
        out["quantiles.skipped"] = ((), "i8")
    return out


def shares(reduce: Sequence[str], start: int, st: Mapping[str, np.ndarray], res: Mapping[str, np.ndarray]) -> dict:
    """A chunk's share of each reduction, from its first state's index ``start``, its states ``st`` (``q``
    ``(b, nq)``, the others ``(b, nv)``) and terms ``res`` (``ID (b, nv)``, ``M (b, nv, nv)``); see :func:`merge`
    and :func:`partial_shapes` for the shapes."""
    p: dict[str, np.ndarray] = {}
    if "max_abs_tau" in reduce or "quantiles" in reduce:
        tau = np.asarray(res["ID"], dtype=float)
        ok = np.isfinite(tau).all(axis=1)  # a non-finite row is skipped and counted (module docstring)
    if "max_abs_tau" in reduce:
        a = np.where(ok[:, None], np.abs(tau), -np.inf)
        i = a.argmax(axis=0)  # first occurrence: the lowest index wins a tie
        j = np.arange(tau.shape[1])
        none = not ok.any()
        p["max_abs_tau.value"] = np.full(tau.shape[1], -np.inf) if none else a[i, j]
        p["max_abs_tau.tau"] = tau[i, j]
        p["max_abs_tau.index"] = np.full(tau.shape[1], _NO_INDEX, np.int64) if none else (start + i).astype(np.int64)
        for s in ("q", "qd", "qdd"):
            p[f"max_abs_tau.{s}"] = st[s][i]
        p["max_abs_tau.skipped"] = np.int64((~ok).sum())
    if "cond_M" in reduce:
        M = np.asarray(res["M"], dtype=float)
        okM = np.isfinite(M).all(axis=(1, 2))
        cond = np.full(len(M), -np.inf)
        if okM.any():
            ev = np.linalg.eigvalsh(M[okM])  # ascending; M is symmetric
            with np.errstate(divide="ignore", invalid="ignore"):
                cond[okM] = np.where(ev[:, 0] > 0, ev[:, -1] / ev[:, 0], np.inf)
        i = int(cond.argmax())
        p["cond_M.value"] = np.float64(cond[i])
        p["cond_M.index"] = np.int64(start + i if okM.any() else _NO_INDEX)
        p["cond_M.q"] = st["q"][i]
        p["cond_M.skipped"] = np.int64((~okM).sum())
    if "quantiles" in reduce:
        p["quantiles.counts"] = _sketch(tau[ok])
        p["quantiles.skipped"] = np.int64((~ok).sum())
    return p


def _sketch(x: np.ndarray) -> np.ndarray:
    """Per-column bucket counts ``(n, _BUCKETS)`` of ``x (B, n)``, buckets in increasing order of value."""
    a = np.abs(x)
    with np.errstate(divide="ignore"):
        i = np.ceil(np.log(np.maximum(a, _X_MIN) / _X_MIN) / math.log(_GAMMA)).astype(np.int64)
    i = np.clip(i, 0, _K)  # 0: |x| ≤ X_MIN; above X_MAX: the top bucket
    pos = np.where(x < 0, _K - i, _K + i)
    n = x.shape[1]
    flat = pos + _BUCKETS * np.arange(n)[None, :]
    return np.bincount(flat.ravel(), minlength=n * _BUCKETS).reshape(n, _BUCKETS)


def _bucket_value(pos: np.ndarray) -> np.ndarray:
    i = pos - _K
    v = _X_MIN * 2.0 * _GAMMA ** np.abs(i) / (_GAMMA + 1.0)
    return np.where(i == 0, 0.0, np.sign(i) * v)


def _quantiles(counts: np.ndarray, levels: Sequence[float]) -> np.ndarray:
    """``(L, n)`` quantiles from bucket counts ``(n, _BUCKETS)``: the bucket holding the value of rank
    ``floor(level (N − 1))`` (NumPy's ``method="lower"``)."""
    cum = np.cumsum(counts, axis=1)
    total = cum[:, -1]
    out = np.empty((len(levels), counts.shape[0]))
    for a, level in enumerate(levels):
        rank = np.floor(level * (total - 1)).astype(np.int64)
        pos = np.array([np.searchsorted(cum[j], rank[j], side="right") for j in range(counts.shape[0])])
        out[a] = np.where(total > 0, _bucket_value(pos), np.nan)  # no finite row at all: no quantile
    return out


def merge(acc: dict | None, p: Mapping[str, np.ndarray]) -> dict:
    """Merges a chunk's share ``p`` into ``acc`` (larger extreme wins, equal ones go to the lower index)."""
    if acc is None:
        return {k: np.array(v) for k, v in p.items()}
    if "max_abs_tau.value" in p:
        v, a = p["max_abs_tau.value"], acc["max_abs_tau.value"]
        take = (v > a) | ((v == a) & (p["max_abs_tau.index"] < acc["max_abs_tau.index"]))
        for key in ("value", "tau", "index", "q", "qd", "qdd"):
            name = f"max_abs_tau.{key}"
            acc[name] = np.where(take[:, None] if acc[name].ndim == 2 else take, p[name], acc[name])
    if "cond_M.value" in p:
        v, a = float(p["cond_M.value"]), float(acc["cond_M.value"])
        if v > a or (v == a and int(p["cond_M.index"]) < int(acc["cond_M.index"])):
            for key in ("value", "index", "q"):
                acc[f"cond_M.{key}"] = np.array(p[f"cond_M.{key}"])
    if "quantiles.counts" in p:
        acc["quantiles.counts"] = acc["quantiles.counts"] + p["quantiles.counts"]
    for name in ("max_abs_tau.skipped", "cond_M.skipped", "quantiles.skipped"):
        if name in p:
            acc[name] = np.int64(acc.get(name, 0) + p[name])
    return acc


def summary(reduce: Sequence[str], acc: dict | None, levels: Sequence[float], coordinates: Sequence[str]) -> dict:
    """The merged reductions: ``max_abs_tau`` (``value, tau, index (nv,)``; ``q (nv, nq)``, ``qd, qdd (nv, nv)``:
    row ``j`` the state where ``|τ_j|`` is largest), ``quantiles`` (``tau (L, nv)`` at ``levels (L,)``),
    ``cond_M`` (``value``, ``index``, ``q (nq,)``); ``coordinates`` labels the ``nv`` rows (``joint_names``, its
    name before floating robots swept, is kept beside it)."""
    if acc is None or not reduce:
        return {}
    out: dict[str, Any] = {}
    if "max_abs_tau" in reduce:
        m = {k: np.array(acc[f"max_abs_tau.{k}"]) for k in ("value", "tau", "index", "q", "qd", "qdd")}
        none = m["index"] == _NO_INDEX  # every row skipped: no extreme
        m["value"] = np.where(none, np.nan, m["value"])
        m["index"] = np.where(none, -1, m["index"])
        out["max_abs_tau"] = {
            "coordinates": list(coordinates),
            "joint_names": list(coordinates),
            **m,
            "skipped": int(acc.get("max_abs_tau.skipped", 0)),
        }
    if "quantiles" in reduce:
        out["quantiles"] = {
            "coordinates": list(coordinates),
            "joint_names": list(coordinates),
            "levels": np.asarray(levels, dtype=float),
            "tau": _quantiles(acc["quantiles.counts"], levels),
            "relative_accuracy": QUANTILE_ACCURACY,
            "skipped": int(acc.get("quantiles.skipped", 0)),
        }
    if "cond_M" in reduce:
        out["cond_M"] = {k: acc[f"cond_M.{k}"][()] if k != "q" else acc["cond_M.q"] for k in ("value", "index", "q")}
        none = int(out["cond_M"]["index"]) == _NO_INDEX
        out["cond_M"]["index"] = -1 if none else int(out["cond_M"]["index"])
        out["cond_M"]["value"] = float("nan") if none else float(out["cond_M"]["value"])
        out["cond_M"]["skipped"] = int(acc.get("cond_M.skipped", 0))
    return out
