"""A second, plain explorer of build + hand-over + removal with explicit robots, for tests.

It shares no code with :mod:`termesc.verify.phases`: robots are numbered (no symmetry
reduction), a state is a plain tuple, every robot's possible moves are listed by one function,
and the verdict comes from one full search plus a backward pass. It answers one question:
``safe`` (no premature switch, no permanent block taken, from every reachable state the
permanent heights with every robot retired can still be reached, and no re-attachment of a
removed block from which the state can come back) or the name of the first problem kind found
("premature", "permanent", "trapped", "loop").

The model is the one docs/verify.md describes: any robot may act next; a builder climbs onto
the entry, walks build edges, attaches (moving on in the same event) where the rule holds, and
switches at the end of the path with a block after a trip over finished sites only (after a
trip that passed an unfinished site it steps off and comes round again) or at a cliff where a
removal path leaves; a
remover walks its path, takes the top temporary block of a site it steps down from, retires
after a trip on which it saw no temporary block; with "barrier" removers start only when no
robot builds.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

Site = tuple[int, int]


def brute_verdict(sites: Sequence[Site], full: Sequence[int], permanent: Sequence[int],
                  edges: Sequence[tuple[Site, Site]], entry: Site, route: Sequence[Site],
                  leaves: Site | None, robots: int, barrier: bool = True,
                  max_states: int = 400_000) -> str:
    """One removal path only (enough for the cross-check)."""
    idx = {s: i for i, s in enumerate(sites)}
    n = len(sites)
    succ: list[list[int]] = [[] for _ in range(n)]
    pred: list[list[int]] = [[] for _ in range(n)]
    for a, b in edges:
        succ[idx[a]].append(idx[b])
        pred[idx[b]].append(idx[a])
    path = [idx[s] for s in route]
    leave = idx[leaves] if leaves is not None else -1
    e = idx[entry]

    def rule(h: tuple[int, ...], x: int) -> bool:
        if h[x] >= full[x]:
            return False
        if not succ[x] and h[x] != 0:
            return False
        if any(h[y] != h[x] for y in succ[x]):
            return False
        return all(h[p] == h[x] + 1 or (h[p] == h[x] and h[p] == full[p]) for p in pred[x])

    # a robot: ("away",) ("wait",) ("done",) ("b", site, carrying, passed an unfinished site)
    # ("r", i, carrying, seen)
    start_h = tuple(1 if i == e else 0 for i in range(n))
    start = (start_h, 0, tuple(("away",) for _ in range(robots)))

    def successors(state: tuple) -> list[tuple[tuple, str]]:  # type: ignore[type-arg]
        h, taken, bots = state
        busy = {b[1] for b in bots if b[0] == "b"} | {path[b[1]] for b in bots if b[0] == "r"}
        builders = any(b[0] in ("away", "b") for b in bots)
        out = []
        for k, b in enumerate(bots):
            def put(nb: tuple, nh: tuple[int, ...] = h, nt: int = taken,  # type: ignore[type-arg]
                    note: str = "", k: int = k) -> None:
                new = list(bots)
                new[k] = nb
                out.append(((nh, nt, tuple(new)), note))
            if b[0] == "away":
                if e not in busy and h[e] <= 1:
                    put(("b", e, 1, int(h[e] < full[e])))
            elif b[0] == "wait":
                if not (barrier and builders) and path[0] not in busy and h[path[0]] <= 1:
                    put(("r", 0, 0, int(h[path[0]] > permanent[path[0]])))
            elif b[0] == "b":
                x, c, u = b[1], b[2], b[3]
                premature = "" if (taken or list(h) == list(full)) else "premature"
                if c and rule(h, x):
                    nh = tuple(v + 1 if i == x else v for i, v in enumerate(h))
                    again = "reattach" if taken else ""
                    if not succ[x]:
                        put(("away",), nh, note=again)
                    for y in succ[x]:
                        if y not in busy:
                            put(("b", y, 0, 0), nh, note=again)
                    continue
                for y in succ[x]:
                    if abs(h[y] - h[x]) <= 1:
                        if y not in busy:
                            put(("b", y, c, int(c and (u or h[y] < full[y]))))
                    elif x == leave:
                        put(("r", path.index(x), c, 1), note=premature)
                if not succ[x] and h[x] <= 1:
                    switch = c and not u
                    put(("wait",) if switch else ("away",), note=premature if switch else "")
            elif b[0] == "r":
                i, c, seen = b[1], b[2], b[3]
                x = path[i]
                if i == len(path) - 1:
                    if h[x] <= 1:
                        if not c and h[x] > permanent[x]:
                            nh = tuple(v - 1 if j == x else v for j, v in enumerate(h))
                            put(("wait",), nh, 1)
                        else:
                            put(("wait",) if (c or seen) else ("done",))
                    continue
                y = path[i + 1]
                if y in busy or abs(h[y] - h[x]) > 1:
                    continue
                seen2 = int(seen or h[y] > permanent[y])
                if not c and h[x] > h[y] and h[x] > permanent[x]:
                    nh = tuple(v - 1 if j == x else v for j, v in enumerate(h))
                    put(("r", i + 1, 1, seen2), nh, 1)
                else:
                    put(("r", i + 1, c, seen2))
        return out

    index = {start: 0}
    order = [start]
    edges_out: list[list[int]] = [[]]
    again: list[tuple[int, int]] = []
    queue = deque([start])
    while queue:
        state = queue.popleft()
        sid = index[state]
        for nxt, note in successors(state):
            if note == "premature":
                return "premature"
            if nxt[1] and any(v < p for v, p in zip(nxt[0], permanent, strict=True)):
                return "permanent"  # (during the build heights are below it, of course)
            if nxt not in index:
                if len(order) >= max_states:
                    return "budget"
                index[nxt] = len(order)
                order.append(nxt)
                edges_out.append([])
                queue.append(nxt)
            edges_out[sid].append(index[nxt])
            if note == "reattach":
                again.append((sid, index[nxt]))
    goal = tuple(permanent)
    back: list[list[int]] = [[] for _ in order]
    for u, vs in enumerate(edges_out):
        for v in vs:
            back[v].append(u)
    alive = [False] * len(order)
    stack = [i for i, s in enumerate(order) if s[0] == goal and all(b == ("done",)
                                                                     for b in s[2])]
    for i in stack:
        alive[i] = True
    while stack:
        v = stack.pop()
        for u in back[v]:
            if not alive[u]:
                alive[u] = True
                stack.append(u)
    if not all(alive):
        return "trapped"
    for u, v in again:  # a re-attachment from which the state can come back: a loop
        seen = {v}
        stack = [v]
        while stack:
            w = stack.pop()
            if w == u:
                return "loop"
            for t in edges_out[w]:
                if t not in seen:
                    seen.add(t)
                    stack.append(t)
    return "safe"
