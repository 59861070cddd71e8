"""The step loop: K robots fetch, circle, climb, follow the structpath and attach by the rule.

Every choice of the model is written down in ``docs/simulation.md``. In short, each step
processes robots in order of progress (robots beyond an exit, then robots on the structure from
the latest site in topological order back to the entry, then robots on the ground ring from the
one nearest the entry, then robots coming back from the cache), so that a queue moves up in a
single step, and a robot only steps onto a free site.
"""

from __future__ import annotations

import heapq
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from termesc.simulate.frames import Frame, RobotMark
from termesc.simulate.report import (
    DEADLOCK,
    FINISHED,
    STALLED,
    STEP_LIMIT,
    RobotStats,
    SimulationReport,
    StuckRobot,
    Violation,
)
from termesc.simulate.world import World

AWAY, REJOIN, RING, ON, DOWN = range(5)
MAX_STORED_VIOLATIONS = 1000
GROUND = -1  # "next site" of a robot on an exit: the ground beyond it
SPLIT = -2
RANDOM_BATCH = 4096


def default_step_limit(world: World, robots: int, cache_distance_steps: int) -> int:
    """Four times what one robot alone could need: every block a full trip round."""
    trip = 2 * world.sites + len(world.tour) + cache_distance_steps + 8
    return 4 * (world.blocks_expected + 1) * trip + 1000 + 10 * robots


def stuck_limit(world: World, cache_distance_steps: int) -> int:
    """Consecutive waiting steps after which a robot is reported stuck."""
    return 2 * (world.sites + len(world.tour) + cache_distance_steps) + 100


def run(world: World, *, robots: int, cache_distance_steps: int, seed: int,
        max_steps: int | None, frame_every: int | None,
        progress: Callable[[int, int], None] | None) -> SimulationReport:
    """Simulate ``robots`` robots on ``world``; see :func:`termesc.simulate.simulate`."""
    clock = time.perf_counter()
    n_sites = world.sites
    tour_len = len(world.tour)
    big_l = cache_distance_steps
    limit = max_steps if max_steps is not None else default_step_limit(world, robots, big_l)
    stuck_after = stuck_limit(world, big_l)
    stall_check_after = stuck_after  # steps without an attachment before looking for one
    blocks_expected = world.blocks_expected

    target = list(world.target)
    succ = world.succ
    pred = world.pred
    topo = world.topo
    coords = world.coords
    opposite = world.opposite
    is_exit = [not s for s in succ]
    entry = world.entry
    entry_pos = world.entry_ground_pos
    exit_pos = world.exit_ground_pos
    has_merges = world.has_merges
    is_merge = [len(p) > 1 for p in pred]

    pad_w = world.width + 2
    tour_cell = [(y + 1) * pad_w + (x + 1) for x, y in world.tour]
    ground_occ = [-1] * (pad_w * (world.depth + 2))

    h = [0] * n_sites
    h[entry] = 1  # the marker block
    occ = [-1] * n_sites  # robot standing on a site
    reserved = [0] * n_sites  # 1 while a block is being attached there (no robot may enter)

    rng = np.random.default_rng(seed)
    randoms: list[float] = []

    # The next site when there is no choice to make; SPLIT where a random choice is needed.
    only_next = [(s[0] if len(s) == 1 else GROUND if not s else SPLIT) for s in succ]

    cumulative = world.cumulative or (None,) * n_sites

    def choose(site: int) -> int:
        options = succ[site]
        if len(options) < 2:
            return options[0] if options else GROUND
        if not randoms:
            randoms.extend(rng.random(RANDOM_BATCH).tolist()[::-1])
        u = randoms.pop()
        cum = cumulative[site]
        if cum is None:
            return options[int(u * len(options))]
        k = 0
        while u >= cum[k]:
            k += 1
        return options[k]

    state = [AWAY] * robots
    site = [-1] * robots
    nxt = [GROUND] * robots
    pos = [0] * robots
    carrying = [True] * robots
    pending = [-1] * robots
    rejoin = [entry_pos] * robots
    wait = [0] * robots
    trips = [0] * robots
    placed = [0] * robots
    waited = [0] * robots
    walked = [0] * robots
    # Every robot starts at the cache with a block, as if it had just left the ring beside the
    # entry: it is back there after L steps.
    away: list[tuple[int, int]] = [(big_l, r) for r in range(robots)]
    heapq.heapify(away)
    rejoining: list[int] = []
    on_structure: set[int] = set()
    on_ring: set[int] = set()

    violations: list[Violation] = []
    violations_total = 0
    seen_steps: set[tuple[int, int, int, int]] = set()
    stuck: list[StuckRobot] = []
    frames: list[Frame] = []
    blocks_placed = 0
    last_attach = 0
    last_stall_check = 0
    step = 0
    stop_reason = STEP_LIMIT
    completion: int | None = None

    def record(kind: str, message: str, robot: int | None, where: tuple[int, ...]) -> None:
        nonlocal violations_total
        violations_total += 1
        if len(violations) < MAX_STORED_VIOLATIONS:
            violations.append(Violation(kind, step, message, robot,
                                        tuple(coords[s] for s in where)))

    def attach(robot: int, s: int) -> None:
        """Place the block at ``s`` and check the invariants the placement could break."""
        nonlocal blocks_placed, last_attach
        h[s] += 1
        reserved[s] = 0
        carrying[robot] = False
        placed[robot] += 1
        blocks_placed += 1
        last_attach = step
        level = h[s]
        if level > target[s]:
            record("over_target", f"site {list(coords[s])} raised to {level}, target "
                   f"{target[s]}", robot, (s,))
        for a, b in opposite[s]:
            if a >= 0 and b >= 0 and h[a] >= level and h[b] >= level:
                record("sandwich", f"block {level} at {list(coords[s])} pushed between "
                       f"{list(coords[a])} and {list(coords[b])}", robot, (a, s, b))
        if blocks_placed < blocks_expected:
            for n in succ[s] + pred[s]:
                # a block being attached at n counts as placed, as in the rule: its robot has
                # already moved on and places it this step or the next
                hn = h[n] + reserved[n]
                if abs(hn - level) >= 2:
                    key = (min(n, s), max(n, s), h[min(n, s)], h[max(n, s)])
                    if key not in seen_steps:
                        seen_steps.add(key)
                        record("step_of_two", f"height step {level} -> {hn} between "
                               f"{list(coords[s])} and {list(coords[n])} before completion",
                               robot, (s, n))

    def rule_holds(x: int) -> bool:
        """docs/robot-model.md's attachment rule at ``x``; blocks being attached count as placed."""
        hx = h[x]
        if hx >= target[x] or (is_exit[x] and hx != 0):
            return False
        for y in succ[x]:
            if h[y] + reserved[y] != hx:
                return False
        for p in pred[x]:
            hp = h[p] + reserved[p]
            if hp != hx + 1 and not (hp == hx and hp == target[p]):
                return False
        return True

    def frame() -> None:
        grid = np.zeros((world.depth, world.width), dtype=np.int64)
        for s, (x, y) in enumerate(coords):
            grid[y, x] = h[s]
        marks = []
        for r in range(robots):
            st = state[r]
            if st == ON:
                x, y = coords[site[r]]
                marks.append(RobotMark(r, x, y, carrying[r], True))
            elif st == RING:
                x, y = world.tour[pos[r]]
                marks.append(RobotMark(r, x, y, carrying[r], False))
            elif st == DOWN:  # on the ground just off the exit it is attaching at (reserved)
                x, y = coords[pending[r]]
                marks.append(RobotMark(r, x, y, carrying[r], False))
        frames.append(Frame(step, grid, tuple(marks)))

    def why_waiting(r: int) -> tuple[int, int, bool, str]:
        st = state[r]
        if st == ON:
            x, y = coords[site[r]]
            t = nxt[r]
            if t != GROUND and abs(h[t] - h[site[r]]) >= 2:
                return x, y, True, (f"height step {h[site[r]]} -> {h[t]} ahead to "
                                    f"{list(coords[t])}")
            return x, y, True, f"next site {list(coords[t])} is occupied"
        p = pos[r] if st == RING else rejoin[r]
        x, y = world.tour[p]
        return x, y, False, "ground cell ahead is occupied"

    def wait_one(r: int) -> None:
        waited[r] += 1
        wait[r] += 1
        if wait[r] == stuck_after:
            x, y, on, reason = why_waiting(r)
            stuck.append(StuckRobot(r, step, x, y, on, stuck_after, reason))

    losers: set[int] = set()

    def merge_losers() -> set[int]:
        """Robots that yield this step: where several want the same free merge site, the one
        that has waited longest goes first (ties: the lowest robot id)."""
        out: set[int] = set()
        best: dict[int, int] = {}
        for r in on_structure:
            t = nxt[r]
            if (state[r] == ON and pending[r] < 0 and t != GROUND and is_merge[t]
                    and abs(h[t] - h[site[r]]) < 2):
                other = best.get(t)
                if other is None:
                    best[t] = r
                elif (wait[r], -r) > (wait[other], -other):
                    out.add(other)
                    best[t] = r
                else:
                    out.add(r)
        return out

    # Order of play within a step, kept up to date as robots move (sorting by a list's
    # __getitem__ is much cheaper than by a Python key function): on the structure minus the
    # topological position of the site (robots beyond an exit first), on the ring the cells
    # still to walk to the entry.
    order_key = [0] * robots
    beyond_exit_key = -n_sites - 1
    neg_topo = [-t for t in topo]

    def act_structure(r: int) -> bool:
        """One step of a robot on the structure (or just beyond an exit); False if it waits."""
        if state[r] == DOWN:  # stepped off an exit: attach its block, then off to the cache
            x = pending[r]
            attach(r, x)
            pending[r] = -1
            state[r] = AWAY
            rejoin[r] = exit_pos[x]
            heapq.heappush(away, (step + big_l, r))
            on_structure.discard(r)
            wait[r] = 0
            return True
        if pending[r] >= 0:  # moved on last step: attach behind
            attach(r, pending[r])
            pending[r] = -1
            wait[r] = 0
            return True
        x = site[r]
        t = nxt[r]
        can_attach = carrying[r] and rule_holds(x)
        if t == GROUND:
            walked[r] += 1
            wait[r] = 0
            occ[x] = -1
            if can_attach:
                state[r] = DOWN
                order_key[r] = beyond_exit_key
                pending[r] = x
                reserved[x] = 1
                pos[r] = exit_pos[x]
            else:
                state[r] = AWAY
                rejoin[r] = exit_pos[x]
                heapq.heappush(away, (step + big_l, r))
                on_structure.discard(r)
            return True
        if occ[t] >= 0 or reserved[t] or abs(h[t] - h[x]) >= 2 or r in losers:
            wait_one(r)
            return False
        walked[r] += 1
        wait[r] = 0
        occ[x] = -1
        if can_attach:
            reserved[x] = 1
            pending[r] = x
        occ[t] = r
        site[r] = t
        order_key[r] = neg_topo[t]
        o = only_next[t]
        nxt[r] = o if o != SPLIT else choose(t)
        return True

    def act_ring(r: int) -> bool:
        """One step of a robot on the ground ring; False if it waits."""
        p = pos[r]
        if p == entry_pos:
            if occ[entry] >= 0 or reserved[entry]:
                wait_one(r)
                return False
            ground_occ[tour_cell[p]] = -1
            on_ring.discard(r)
            on_structure.add(r)
            state[r] = ON
            site[r] = entry
            order_key[r] = neg_topo[entry]
            occ[entry] = r
            nxt[r] = choose(entry)
            trips[r] += 1
        else:
            q = p + 1 if p + 1 < tour_len else 0
            cell = tour_cell[q]
            if ground_occ[cell] >= 0:
                wait_one(r)
                return False
            ground_occ[tour_cell[p]] = -1
            ground_occ[cell] = r
            pos[r] = q
            order_key[r] -= 1
        walked[r] += 1
        wait[r] = 0
        return True

    if frame_every:
        frame()
    while blocks_placed < blocks_expected:
        if step >= limit:
            stop_reason = STEP_LIMIT
            break
        if not on_structure and not on_ring and not rejoining and away:
            # Everyone is away at the cache: jump to the next arrival (no state changes).
            jump_to = min(away[0][0] - 1, limit)
            if frame_every:
                for f in range((step // frame_every + 1) * frame_every, jump_to + 1,
                               frame_every):
                    step = f
                    frame()
            step = max(step, jump_to)
            if step >= limit:
                continue
        if not frame_every and not rejoining and len(on_structure) + len(on_ring) == 1:
            # A lone robot: nobody else can get in its way before the next arrival, so step it
            # without the bookkeeping of the general loop (the same states, only faster).
            horizon = min(away[0][0] - 1, limit) if away else limit
            if on_ring:
                (r,) = on_ring
                d = (entry_pos - pos[r]) % tour_len
                if d > 0 and step + d <= horizon:
                    ground_occ[tour_cell[pos[r]]] = -1
                    ground_occ[tour_cell[entry_pos]] = r
                    pos[r] = entry_pos
                    order_key[r] = 0
                    walked[r] += d
                    wait[r] = 0
                    step += d
                    continue
            else:
                (r,) = on_structure
                moved = True
                start = step
                while (moved and step < horizon and r in on_structure
                       and blocks_placed < blocks_expected):
                    step += 1
                    moved = act_structure(r)
                if step > start:
                    if not moved and not away:
                        stop_reason = DEADLOCK
                        record("deadlock", f"no robot can act: {blocks_placed} of "
                               f"{blocks_expected} blocks placed", None, ())
                        break
                    if progress is not None:
                        progress(blocks_placed, blocks_expected)
                    continue
        step += 1
        changed = False

        if len(on_structure) > 1:
            losers = merge_losers() if has_merges else set()
            for r in sorted(on_structure, key=order_key.__getitem__):
                if act_structure(r):
                    changed = True
            losers = set()
        elif on_structure:
            for r in list(on_structure):
                changed = act_structure(r)

        if len(on_ring) > 1:
            for r in sorted(on_ring, key=order_key.__getitem__):
                if act_ring(r):
                    changed = True
        elif on_ring:
            for r in list(on_ring):
                if act_ring(r):
                    changed = True

        while away and away[0][0] <= step:
            rejoining.append(heapq.heappop(away)[1])
        if rejoining:
            still: list[int] = []
            for r in rejoining:
                cell = tour_cell[rejoin[r]]
                if ground_occ[cell] >= 0:
                    wait_one(r)
                    still.append(r)
                    continue
                ground_occ[cell] = r
                state[r] = RING
                carrying[r] = True  # back from the cache with a block
                pos[r] = rejoin[r]
                order_key[r] = (entry_pos - pos[r]) % tour_len
                on_ring.add(r)
                wait[r] = 0
                changed = True
            rejoining = still
            for r in still:
                state[r] = REJOIN

        if frame_every and step % frame_every == 0:
            frame()
        if progress is not None and step % 1024 == 0:
            progress(blocks_placed, blocks_expected)
        if not changed and not away:
            stop_reason = DEADLOCK
            record("deadlock", f"no robot can act: {blocks_placed} of {blocks_expected} "
                   "blocks placed", None, ())
            break
        if step - max(last_attach, last_stall_check) > stall_check_after:
            # Long without an attachment: is there still a site where the rule holds? If so the
            # robots have only not got there yet (random choices at splits can take long);
            # if not, and nobody is attaching, nothing will ever change the heights again.
            last_stall_check = step
            if not any(pending[r] >= 0 for r in on_structure) and not any(
                    h[x] < target[x] and not reserved[x] and rule_holds(x)
                    for x in range(n_sites)):
                stop_reason = STALLED
                record("stalled", f"the rule holds at no unfinished site: {blocks_placed} of "
                       f"{blocks_expected} blocks placed, nothing can be attached", None, ())
                break
    else:
        stop_reason = FINISHED
        completion = step

    if frame_every and (not frames or frames[-1].step != step):
        frame()
    if progress is not None:
        progress(blocks_placed, blocks_expected)
    parameters: dict[str, Any] = {
        "structure": world.name,
        "kind": world.kind,
        "sites": n_sites,
        "ring_cells": tour_len,
        "robots": robots,
        "cache_distance_steps": big_l,
        "max_steps": limit,
        "stuck_after_steps": stuck_after,
        "frame_every": frame_every,
    }
    return SimulationReport(
        is_finished=stop_reason == FINISHED,
        completion_time_steps=completion,
        steps_run=step,
        stop_reason=stop_reason,
        blocks_placed=blocks_placed,
        blocks_expected=blocks_expected,
        robots=tuple(RobotStats(r, trips[r], placed[r], waited[r], walked[r])
                     for r in range(robots)),
        violations=tuple(violations),
        violations_total=violations_total,
        stuck=tuple(stuck),
        seed=seed,
        parameters=parameters,
        frames=frames,
        wall_time_s=time.perf_counter() - clock,
    )
