"""Which of a scene's meshes the normalising threads split at the same time, and the scratch
they split them in.

Memory is why: a mesh whose normals are computed holds, while it is split, the compiled
split's scratch (`normals.SplitWorkspace`) and its float64 / int64 copies, together several
times the mesh's own size.  Two threads each splitting one of a big model's two largest meshes
(an export flattened to one mesh per material spans the whole site) held both at once, and a
first open peaked far above the viewer's later, steady size.  So meshes run together only while
their triangles add up to no more than the largest one's (`SplitBudget.take`): the scratch in
use never exceeds what the largest mesh alone needs, and a mesh that runs alone splits on two
threads itself (`normals.scene_normals`' ``threads``), so both cores stay busy.

Workspaces are handed from one mesh to the next (pages already touched cost no zeroing), but
one more than twice the size of every mesh still to come is freed when it comes back.
"""

from __future__ import annotations

import threading
from collections import Counter

from archwalk.loaders.normals import SplitWorkspace

# A workspace kept for the meshes still to come may be at most this many times the largest of
# them (triangles): more would hold memory that nothing needs for the rest of the load.
KEEP_RATIO = 2.0


class SplitBudget:
    """The triangle budget and the workspace pool of one scene's normalisation, shared by its
    threads.  ``sizes``: the triangles of every mesh to be split, in the order they start;
    mesh i (its ticket) passes through `take` and `give_back` once."""

    def __init__(self, sizes) -> None:
        self._sizes = [int(n) for n in sizes]
        self._left = Counter(self._sizes)
        self.budget_triangles = max(self._sizes, default=0)
        self._next_ticket = 0
        self._in_flight = 0
        self._free: list[SplitWorkspace] = []
        self._changed = threading.Condition()

    def take(self, ticket: int) -> tuple[SplitWorkspace, bool]:
        """Wait until mesh ``ticket`` is next and fits beside those being split, then (its
        workspace, whether it runs alone: then it may split on two threads).  In ticket order:
        a thread that finishes a mesh cannot start a later, smaller one ahead of a bigger one
        still waiting for room."""
        n = self._sizes[ticket]
        with self._changed:
            while (ticket != self._next_ticket
                   or (self._in_flight and self._in_flight + n > self.budget_triangles)):
                self._changed.wait()
            self._next_ticket += 1
            alone = self._in_flight == 0
            self._in_flight += n
            self._changed.notify_all()    # the next ticket may fit beside this one
            return self._workspace_for(n), alone

    def give_back(self, ticket: int, workspace: SplitWorkspace) -> None:
        """Mesh ``ticket`` is done: its triangles leave the budget, its workspace goes back to
        the pool (or is freed, see the module docstring)."""
        n = self._sizes[ticket]
        with self._changed:
            self._in_flight -= n
            self._left[n] -= 1
            if not self._left[n]:
                del self._left[n]
            largest_left = max(self._left, default=0)
            if workspace.capacity_triangles <= KEEP_RATIO * largest_left:
                self._free.append(workspace)
            self._changed.notify_all()

    def _workspace_for(self, n: int) -> SplitWorkspace:
        """The smallest free workspace that holds ``n`` triangles, else the largest free one
        (it grows), else a new one."""
        if not self._free:
            return SplitWorkspace()
        fitting = [w for w in self._free if w.capacity_triangles >= n]
        chosen = (min(fitting, key=lambda w: w.capacity_triangles) if fitting
                  else max(self._free, key=lambda w: w.capacity_triangles))
        self._free.remove(chosen)
        return chosen
