"""Reach tests for the no-sandwich rule, shared across the sites of one level.

A no-sandwich condition asks whether site X reaches one of its opposite neighbours A, B through
sites of target at least ``m``. Asked one site at a time, each question is a search that may
walk most of the structure (a serpentine reaches the next column only at the column's end), so
a whole check costs sites x structure. Here the questions of one level share one depth-first
walk of the sites at or above that level, started from the asking sites in topological order:

* a target inside X's depth-first subtree is reachable (a yes without search);
* a target earlier in the topological order than X, or finished after X in the walk, is not
  (in a DAG every site X reaches is finished before X);
* only what is left is searched, and the search skips every site that cannot lead to a target
  by the same two tests.

>>> succ = [[1], [2], [3], []]              # a path 0 -> 1 -> 2 -> 3
>>> reach = LevelReach(succ, [1, 1, 1, 1], [0, 1, 2, 3])
>>> reach.reaches(0, (3, 2), 1), reach.reaches(2, (0, 1), 1)
(True, False)
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt


@dataclass
class _Labels:
    """Depth-first numbers of the sites at or above one level that the asking sites reach;
    the preorder numbers and subtree ends also as arrays over all sites (-1: not reached)."""

    pre: dict[int, int]
    last: dict[int, int]
    post: dict[int, int]
    pre_array: npt.NDArray[np.int64]
    last_array: npt.NDArray[np.int64]


class LevelReach:
    """Answers "does X reach A or B through sites of target >= level" for many X at once.

    ``succ`` are successor lists, ``height`` the targets, ``order`` a topological numbering of
    the graph (an edge u -> v has ``order[u] < order[v]``). Questions must be announced with
    :meth:`announce` (or passed to the constructor's ``sources``) before the first question of
    their level, so that the shared walk starts from all of them.
    """

    def __init__(self, succ: Sequence[Sequence[int]], height: Sequence[int],
                 order: Sequence[int], sources: Iterable[tuple[int, int]] = ()) -> None:
        self.succ = succ
        self.height = height
        self.order = order
        self._roots: dict[int, set[int]] = {}
        self._labels: dict[int, _Labels] = {}
        for source, level in sources:
            self.announce(source, level)

    def announce(self, source: int, level: int) -> None:
        """``source`` will ask a question at ``level``."""
        self._roots.setdefault(level, set()).add(source)

    def announce_all(self, sources: Iterable[int], level: int) -> None:
        """Each of ``sources`` will ask a question at ``level``."""
        self._roots.setdefault(level, set()).update(sources)

    def reaches(self, source: int, targets: tuple[int, ...], level: int) -> bool:
        """Whether ``source`` reaches a site of ``targets`` through sites of target >= level
        (the source and the targets are at or above the level, as the rule's are)."""
        order = self.order
        mine = order[source]
        goals = tuple(t for t in targets if order[t] > mine)
        if not goals:
            return False
        labels = self._labels.get(level)
        if labels is None or source not in labels.pre:
            self.announce(source, level)
            labels = self._walk(level)
        pre, last = labels.pre, labels.last
        # targets the walk never met are out of reach of every asking site
        goals = tuple(t for t in goals if t in pre)
        if not goals:
            return False
        if any(pre[source] < pre[t] <= last[source] for t in goals):
            return True
        return self._search(source, goals, level, labels)

    def in_subtree(self, sources: npt.NDArray[np.int64], targets: npt.NDArray[np.int64],
                   level: int) -> npt.NDArray[np.bool_]:
        """For each pair, whether the target lies in the source's depth-first subtree at
        ``level`` (so is reachable; False says nothing). The sources must have been announced.
        """
        labels = self._labels.get(level)
        if labels is None or bool((labels.pre_array[sources] < 0).any()):
            self.announce_all(sources.tolist(), level)
            labels = self._walk(level)
        pre, last = labels.pre_array, labels.last_array
        seen: npt.NDArray[np.bool_] = (pre[targets] > pre[sources]) & \
            (pre[targets] <= last[sources])
        return seen

    def _walk(self, level: int) -> _Labels:
        """A depth-first walk of the sites >= level from every announced source."""
        succ, height, order = self.succ, self.height, self.order
        pre: dict[int, int] = {}
        last: dict[int, int] = {}
        post: dict[int, int] = {}
        count = 0
        finished = 0
        for root in sorted(self._roots.get(level, ()), key=order.__getitem__):
            if root in pre:
                continue
            pre[root] = count
            count += 1
            stack = [(root, iter(succ[root]))]
            while stack:
                node, pending = stack[-1]
                for nxt in pending:
                    if nxt not in pre and height[nxt] >= level:
                        pre[nxt] = count
                        count += 1
                        stack.append((nxt, iter(succ[nxt])))
                        break
                else:
                    stack.pop()
                    last[node] = count - 1
                    post[node] = finished
                    finished += 1
        pre_array = np.full(len(order), -1, dtype=np.int64)
        last_array = np.full(len(order), -1, dtype=np.int64)
        if pre:
            reached = np.fromiter(pre.keys(), dtype=np.int64, count=len(pre))
            pre_array[reached] = np.fromiter(pre.values(), dtype=np.int64, count=len(pre))
            last_array[reached] = np.fromiter((last[v] for v in pre), dtype=np.int64,
                                              count=len(pre))
        labels = _Labels(pre, last, post, pre_array, last_array)
        self._labels[level] = labels
        return labels

    def _search(self, source: int, goals: tuple[int, ...], level: int, labels: _Labels) -> bool:
        succ, height, order = self.succ, self.height, self.order
        pre, last, post = labels.pre, labels.last, labels.post
        seen = {source}
        stack = [source]
        while stack:
            node = stack.pop()
            for nxt in succ[node]:
                if nxt in goals:
                    return True
                if nxt in seen or height[nxt] < level:
                    continue
                seen.add(nxt)
                useful = False
                for t in goals:
                    if order[nxt] < order[t] and post[nxt] > post[t]:
                        if pre[nxt] < pre[t] <= last[nxt]:
                            return True
                        useful = True
                if useful:
                    stack.append(nxt)
        return False
