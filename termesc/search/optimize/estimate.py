"""An analytic estimate of completion time from split chances, to rank designs between runs of
the simulator (docs/build-speed.md compares it with simulated times).

A robot's trip walks the structpath from the entry to an exit: on average ``sum(pi)`` sites
(``pi``: the chance a route passes each site), then the ground ring from its exit back to the
entry and the cache round trip. Two things waste trips: a route that seldom passes a site makes
that site wait (within a layer of sites at the same longest-path depth the sites are built side
by side, so a layer needs about ``max(w / pi)`` trips, and the layers follow one another), and a
site with several predecessors is ready only once all of them are built, so a route arriving
from one of them finds it ready about half the time per further predecessor. So

    trips ~ sum over layers of max over its sites of w * 2**(preds - 1) / pi
    time  ~ max(the structpath's entry bound, trips * (sites walked + ring + L + 3) / K)

which is exact for a single path (one site a layer, every route passes it).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from termesc.search.optimize.chances import Dag

FloatArray = npt.NDArray[np.float64]


def expected_cycle_steps(dag: Dag, chances: FloatArray, ring_steps: FloatArray,
                         cache_distance_steps: int) -> float:
    """The mean steps of one trip: the route on the structure, the ring back from the exit it
    ends at (``ring_steps`` per site; used at exits), the cache, climbing on and off."""
    pi = dag.visits(chances)
    exits = dag.out_degree == 0
    return float(pi.sum() - 1 + (pi[exits] * ring_steps[exits]).sum()
                 + cache_distance_steps + 3)


def estimated_trips(dag: Dag, chances: FloatArray, weights: FloatArray) -> float:
    """Trips needed, by the layer view above."""
    pi = np.maximum(dag.visits(chances), 1e-300)
    preds = np.bincount(dag.dst, minlength=dag.n)
    need = np.where(weights > 0, weights * 2.0 ** np.maximum(preds - 1, 0) / pi, 0.0)
    top = np.zeros(int(dag.layer.max()) + 1 if dag.n else 0)
    np.maximum.at(top, dag.layer, need)
    return float(top.sum())


def estimated_steps(dag: Dag, chances: FloatArray, weights: FloatArray,
                    ring_steps: FloatArray, *, robots: int, cache_distance_steps: int,
                    entry_bound_steps: int) -> float:
    """The estimated completion time in steps (see the module's docstring)."""
    cycle = expected_cycle_steps(dag, chances, ring_steps, cache_distance_steps)
    return max(float(entry_bound_steps), estimated_trips(dag, chances, weights) * cycle / robots)
