"""Split probabilities: the chance that a robot passing a site visits each other site, and the
choice of chances that spreads robots over the sites in proportion to the work there.

Robots choose at random at splits; a site that few routes reach holds up everything that must
wait for it, and a site that many routes reach draws robots that could have built elsewhere.
:func:`balanced_chances` picks the chances that minimise ``sum_v w_v / pi_v`` (``pi_v``: the
chance that a robot's route passes ``v``; ``w_v``: blocks at ``v``). The objective is convex in
the flows ``pi_u p(u->v)`` and, on a grid oriented by distance from a corner, its optimum makes
every anti-diagonal equally likely at each of its sites, which is what a wavefront of builds
needs.

>>> import numpy as np
>>> dag = Dag.from_edges(3, [(0, 1), (0, 2), (1, 2)], entry=0)
>>> pi = dag.visits(np.array([0.5, 0.5, 1.0]))
>>> pi.round(3).tolist()
[1.0, 0.5, 1.0]
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

IntArray = npt.NDArray[np.int64]
FloatArray = npt.NDArray[np.float64]
#: No chance falls below this (the graph robots walk is the graph the verifier proved).
MIN_CHANCE = 1e-4


@dataclass(frozen=True, eq=False)
class Dag:
    """A structpath's DAG over sites 0..n-1 with edges ``src[e] -> dst[e]``, grouped for
    vectorised passes: the layer of every site (longest path from the entry), and the edges in
    order of their tail's layer."""

    n: int
    entry: int
    src: IntArray
    dst: IntArray
    layer: IntArray
    #: edge indices grouped by the layer of their head (forward pass) and of their tail
    by_head: tuple[IntArray, ...]
    by_tail: tuple[IntArray, ...]
    #: for each edge, the index of its tail's split in ``splits`` (-1 for a single successor)
    split_of: IntArray
    out_degree: IntArray

    @classmethod
    def from_edges(cls, n: int, edges: Sequence[tuple[int, int]] | IntArray, entry: int
                   ) -> Dag:
        arr = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
        order = np.lexsort((arr[:, 1], arr[:, 0]))
        src, dst = arr[order, 0].copy(), arr[order, 1].copy()
        layer = _longest_path_layers(n, src, dst)
        out_degree = np.bincount(src, minlength=n).astype(np.int64)
        by_head = _groups(layer[dst])
        by_tail = _groups(layer[src])
        split_of = np.where(out_degree[src] > 1, src, -1)
        return cls(n, entry, src, dst, layer, by_head, by_tail, split_of, out_degree)

    def uniform(self) -> FloatArray:
        """Every edge out of a site equally likely."""
        chances: FloatArray = 1.0 / self.out_degree[self.src]
        return chances

    def visits(self, chances: FloatArray) -> FloatArray:
        """The chance that a robot's route from the entry passes each site."""
        pi = np.zeros(self.n)
        pi[self.entry] = 1.0
        for edges in self.by_head:
            np.add.at(pi, self.dst[edges], pi[self.src[edges]] * chances[edges])
        return pi

    def expected_sites_walked(self, chances: FloatArray) -> float:
        """Sites on a route from the entry to an exit, on average (the entry included)."""
        return float(self.visits(chances).sum())

    def normalised(self, logits: FloatArray) -> FloatArray:
        """Chances from per-edge logits: a softmax over the edges out of each site."""
        top = np.full(self.n, -np.inf)
        np.maximum.at(top, self.src, logits)
        e = np.exp(logits - top[self.src])
        total = np.zeros(self.n)
        np.add.at(total, self.src, e)
        chances: FloatArray = e / total[self.src]
        return chances


def _groups(keys: IntArray) -> tuple[IntArray, ...]:
    if keys.size == 0:
        return ()
    order = np.argsort(keys, kind="stable")
    bounds = np.flatnonzero(np.diff(keys[order])) + 1
    return tuple(np.split(order, bounds))


def _longest_path_layers(n: int, src: IntArray, dst: IntArray) -> IntArray:
    indeg = np.bincount(dst, minlength=n).astype(np.int64)
    offsets = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(src, minlength=n), out=offsets[1:])
    layer = np.zeros(n, dtype=np.int64)
    frontier = np.flatnonzero(indeg == 0)
    level = 0
    while frontier.size:
        layer[frontier] = level
        level += 1
        starts, ends = offsets[frontier], offsets[frontier + 1]
        counts = ends - starts
        if counts.sum() == 0:
            break
        picks = np.repeat(starts - np.concatenate([[0], np.cumsum(counts)[:-1]]), counts) \
            + np.arange(int(counts.sum()))
        heads = dst[picks]
        np.subtract.at(indeg, heads, 1)
        frontier = np.unique(heads[indeg[heads] == 0])
    return layer


def objective(dag: Dag, chances: FloatArray, weights: FloatArray) -> float:
    """``sum_v w_v / pi_v``: the trips a robot would need if every block had to wait for a
    route through its own site (a coupon-collector view of reach)."""
    pi = dag.visits(chances)
    has = weights > 0
    return float((weights[has] / np.maximum(pi[has], 1e-300)).sum())


def _gradient(dag: Dag, chances: FloatArray, weights: FloatArray) -> tuple[float, FloatArray]:
    """The objective and its gradient with respect to each edge's chance."""
    pi = dag.visits(chances)
    safe = np.maximum(pi, 1e-300)
    g = np.where(weights > 0, -weights / safe ** 2, 0.0)
    for edges in reversed(dag.by_tail):
        np.add.at(g, dag.src[edges], chances[edges] * g[dag.dst[edges]])
    value = float((weights[weights > 0] / safe[weights > 0]).sum())
    return value, pi[dag.src] * g[dag.dst]


def balanced_chances(dag: Dag, weights: FloatArray, *, iterations: int = 200,
                     start: FloatArray | None = None) -> FloatArray:
    """Chances that (locally) minimise :func:`objective`, by exponentiated gradient steps on
    the chances of each split with a step that halves whenever it would not improve."""
    chances = dag.uniform() if start is None else start.copy()
    splits = dag.split_of >= 0
    if not splits.any():
        return chances
    logits = np.log(chances)
    value, grad = _gradient(dag, chances, weights)
    step = 1.0
    for _ in range(iterations):
        # the gradient of the objective in the logits of each split (a softmax)
        mean = np.zeros(dag.n)
        np.add.at(mean, dag.src, chances * grad)
        direction = chances * (grad - mean[dag.src])
        scale = float(np.abs(direction[splits]).max())
        if scale == 0.0:
            break
        while step > 1e-6:
            trial_logits = logits - step * direction / scale
            trial = np.maximum(dag.normalised(trial_logits), MIN_CHANCE)
            trial /= _split_totals(dag, trial)[dag.src]
            trial_value, trial_grad = _gradient(dag, trial, weights)
            if trial_value < value:
                logits, chances, value, grad = np.log(trial), trial, trial_value, trial_grad
                step *= 1.5
                break
            step /= 2
        else:
            break
    return chances


def _split_totals(dag: Dag, chances: FloatArray) -> FloatArray:
    total = np.zeros(dag.n)
    np.add.at(total, dag.src, chances)
    return total


def fitted_chances(dag: Dag, weights: FloatArray, *, rounds: int = 40) -> FloatArray:
    """A fast stand-in for :func:`balanced_chances` on very large graphs: chances that make the
    visits of each layer (longest path from the entry) proportional to the work there, fitted
    by rescaling each site's pull a few times (one forward pass a round)."""
    chances = dag.uniform()
    if not (dag.split_of >= 0).any():
        return chances
    layer_work = np.zeros(int(dag.layer.max()) + 1)
    np.add.at(layer_work, dag.layer, np.maximum(weights, 1e-9))
    want = np.maximum(weights, 1e-9) / layer_work[dag.layer]
    pull = np.ones(dag.n)
    for _ in range(rounds):
        raw = pull[dag.dst]
        total = np.zeros(dag.n)
        np.add.at(total, dag.src, raw)
        chances = np.maximum(raw / total[dag.src], MIN_CHANCE)
        chances /= _split_totals(dag, chances)[dag.src]
        pi = dag.visits(chances)
        # mass reaching each layer is spread as the layer's work asks
        reach = np.zeros_like(layer_work)
        np.add.at(reach, dag.layer, pi)
        target = want * reach[dag.layer]
        pull *= np.sqrt(np.maximum(target, 1e-300) / np.maximum(pi, 1e-300))
    return chances


#: Up to this many sites the chances are optimised; above, fitted layer by layer.
OPTIMISE_MAX_SITES = 20_000


def good_chances(dag: Dag, weights: FloatArray) -> FloatArray:
    """:func:`balanced_chances` where it is affordable, else :func:`fitted_chances`; the work
    is a fixed count of passes, so the same graph always gets the same chances."""
    start = fitted_chances(dag, weights)
    if dag.n <= OPTIMISE_MAX_SITES:
        return balanced_chances(dag, weights, iterations=200 if dag.n <= 5_000 else 60,
                                start=start)
    return start
