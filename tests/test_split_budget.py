"""`split_budget.SplitBudget`: which meshes the normalising threads split at once, in what
order, and which scratch workspaces they keep.  The meshes here are fake (each "split" only
records what runs beside it); the normals themselves are tested in test_normalize_threads.py."""

from __future__ import annotations

import threading
import time

from archwalk.loaders.split_budget import KEEP_RATIO, SplitBudget


class _Workspace:
    """Stands in for `normals.SplitWorkspace`: only its capacity matters to the budget."""

    def __init__(self, capacity_triangles: int) -> None:
        self.capacity_triangles = capacity_triangles


def _run_on_two_threads(sizes):
    """Split meshes of ``sizes`` (triangles, in ticket order) on two threads, each taking the
    next ticket as a thread pool would; returns [(ticket, in-flight triangles at its start,
    alone)] in start order."""
    budget = SplitBudget(sizes)
    starts, lock = [], threading.Lock()
    in_flight = [0]
    tickets = iter(range(len(sizes)))

    def worker():
        while True:
            with lock:
                ticket = next(tickets, None)
            if ticket is None:
                return
            workspace, alone = budget.take(ticket)
            with lock:
                in_flight[0] += sizes[ticket]
                starts.append((ticket, in_flight[0], alone))
            time.sleep(0.002 * sizes[ticket] / max(sizes))     # the "split"
            with lock:
                in_flight[0] -= sizes[ticket]
            budget.give_back(ticket, _Workspace(sizes[ticket]))

    threads = [threading.Thread(target=worker) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10.0)
    assert not any(t.is_alive() for t in threads), "the budget deadlocked"
    return starts


def test_meshes_run_together_only_within_the_largest_ones_size():
    sizes = [100, 80, 60, 30, 25, 20, 10, 5, 5, 1]      # largest first, as normalize orders
    starts = _run_on_two_threads(sizes)
    assert [ticket for ticket, _, _ in starts] == list(range(len(sizes)))   # ticket order
    assert max(load for _, load, _ in starts) <= 100
    alone = {ticket for ticket, _, is_alone in starts if is_alone}
    assert {0, 1, 2} <= alone            # each too big to run beside the one before it
    assert not all(is_alone for _, _, is_alone in starts)   # the small ones pair up


def test_a_small_mesh_does_not_start_ahead_of_a_bigger_one_waiting_for_room():
    """Thread A ends mesh 0 and would take mesh 2 at once; mesh 1 (80), held by thread B
    waiting for room beside mesh 0, must start first, or B could wait behind ever more small
    meshes while both workspaces stay allocated."""
    starts = _run_on_two_threads([100, 80, 10, 10, 10, 10])
    order = [ticket for ticket, _, _ in starts]
    assert order.index(1) < order.index(2)


def test_a_workspace_too_big_for_the_meshes_left_is_freed():
    budget = SplitBudget([100, 60, 10])
    workspace, alone = budget.take(0)
    assert alone and workspace.capacity_triangles == 0      # a new, empty one
    budget.give_back(0, _Workspace(100))                    # 100 <= 2 x 60: kept
    kept, _ = budget.take(1)
    assert kept.capacity_triangles == 100
    budget.give_back(1, kept)                               # 100 > KEEP_RATIO x 10: freed
    assert KEEP_RATIO * 10 < 100
    fresh, _ = budget.take(2)
    assert fresh.capacity_triangles == 0
    budget.give_back(2, fresh)
