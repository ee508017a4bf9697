"""Compiled local search of the pass tour: 2-opt, Or-opt and segment-swap kicks (numba).

The tour is an array ``t`` of the ``2n + 2`` nodes read as a cycle, with ``pos[t[i]] = i``. The
two ends of a pass (``u`` and ``u ^ 1``) are always adjacent: that edge is fixed. Every node thus
has exactly one *transition* edge, to ``tn(u)``. Every move is written as reversals of position
ranges, which keep whole passes together (a reversed pass is a direction flip) and are their own
inverse, so a rejected kick is undone by replaying its journal backwards.

Moves (neighbour lists with a queue of "don't-look" bits, Bentley 1992):

* 2-opt: replace transitions ``(a, a')`` and ``(b, b')`` by ``(a, b)`` and ``(a', b')``;
* Or-opt: move a run of 1-3 passes between the ends of another transition, either orientation;
* kick: swap two adjacent runs of passes (each optionally flipped), a local double bridge.

References
----------
.. [1] J. L. Bentley, "Fast algorithms for geometric traveling salesman problems", ORSA Journal on
       Computing 4 (1992).
.. [2] H. R. Lourenco, O. C. Martin, T. Stuetzle, "Iterated local search", Handbook of
       Metaheuristics (2003).
"""

from __future__ import annotations

import numba
import numpy as np

from common.costs import cost

_EPS = 1e-9


@numba.njit(cache=True, inline="always")
def _succ(t: np.ndarray, pos: np.ndarray, u: int) -> int:
    i = pos[u] + 1
    return int(t[0] if i == t.shape[0] else t[i])


@numba.njit(cache=True, inline="always")
def _pred(t: np.ndarray, pos: np.ndarray, u: int) -> int:
    i = pos[u] - 1
    return int(t[t.shape[0] - 1] if i < 0 else t[i])


@numba.njit(cache=True, inline="always")
def _tn(t: np.ndarray, pos: np.ndarray, u: int) -> int:
    """Transition neighbour of ``u`` (the tour neighbour that is not its pass partner)."""
    s = _succ(t, pos, u)
    return _pred(t, pos, u) if s == (u ^ 1) else s


@numba.njit(cache=True)
def _rev(t: np.ndarray, pos: np.ndarray, i: int, length: int, journal: np.ndarray, jn: np.ndarray) -> None:
    """Reverse ``length`` positions from ``i`` (cyclic); log it so that it can be undone."""
    m = t.shape[0]
    for k in range(length // 2):
        p, q = (i + k) % m, (i + length - 1 - k) % m
        a, b = t[p], t[q]
        t[p], t[q] = b, a
        pos[b], pos[a] = p, q
    if jn[0] < journal.shape[0]:
        journal[jn[0], 0], journal[jn[0], 1] = i, length
    jn[0] += 1


@numba.njit(cache=True)
def _rev_short(t: np.ndarray, pos: np.ndarray, i: int, j: int, journal: np.ndarray, jn: np.ndarray) -> None:
    """Reverse the cyclic range ``i..j`` or, when shorter, its complement (the same cycle)."""
    m = t.shape[0]
    length = (j - i) % m + 1
    if 2 * length > m:
        _rev(t, pos, (j + 1) % m, m - length, journal, jn)
    else:
        _rev(t, pos, i, length, journal, jn)


@numba.njit(cache=True)
def undo(t: np.ndarray, pos: np.ndarray, journal: np.ndarray, jn: np.ndarray, start: int) -> None:
    """Replay the journal backwards down to entry ``start``."""
    for e in range(jn[0] - 1, start - 1, -1):
        _rev(t, pos, journal[e, 0], journal[e, 1], journal, jn)
        jn[0] -= 1
    jn[0] = start


@numba.njit(cache=True)
def _push(queue: np.ndarray, inq: np.ndarray, qs: np.ndarray, u: int) -> None:
    """Append ``u`` to the circular queue ``queue`` (state ``qs = [head, size]``)."""
    if inq[u]:
        return
    m = queue.shape[0]
    queue[(qs[0] + qs[1]) % m] = u
    qs[1] += 1
    inq[u] = True


@numba.njit(cache=True)
def _try_2opt(a, t, pos, entry, r, keys, vals, nb, nc, journal, jn, queue, inq, qs):  # type: ignore[no-untyped-def]
    """Best-improving 2-opt move at ``a``; returns the gain in metres (0 = none)."""
    a2 = _tn(t, pos, a)
    fwd = _succ(t, pos, a) == a2
    d_a = cost(a, a2, entry, r, keys, vals)
    best, bb = _EPS, -1
    for k in range(nb.shape[1]):
        b, g1 = nb[a, k], d_a - nc[a, k]
        if g1 <= _EPS:
            break
        b2 = _tn(t, pos, b)
        if b == a2 or b2 == a or (_succ(t, pos, b) == b2) != fwd:
            continue
        g = g1 + cost(b, b2, entry, r, keys, vals) - cost(a2, b2, entry, r, keys, vals)
        if g > best:
            best, bb = g, b
    if bb < 0:
        return 0.0
    b2 = _tn(t, pos, bb)
    if fwd:  # a a2 ... b b2  ->  a b ... a2 b2
        _rev_short(t, pos, pos[a2], pos[bb], journal, jn)
    else:  # b2 b ... a2 a  ->  b2 a2 ... b a
        _rev_short(t, pos, pos[bb], pos[a2], journal, jn)
    for u in (a, a2, bb, b2):
        _push(queue, inq, qs, u)
    return best


@numba.njit(cache=True)
def _move_run(t, pos, a, s2, c, d, journal, jn):  # type: ignore[no-untyped-def]
    """Move the run ``a .. s2`` between ``c`` and ``d`` (adjacent) so that ``c-a`` and ``s2-d``."""
    m = t.shape[0]
    if _succ(t, pos, s2) == _tn(t, pos, s2):
        first, last = a, s2  # run sits forward as a .. s2
    else:
        first, last = s2, a
    if _succ(t, pos, c) == d:
        e, f = c, d
    else:
        e, f = d, c
    head = a if e == c else s2  # the run's node that must follow e
    keep = head == first  # True: the run keeps its forward orientation
    n_run = (pos[last] - pos[first]) % m + 1
    n_b = (pos[e] - pos[last]) % m  # nodes strictly after the run up to e
    n_c = (pos[first] - pos[f]) % m  # nodes from f up to just before the run
    if n_b <= n_c:  # [run B] -> [B^r run^r] -> [B run^r] (-> [B run])
        i0 = pos[first]
        _rev(t, pos, i0, n_run + n_b, journal, jn)
        _rev(t, pos, i0, n_b, journal, jn)
        if keep:
            _rev(t, pos, (i0 + n_b) % m, n_run, journal, jn)
    else:  # [C run] -> [run^r C^r] -> [run^r C] (-> [run C])
        i0 = pos[f]
        _rev(t, pos, i0, n_c + n_run, journal, jn)
        _rev(t, pos, (i0 + n_run) % m, n_c, journal, jn)
        if keep:
            _rev(t, pos, i0, n_run, journal, jn)


@numba.njit(cache=True)
def _try_oropt(a, t, pos, entry, r, keys, vals, nb, nc, journal, jn, queue, inq, qs):  # type: ignore[no-untyped-def]
    """Best-improving Or-opt move of the run of 1-3 passes starting at ``a``; returns the gain."""
    m = t.shape[0]
    p = _tn(t, pos, a)
    d_pa = cost(p, a, entry, r, keys, vals)
    run = np.empty(6, dtype=np.int64)
    s2 = a
    best, bc, bs2 = _EPS, -1, -1
    for length in range(1, 4):
        if 2 * length + 2 >= m:
            break
        run[2 * length - 2] = a if length == 1 else _tn(t, pos, s2)
        run[2 * length - 1] = run[2 * length - 2] ^ 1
        s2 = run[2 * length - 1]
        nx = _tn(t, pos, s2)
        if nx == p or nx == (p ^ 1):
            break
        g1 = d_pa + cost(s2, nx, entry, r, keys, vals) - cost(p, nx, entry, r, keys, vals)
        if g1 <= _EPS:
            continue
        for k in range(nb.shape[1]):
            c = nb[a, k]
            if nc[a, k] >= g1:
                break
            if c == p or c == nx:
                continue
            inside = False
            for q in range(2 * length):
                inside = inside or run[q] == c
            if inside:
                continue
            d = _tn(t, pos, c)
            g = g1 + cost(c, d, entry, r, keys, vals) - nc[a, k] - cost(s2, d, entry, r, keys, vals)
            if g > best:
                best, bc, bs2 = g, c, s2
    if bc < 0:
        return 0.0
    p2, nx2, d2 = p, _tn(t, pos, bs2), _tn(t, pos, bc)
    _move_run(t, pos, a, bs2, bc, d2, journal, jn)
    for u in (a, bs2, p2, nx2, bc, d2):
        _push(queue, inq, qs, u)
    return best


@numba.njit(cache=True)
def _try_or3(a, t, pos, entry, r, keys, vals, nb, nc, journal, jn, queue, inq, qs):  # type: ignore[no-untyped-def]
    """Best segment insertion (sequential 3-opt "or3") at ``a``; returns the gain (0 = none).

    For a candidate ``b`` whose transition points the other way round the cycle (no valid 2-opt),
    join ``a-b``; the detached run ``a' .. b'`` is then inserted, either way round, between the
    ends of a transition ``c-d`` with ``c`` a candidate of ``a'``: new edges ``a'-c`` and ``b'-d``.
    """
    m = t.shape[0]
    a2 = _tn(t, pos, a)
    fwd = _succ(t, pos, a) == a2
    d_a = cost(a, a2, entry, r, keys, vals)
    best, bb, bc = _EPS, -1, -1
    for k in range(nb.shape[1]):
        b, g1 = nb[a, k], d_a - nc[a, k]
        if g1 <= _EPS:
            break
        b2 = _tn(t, pos, b)
        if b == a2 or b2 == a or (_succ(t, pos, b) == b2) == fwd:
            continue
        s0 = a2 if fwd else b2
        span = (pos[b2 if fwd else a2] - pos[s0]) % m
        if span > max_or3_span(m):
            continue
        g2 = g1 + cost(b, b2, entry, r, keys, vals)
        for kk in range(nb.shape[1]):
            c = nb[a2, kk]
            g3 = g2 - nc[a2, kk]
            if g3 <= _EPS:
                break
            if (pos[c] - pos[s0]) % m <= span:
                continue
            d = _tn(t, pos, c)
            if (pos[d] - pos[s0]) % m <= span:
                continue
            g = g3 + cost(c, d, entry, r, keys, vals) - cost(b2, d, entry, r, keys, vals)
            if g > best:
                best, bb, bc = g, b, c
    if bb < 0:
        return 0.0
    b2, d = _tn(t, pos, bb), _tn(t, pos, bc)
    _move_run(t, pos, a2, b2, bc, d, journal, jn)
    for u in (a, a2, bb, b2, bc, d):
        _push(queue, inq, qs, u)
    return best


@numba.njit(cache=True, inline="always")
def max_or3_span(m: int) -> int:
    """Longest run (in nodes, minus one) that an or3 move carries: bounds its cost."""
    return min(m, 600)


@numba.njit(cache=True)
def local_search(t, pos, entry, r, keys, vals, nb, nc, journal, jn, queue, inq, qs):  # type: ignore[no-untyped-def]
    """Run 2-opt, Or-opt and or3 from the queued nodes until none improves; returns the total gain."""
    total = 0.0
    m = queue.shape[0]
    while qs[1] > 0:
        a = queue[qs[0]]
        qs[0] = (qs[0] + 1) % m
        qs[1] -= 1
        inq[a] = False
        g = _try_2opt(a, t, pos, entry, r, keys, vals, nb, nc, journal, jn, queue, inq, qs)
        if g <= 0.0:
            g = _try_oropt(a, t, pos, entry, r, keys, vals, nb, nc, journal, jn, queue, inq, qs)
        if g <= 0.0:
            g = _try_or3(a, t, pos, entry, r, keys, vals, nb, nc, journal, jn, queue, inq, qs)
        if g > 0.0:
            total += g
            _push(queue, inq, qs, a)
    return total


@numba.njit(cache=True)
def cycle_cost(t: np.ndarray, entry: np.ndarray, r: float, keys: np.ndarray, vals: np.ndarray) -> float:
    """Sum of the transition costs of the cycle ``t`` in metres (fixed pass edges excluded)."""
    m = t.shape[0]
    total = 0.0
    for i in range(m):
        u, v = t[i], t[(i + 1) % m]
        if v != (u ^ 1):
            total += cost(u, v, entry, r, keys, vals)
    return total


@numba.njit(cache=True)
def _kick(t, pos, entry, r, keys, vals, max_run, journal, jn, queue, inq, qs):  # type: ignore[no-untyped-def]
    """Swap two adjacent random runs of passes, each optionally flipped; returns the cost change."""
    m = t.shape[0]
    i = np.random.randint(m)
    if t[(i + 1) % m] == (t[i] ^ 1):
        i = (i + 1) % m  # make (t[i], t[i+1]) a transition edge
    n_pass = m // 2
    hi = min(max_run, (n_pass - 1) // 2)
    lb, lc = 2 * np.random.randint(1, hi + 1), 2 * np.random.randint(1, hi + 1)
    s0 = (i + 1) % m
    ends = np.array([i, s0, (s0 + lb - 1) % m, (s0 + lb) % m, (s0 + lb + lc - 1) % m, (s0 + lb + lc) % m])
    before = 0.0
    for e in range(0, 6, 2):
        before += cost(t[ends[e]], t[ends[e + 1]], entry, r, keys, vals)
    _rev(t, pos, s0, lb + lc, journal, jn)  # [B C] -> [C^r B^r]
    if np.random.randint(2):
        _rev(t, pos, s0, lc, journal, jn)
    if np.random.randint(2):
        _rev(t, pos, (s0 + lc) % m, lb, journal, jn)
    cuts = np.array([i, s0, (s0 + lc - 1) % m, (s0 + lc) % m, (s0 + lb + lc - 1) % m, (s0 + lb + lc) % m])
    after = 0.0
    for e in range(0, 6, 2):
        after += cost(t[cuts[e]], t[cuts[e + 1]], entry, r, keys, vals)
    for e in range(6):
        _push(queue, inq, qs, t[cuts[e]])
    return after - before


@numba.njit(cache=True)
def seed_rng(seed: int) -> None:
    """Seed numba's own random generator (separate from NumPy's)."""
    np.random.seed(seed)


@numba.njit(cache=True)
def ils(t, pos, entry, r, keys, vals, nb, nc, n_kicks, max_run, accept_m, current):  # type: ignore[no-untyped-def]
    """Iterated local search: ``n_kicks`` kicks, each kept if it changes the cost by < ``accept_m``.

    With ``accept_m`` a hair above zero, kicks to tours of equal cost are kept too (plateau moves).

    A kick whose journal overflows (thousands of reversals, rare) is kept whatever its cost.
    Returns the new current cost (transitions only, metres) and the number of accepted kicks.
    """
    m = t.shape[0]
    journal = np.empty((4096, 2), dtype=np.int64)
    jn = np.zeros(1, dtype=np.int64)
    queue = np.empty(m, dtype=np.int64)
    inq = np.zeros(m, dtype=np.bool_)
    qs = np.zeros(2, dtype=np.int64)
    accepted = 0
    for _ in range(n_kicks):
        jn[0] = 0
        delta = _kick(t, pos, entry, r, keys, vals, max_run, journal, jn, queue, inq, qs)
        delta -= local_search(t, pos, entry, r, keys, vals, nb, nc, journal, jn, queue, inq, qs)
        if jn[0] > journal.shape[0]:  # too long to undo (rare): keep it, recount the cost
            current = cycle_cost(t, entry, r, keys, vals)
            accepted += 1
        elif delta < accept_m:
            current += delta
            accepted += 1
        else:
            undo(t, pos, journal, jn, 0)
    return current, accepted
