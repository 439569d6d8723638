"""How many threads a simulation's kernel calls run on, chosen from the time they take.

The blocks of a step wait for each other at two barriers, so one thread that does not get a
core (other runs, other programs) stalls all of them. On a 2-core VM
(``benchmarks/bench_shared.py``) one 2-thread run beside a busy core made 4-9e6 particle-steps
per second where one thread made 14e6, and two 2-thread runs side by side made 11-16e6 in all
where two 1-thread runs made 28e6. The results do not depend on the thread count (they are
bit-identical), so a simulation may pick it from measured speed. :class:`ThreadChooser` does
that by hill climbing over halvings and doublings: most calls run on the count that has been
fastest, and now and then a few run on a neighbouring count, which is kept if it is faster.
"""

from __future__ import annotations


class ThreadChooser:
    """Picks the thread count of each kernel call among ``1, 2, 4, ..., most`` (and ``most``).

    Call :meth:`next` before a kernel call and :meth:`record` after it. Every
    ``probe_interval`` seconds of recorded time, calls run on a neighbouring count (half, or
    twice, the current one, in turn) until ``probe_steps`` steps are measured; that count is
    kept if its time per step is ``margin`` below the current count's over its last
    ``probe_steps`` steps or more. A probe that changes nothing doubles the interval, up to
    ``max_interval``, so a settled choice costs less and less.

    Parameters
    ----------
    most : int
        The largest count (numba's thread count).
    probe_interval, max_interval : float
        Seconds of recorded time between probes, at first and at most.
    probe_steps : int
        Steps a probe (and the comparison window) measures at least.
    margin : float
        How much faster, as a fraction, a probed count must be to be kept.
    """

    def __init__(self, most, probe_interval=0.5, max_interval=60.0, probe_steps=300,
                 margin=0.05):
        if most < 1:
            raise ValueError(f"most must be >= 1, got {most}")
        self.most = int(most)
        self.current = self.most
        self.base_interval = self.interval = float(probe_interval)
        self.max_interval = float(max_interval)
        self.probe_steps = int(probe_steps)
        self.margin = float(margin)
        self.history = []  # (thread count kept, seconds recorded so far) at every change
        self._since_probe = 0.0
        self._window = []  # recent (steps, seconds) on the current count
        self._probe = None  # count being probed
        self._probe_sum = [0, 0.0]
        self._upward = False  # direction of the next probe
        self._recorded = 0.0

    def _neighbour(self):
        down = self.current // 2 if self.current > 1 else None
        up = min(2 * self.current, self.most) if self.current < self.most else None
        if down is None or up is None:
            return up if down is None else down
        self._upward = not self._upward
        return up if self._upward else down

    def next(self):
        """Thread count for the next kernel call."""
        if self._probe is None and self.most > 1 and self._since_probe >= self.interval:
            if sum(s for s, _ in self._window) >= self.probe_steps:
                self._probe = self._neighbour()
                self._probe_sum = [0, 0.0]
        return self.current if self._probe is None else self._probe

    def record(self, threads, steps, seconds):
        """The call on ``threads`` threads did ``steps`` steps in ``seconds``."""
        if steps <= 0:
            return
        self._recorded += seconds
        if self._probe is not None and threads == self._probe:
            self._probe_sum[0] += steps
            self._probe_sum[1] += seconds
            if self._probe_sum[0] >= self.probe_steps:
                self._decide()
            return
        if threads != self.current:
            return
        self._since_probe += seconds
        self._window.append((steps, seconds))
        # keep the newest calls that make up probe_steps steps
        while len(self._window) > 1 and (sum(s for s, _ in self._window[1:])
                                         >= self.probe_steps):
            self._window.pop(0)

    def _decide(self):
        steps, secs = self._probe_sum
        probed = secs / steps
        mine = sum(t for _, t in self._window) / sum(s for s, _ in self._window)
        if probed < (1.0 - self.margin) * mine:
            self.current = self._probe
            self._window = [(steps, secs)]
            self.interval = self.base_interval
            self.history.append((self.current, self._recorded))
        else:
            self.interval = min(2.0 * self.interval, self.max_interval)
        self._probe = None
        self._since_probe = 0.0
